"""Per-reducer KE / backlash maxima and min clearance over the continuous input angle.

The grid-free counterpart of :func:`engine.batch.evaluate`: same summary fields, but each value is
the extremum over every input angle in [start, stop], found by a grid plus a branch-and-bound on the
exact solver (the bound and its assumptions: :mod:`engine.maxima_numba`).
"""
from __future__ import annotations

import numpy as np

from .analysis import RAD_TO_ARCSEC
from .geometry import ReducerGeometry

METHOD = "refined"
#: coarse grid steps chosen by measurement (benchmarks/maxima.py): 1°–10° gave the same maxima on the
#: thesis zones and 3× wider; 5° costs 1.1–1.6× a 1° grid, and with limits 10° screens at 0.3–0.6× it
DEFAULT_GRID_STEP_DEG = 5.0
DEFAULT_SCREEN_STEP_DEG = 10.0
DEFAULT_TOL_ARCSEC = 1e-4
DEFAULT_TOL_MM = 1e-7


def thesis_range_deg(nc: int, full_cycle: bool = False) -> tuple[float, float]:
    """0–360° (thesis), or 0–360·nc° where every pin meets every tooth (thesis §5.2 item 3)."""
    return 0.0, 360.0 * (nc if full_cycle else 1)


def _grid_rad(start_deg: float, stop_deg: float, step_deg: float) -> np.ndarray:
    for name, v in (("start_deg", start_deg), ("stop_deg", stop_deg), ("grid_step_deg", step_deg)):
        if not np.isfinite(v):
            raise ValueError(f"{name}: must be finite, got {v!r}")
    if step_deg <= 0:
        raise ValueError(f"grid_step_deg: must be positive, got {step_deg!r}")
    if stop_deg < start_deg:
        raise ValueError(f"stop_deg: must be >= start_deg ({start_deg}), got {stop_deg!r}")
    count = max(1, int(np.ceil((stop_deg - start_deg) / step_deg - 1e-9)))
    return np.deg2rad(np.linspace(start_deg, stop_deg, count + 1))


