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

from engine.analysis import input_grid_deg
from engine.errors import is_failure

METHODS = ("refined", "grid")


@dataclass(frozen=True)
class MaximaMethod:
    """How each reducer's maxima are obtained: ``refined`` (continuous angle) or ``grid`` of ``step_deg``."""

    method: str = "refined"
    start_deg: float = 0.0
    stop_deg: float = 360.0
    step_deg: float = 10.0
    solver: str = "exact"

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
    from engine.exact_numba import INTERFERENCE_TOL_MM

    r = executor.maxima(geometry, how.start_deg, how.stop_deg, ke_limit_arcsec=ke_limit_arcsec,
                        backlash_limit_arcsec=backlash_limit_arcsec)
    interf = np.asarray(r["is_interfering"], bool).copy()
    bounded = np.asarray(r["is_bounded_only"], bool)
    ke_val, bl_val = r["max_ke_arcsec"].copy(), r["max_backlash_arcsec"].copy()
    clearance = np.asarray(r["min_clearance_mm"], float).copy()
    with np.errstate(invalid="ignore"):
        clear_proven = r["min_clearance_bound_mm"] >= -INTERFERENCE_TOL_MM
        ke_fail_proven = interf | (ke_val > ke_limit_arcsec)
        bl_fail_proven = interf | (bl_val > backlash_limit_arcsec)
        ke_pass_proven = ~interf & clear_proven & (r["max_ke_bound_arcsec"] <= ke_limit_arcsec)
        bl_pass_proven = ~interf & clear_proven & (r["max_backlash_bound_arcsec"] <= backlash_limit_arcsec)
    open_ = bounded & ~((ke_fail_proven | ke_pass_proven) & (bl_fail_proven | bl_pass_proven))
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
