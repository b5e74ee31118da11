"""cyclo's contact engine: reducer geometry, the exact and TPDPM kernels, the thin API over them.

Importing ``engine`` compiles nothing: the numba kernels are imported when first used.
"""
from .analysis import SOLVERS, Analysis, analyze, input_grid_deg
from .geometry import (
    Design,
    GeometryError,
    Modification,
    ReducerGeometry,
    geometry_from_errors,
    geometry_from_measurements,
)

__all__ = [
    "SOLVERS", "Analysis", "analyze", "input_grid_deg", "Design", "GeometryError", "Modification",
    "ReducerGeometry", "geometry_from_errors", "geometry_from_measurements",
]