def maxima(geometry: ReducerGeometry, start_deg: float = 0.0, stop_deg: float | None = None, *,
           full_cycle: bool = False, grid_step_deg: float | None = None,
           tol_arcsec: float = DEFAULT_TOL_ARCSEC, tol_mm: float = DEFAULT_TOL_MM,
           ke_limit_arcsec: float | None = None, backlash_limit_arcsec: float | None = None,
           refine: bool = True, chunk: int = 64) -> dict:
    """Extrema of KE, backlash and clearance of every reducer over φ1 ∈ [start_deg, stop_deg].

    ``stop_deg`` defaults to 360° (or 360·nc° with ``full_cycle``). With both limits given, a reducer
    whose grid bounds already decide pass/fail (fail: value > limit or interference) is not refined;
    with ``refine=False`` neither is one they leave undecided (``passes_limits`` −1, bounded only: a
    screen, for a finer grid or a full refinement to take up).
    ``grid_step_deg`` is the coarse grid (default 5°, or 10° with limits); ``tol_*`` the refinement
    tolerance on each extremum. Runs on the calling thread, ``chunk`` reducers per kernel call
    (spreading work over cores is the executor's job: ``pipelines.executor.Executor.maxima``).

    Returns numpy arrays of length n:
    ``max_ke_arcsec``, ``max_backlash_arcsec``, ``min_clearance_mm`` — the refined extrema, within
    ``tol`` of the supremum/infimum when refined; for a bounded-only reducer the best values found
    (lower bounds of max KE / backlash, an upper bound of the min clearance);
    ``max_ke_bound_arcsec``, ``max_backlash_bound_arcsec``, ``min_clearance_bound_mm`` — bounds on
    the other side (upper, upper, lower; +inf KE / backlash bounds for interfering reducers, whose
    values are the extrema over the clear stretches found);
    ``is_bounded_only`` — True where the values are only bounds (early exit or refinement budget);
    ``passes_limits`` — 1 pass, 0 fail, −1 undecided by bounds alone (only with limits);
    ``n_interfering_angles`` — interfering angles of the coarse grid, at least 1 when the refined
    min clearance interferes; ``is_interfering``; ``lag_max_deg``, ``lag_min_deg``, ``backlash_argmax_deg``,
    ``clearance_argmin_deg`` — where the extrema lie; ``n_evaluations`` — exact solves per reducer;
    and ``method`` (a str, ``"refined"``). KE and backlash are NaN when every evaluated angle interferes.
    """
    from .errors import INTERFERENCE_TOL_MM
    from .maxima_numba import Limits, maxima_batch
    from .records import single_disk_batch

    if stop_deg is None:
        stop_deg = thesis_range_deg(int(geometry.nc), full_cycle)[1]
    use_limits = ke_limit_arcsec is not None and backlash_limit_arcsec is not None
    if grid_step_deg is None:
        grid_step_deg = DEFAULT_SCREEN_STEP_DEG if use_limits else DEFAULT_GRID_STEP_DEG
    grid = _grid_rad(float(start_deg), float(stop_deg), float(grid_step_deg))
    ke_lim = float(ke_limit_arcsec) / RAD_TO_ARCSEC if use_limits else 0.0
    bl_lim = float(backlash_limit_arcsec) / RAD_TO_ARCSEC if use_limits else 0.0
    g = geometry
    n = g.n
    res = np.empty((n, 16))
    for lo in range(0, n, max(1, int(chunk))):
        s = slice(lo, min(lo + max(1, int(chunk)), n))
        maxima_batch(single_disk_batch(g, s), grid, float(tol_arcsec) / RAD_TO_ARCSEC, float(tol_mm),
                     Limits(use_limits, ke_lim, bl_lim, bool(refine)), res[s])

    best, arg, upper = res[:, 0:4], res[:, 4:8], res[:, 8:12]
    with np.errstate(invalid="ignore"):
        ke = (best[:, 0] + best[:, 1]) * RAD_TO_ARCSEC
        ke_up = (upper[:, 0] + upper[:, 1]) * RAD_TO_ARCSEC
    all_bad = ~np.isfinite(best[:, 0])
    ke[all_bad] = np.nan
    ke_up[all_bad] = np.nan
    bl = np.where(all_bad, np.nan, best[:, 2] * RAD_TO_ARCSEC)
    bl_up = np.where(all_bad, np.nan, upper[:, 2] * RAD_TO_ARCSEC)
    clearance = -best[:, 3]
    n_bad = res[:, 12].astype(np.int64)
    refined_bad = (clearance < -INTERFERENCE_TOL_MM) & (n_bad == 0)
    n_bad[refined_bad] = 1
    # between interfering angles δ± are unbounded: no proven upper bound for interfering reducers
    ke_up[n_bad > 0] = np.inf
    bl_up[n_bad > 0] = np.inf
    return {
        "max_ke_arcsec": ke,
        "max_backlash_arcsec": bl,
        "n_interfering_angles": n_bad,
        "min_clearance_mm": clearance,
        "is_interfering": n_bad > 0,
        "max_ke_bound_arcsec": ke_up,
        "max_backlash_bound_arcsec": bl_up,
        "min_clearance_bound_mm": -upper[:, 3],
        "is_bounded_only": res[:, 13] > 0.5,
        "passes_limits": np.where(res[:, 15] < 0, -1, 1 - res[:, 15]).astype(np.int64),
        "lag_max_deg": np.rad2deg(arg[:, 0]),
        "lag_min_deg": np.rad2deg(arg[:, 1]),
        "backlash_argmax_deg": np.rad2deg(arg[:, 2]),
        "clearance_argmin_deg": np.rad2deg(arg[:, 3]),
        "n_evaluations": res[:, 14].astype(np.int64),
        "method": METHOD,
    }
