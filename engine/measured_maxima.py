"""Maxima of KE, backlash and min clearance over the continuous input angle, on measured profiles.

A view of the one refinement (:func:`engine.suprema.refined_rows`, method :mod:`engine.assembly_maxima_numba`):
one-disk reducers whose disk is its traced profile, refined from an inclusive grid of step h (default
1°: a measured form carries shorter features than the parametric profile) on the exact solver or
TPDPM. Assumption (checked against dense 0.01° scans in tests/test_measured_maxima.py): each maximum
of the continuous curve lies in a refined bracket of the grid, which must resolve the form's waviness
(1° resolves several waves per tooth). Interfering angles (g_min < −1e-12 mm) count for the clearance
only: for an interfering reducer KE and backlash are maxima over the clear angles found.
"""
from __future__ import annotations

import numpy as np

from .errors import INTERFERENCE_TOL_MM
from .suprema import DEFAULT_TOL_ARCSEC, DEFAULT_TOL_MM, METHOD, refined_rows

DEFAULT_GRID_STEP_DEG = 1.0
__all__ = ["measured_maxima", "traced_maxima", "DEFAULT_TOL_ARCSEC", "DEFAULT_TOL_MM", "DEFAULT_GRID_STEP_DEG"]
#: what :func:`traced_maxima` returns per reducer
KEYS = ("max_ke_arcsec", "max_backlash_arcsec", "min_clearance_mm", "n_interfering_angles", "is_interfering",
        "lag_max_deg", "lag_min_deg", "backlash_argmax_deg", "clearance_argmin_deg", "n_evaluations")


def traced_maxima(geometry, profiles, start_deg: float = 0.0, stop_deg: float = 360.0, *,
                  grid_step_deg: float = DEFAULT_GRID_STEP_DEG, tol_arcsec: float = DEFAULT_TOL_ARCSEC,
                  tol_mm: float = DEFAULT_TOL_MM, solver: str = "exact") -> dict:
    """Refined extrema of every reducer of ``geometry``, reducer i on ``profiles[i]`` (a
    MeasuredProfile, or None for its parametric profile), φ1 between the ends of the inclusive grid
    start, start + step, … ≤ stop (``engine.analysis.input_grid_deg``), in one compiled loop.

    Returns arrays of length n, :data:`KEYS`: ``max_ke_arcsec``, ``max_backlash_arcsec`` (NaN if every
    angle found interferes), ``min_clearance_mm``, ``n_interfering_angles`` (of the grid; at least 1
    when the refined min clearance interferes), ``is_interfering``, where the extrema lie (degrees)
    and ``n_evaluations`` (the grid's angles and the solves beyond them).
    """
    from .analysis import input_grid_deg
    from .records import single_disk_batch, traces_of

    if len(profiles) != geometry.n:
        raise ValueError(f"profiles: needs {geometry.n} entries (one per reducer), got {len(profiles)}")
    # the grid of every reducer's suprema (engine.suprema.reducer_suprema, an assembly's refined maxima):
    # the same reducer gets the same suprema here, in `cyclo show` and in `cyclo analyze`
    grid = np.deg2rad(input_grid_deg(float(start_deg), float(stop_deg), float(grid_step_deg)))
    traces, rows = traces_of(list(profiles), int(geometry.nc))
    out = refined_rows(single_disk_batch(geometry, slice(None), rows[:, None], traces), grid, solver, tol_arcsec,
                       tol_mm)
    n_bad = out["n_interfering_angles"].copy()
    n_bad[(out["min_clearance_mm"] < -INTERFERENCE_TOL_MM) & (n_bad == 0)] = 1
    out["n_interfering_angles"], out["is_interfering"] = n_bad, n_bad > 0
    out["n_evaluations"] = out["n_evaluations"] + grid.shape[0]
    return {k: out[k] for k in KEYS}


def measured_maxima(geometry, profile, start_deg: float = 0.0, stop_deg: float = 360.0, *,
                    grid_step_deg: float = DEFAULT_GRID_STEP_DEG, tol_arcsec: float = DEFAULT_TOL_ARCSEC,
                    tol_mm: float = DEFAULT_TOL_MM, solver: str = "exact") -> dict:
    """:func:`traced_maxima` of one reducer (``geometry.n == 1``) on its measured ``profile``, as Python
    scalars, with ``solver``, ``method`` ("refined") and ``refinement`` (the algorithm). Each objective
    is within ``tol`` of its supremum under the module's assumption (KE within 2·tol).
    """
    if geometry.n != 1:
        raise ValueError(f"measured_maxima takes one reducer, got {geometry.n}")
    out = traced_maxima(geometry, [profile], start_deg, stop_deg, grid_step_deg=grid_step_deg,
                        tol_arcsec=tol_arcsec, tol_mm=tol_mm, solver=solver)
    return {k: np.asarray(v)[0].item() for k, v in out.items()} | {"solver": solver, "method": "refined",
                                                                   "refinement": METHOD}
