"""Per-mode failure flags of reducers, from refined maxima screened by proven bounds, or from a grid.

A reducer fails on KE if it interferes or its max KE exceeds the KE limit, on backlash likewise
(DESIGN.md §5, ``engine.errors.is_failure``). With ``method = "refined"`` the maxima are the
extrema over the continuous input angle (``engine.maxima``, DESIGN.md §8) and the limits are passed
to the refinement: a reducer whose coarse-grid bounds already decide a mode is not refined. The
kernel decides a reducer as a whole (any mode failing, or every mode passing); here each *mode*
must be decided, so a reducer left with a mode its bounds do not decide (it failed one mode by
its bounds, the other is open) is refined in full. Every flag is therefore the flag the fully
refined maxima give: screening changes only cost. ``method = "grid"`` is the thesis's
approximation: maxima over the input grid (``engine.batch.evaluate``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from engine.analysis import MAXIMA_METHODS, input_grid_deg
from engine.errors import is_failure

METHODS = MAXIMA_METHODS
#: the staged screen of refined maxima (measured, docs/recommendations_measured.md): a 15° grid
#: (25 exact solves) decides most reducers of a design near its optimum; the few it leaves open get
#: the 10° grid (37 solves), then full refinement. Not coarser: on a 30° grid the backlash bound
#: falls below the refined maximum on some reducers (the curvature estimate from so few intervals is
#: too small); at 10°–20° it held on every reducer checked, and 15° keeps a factor two from 30°
SCREEN_STEPS_DEG = (15.0, 10.0)


@dataclass(frozen=True)
class MaximaMethod:
    """How each reducer's maxima are obtained: ``refined`` (continuous angle) or ``grid`` of ``step_deg``."""

    method: str = "refined"
    start_deg: float = 0.0
    stop_deg: float = 360.0
    step_deg: float = 10.0
    solver: str = "exact"
    #: refined maxima: the coarse grids of the limits screen, coarsest first (each screens only the
    #: reducers the previous one left open; the last is ``engine.maxima.DEFAULT_SCREEN_STEP_DEG``)
    screen_steps_deg: tuple = SCREEN_STEPS_DEG

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"maxima: must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.method == "grid":
            input_grid_deg(self.start_deg, self.stop_deg, self.step_deg)

    @property
    def label(self) -> str:
        """What the lake records in ``maxima_method``: ``refined`` or e.g. ``grid 10°``."""
        return "refined" if self.method == "refined" else f"grid {self.step_deg:g}°"


@dataclass(frozen=True)
class ModeFlags:
    """Failure flags of a batch of reducers and what they cost."""

    ke: np.ndarray  # KE failure (interference counted)
    backlash: np.ndarray
    interfering: np.ndarray
    n_refined: int  # reducers refined (not decided by bounds alone); grid: every reducer
    worst_ke_arcsec: float  # largest max KE found among non-interfering reducers (NaN if none)
    worst_backlash_arcsec: float
    #: per reducer, for ranking and margin models: the refined extrema, or for a reducer decided by its
    #: bounds alone the best values its coarse grid found (grid: the grid's extrema); NaN KE/backlash
    #: where every angle interferes
    min_clearance_mm: np.ndarray | None = None
    max_ke_arcsec: np.ndarray | None = None
    max_backlash_arcsec: np.ndarray | None = None


def _proven(r: dict, ke_limit_arcsec: float, backlash_limit_arcsec: float):
    """Per mode, what the bounds of a limits screen prove: (KE fails, backlash fails, KE passes, backlash passes)."""
    from engine.exact_numba import INTERFERENCE_TOL_MM

    interf = np.asarray(r["is_interfering"], bool)
    with np.errstate(invalid="ignore"):
        clear_proven = r["min_clearance_bound_mm"] >= -INTERFERENCE_TOL_MM
        ke_fail = interf | (r["max_ke_arcsec"] > ke_limit_arcsec)
        bl_fail = interf | (r["max_backlash_arcsec"] > backlash_limit_arcsec)
        ke_pass = ~interf & clear_proven & (r["max_ke_bound_arcsec"] <= ke_limit_arcsec)
        bl_pass = ~interf & clear_proven & (r["max_backlash_bound_arcsec"] <= backlash_limit_arcsec)
    return ke_fail, bl_fail, ke_pass, bl_pass


