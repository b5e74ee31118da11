"""cyclo's contact engine: reducer geometry, the exact and TPDPM kernels, the thin API over them.

Importing ``engine`` compiles nothing: the numba kernels are imported when first used.

Examples
--------
The thesis example reducer (Table 2-1) with a profile modification and a crank eccentricity error:

>>> from engine import Design, Modification, analyze, geometry_from_errors, input_grid_deg
>>> g = geometry_from_errors(Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1), Modification(0.01, 0.03), A_A=0.002)
>>> a = analyze(g, input_grid_deg(0.0, 360.0, 10.0))
>>> a.interference, a.input_deg.size, bool(a.max_backlash_arcsec > a.max_ke_arcsec > 0)
(False, 37, True)
"""
from .analysis import SOLVERS, Analysis, analyze, input_grid_deg
from .errors import ERRORS, ErrorSpec, Registry, is_failure
from .geometry import (
    Design,
    GeometryError,
    Modification,
    ReducerGeometry,
    errors_from_geometry,
    geometry_from_errors,
    geometry_from_measurements,
)

__all__ = [
    "SOLVERS", "Analysis", "analyze", "input_grid_deg", "ERRORS", "ErrorSpec", "Registry", "is_failure", "Design",
    "GeometryError", "Modification", "ReducerGeometry", "errors_from_geometry", "geometry_from_errors",
    "geometry_from_measurements",
]