def _open(r: dict, ke_limit_arcsec: float, backlash_limit_arcsec: float) -> np.ndarray:
    """Reducers of a limits screen with a mode its bounds do not decide (a refined reducer is decided)."""
    ke_fail, bl_fail, ke_pass, bl_pass = _proven(r, ke_limit_arcsec, backlash_limit_arcsec)
    return np.asarray(r["is_bounded_only"], bool) & ~((ke_fail | ke_pass) & (bl_fail | bl_pass))


def _worst(values: np.ndarray, ok: np.ndarray) -> float:
    v = values[ok & np.isfinite(values)]
    return float(v.max()) if v.size else math.nan


def mode_flags(executor, geometry, how: MaximaMethod, ke_limit_arcsec: float,
               backlash_limit_arcsec: float) -> ModeFlags:
    """KE and backlash failure flags of every reducer of ``geometry`` on ``executor``."""
    if how.method == "grid":
        r = executor.evaluate(geometry, input_grid_deg(how.start_deg, how.stop_deg, how.step_deg), how.solver)
        interf = np.asarray(r["is_interfering"], bool)
        ke = is_failure(interf, r["max_ke_arcsec"], ke_limit_arcsec)
        bl = is_failure(interf, r["max_backlash_arcsec"], backlash_limit_arcsec)
        ok = ~interf
        return ModeFlags(ke, bl, interf, geometry.n, _worst(r["max_ke_arcsec"], ok),
                         _worst(r["max_backlash_arcsec"], ok), np.asarray(r["min_clearance_mm"], float),
                         np.asarray(r["max_ke_arcsec"], float), np.asarray(r["max_backlash_arcsec"], float))
    limits = dict(ke_limit_arcsec=ke_limit_arcsec, backlash_limit_arcsec=backlash_limit_arcsec, refine=False)
    # the screen: the coarsest grid first; a reducer it leaves open is screened again on the next grid,
    # and one the last grid leaves open is refined in full below
    r = executor.maxima(geometry, how.start_deg, how.stop_deg, grid_step_deg=how.screen_steps_deg[0], **limits)
    r = {k: np.array(v, copy=True) for k, v in r.items() if k != "method"}
    for step in how.screen_steps_deg[1:]:
        idx = np.flatnonzero(_open(r, ke_limit_arcsec, backlash_limit_arcsec))
        if idx.size == 0:
            break
        finer = executor.maxima(geometry[idx], how.start_deg, how.stop_deg, grid_step_deg=step, **limits)
        for k, v in r.items():
            v[idx] = finer[k]
    interf = np.asarray(r["is_interfering"], bool).copy()
    bounded = np.asarray(r["is_bounded_only"], bool)
    ke_val, bl_val = r["max_ke_arcsec"].copy(), r["max_backlash_arcsec"].copy()
    clearance = np.asarray(r["min_clearance_mm"], float).copy()
    ke_fail_proven, bl_fail_proven, _, _ = _proven(r, ke_limit_arcsec, backlash_limit_arcsec)
    open_ = _open(r, ke_limit_arcsec, backlash_limit_arcsec)
    n_refined = int((~bounded).sum())
    if open_.any():
        idx = np.flatnonzero(open_)
        full = executor.maxima(geometry[idx], how.start_deg, how.stop_deg)
        interf[idx] = full["is_interfering"]
        ke_val[idx], bl_val[idx] = full["max_ke_arcsec"], full["max_backlash_arcsec"]
        clearance[idx] = full["min_clearance_mm"]
        bounded = bounded.copy()
        bounded[idx] = False
        n_refined += idx.size
    # refined reducers: exact values; bounded-only ones: decided per mode by their bounds
    ke = np.where(bounded, ke_fail_proven, is_failure(interf, ke_val, ke_limit_arcsec))
    bl = np.where(bounded, bl_fail_proven, is_failure(interf, bl_val, backlash_limit_arcsec))
    ok = ~interf
    return ModeFlags(ke.astype(bool), bl.astype(bool), interf, n_refined, _worst(ke_val, ok), _worst(bl_val, ok),
                     clearance, ke_val, bl_val)
