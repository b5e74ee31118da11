"""Thin public API over the kernels: one reducer in, KE / backlash curves and maxima out.

Kernel modules are imported lazily so ``import engine`` compiles nothing.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import ReducerGeometry
from .records import RAD_TO_ARCSEC, Reducer, disk_curves, one, output_curves, single_disk_batch, traces_of

SOLVERS = ("exact", "tpdpm")
#: how a reducer's maxima are obtained: "refined" over the continuous input angle (engine.maxima,
#: engine.suprema), "grid" on the input grid only (the thesis); the one list every option and setting checks
MAXIMA_METHODS = ("refined", "grid")


#: most input angles per reducer (1° steps over a turn are 361; 10^6 is a 0.00036° step over a turn,
#: 56 MB of kernel work arrays per worker): a larger grid is refused naming input.step_deg
MAX_INPUT_ANGLES = 1_000_000


def input_angle_count(start_deg: float, stop_deg: float, step_deg: float) -> int:
    """Number of angles of :func:`input_grid_deg`, checked: finite, ordered, at most MAX_INPUT_ANGLES.

    Bad values raise ``ValueError`` naming ``input.<key>`` before anything is allocated.
    """
    for name, v in (("start_deg", start_deg), ("stop_deg", stop_deg), ("step_deg", step_deg)):
        if not np.isfinite(v):
            raise ValueError(f"input.{name}: must be finite, got {float(v)!r}")
    if step_deg <= 0:
        raise ValueError(f"input.step_deg: must be positive, got {float(step_deg)!r}")
    if stop_deg < start_deg:
        raise ValueError(f"input.stop_deg: must be >= start_deg ({float(start_deg)}), got {float(stop_deg)!r}")
    span = float(stop_deg) - float(start_deg)
    steps = span / float(step_deg) if np.isfinite(span) else np.inf
    if not steps < MAX_INPUT_ANGLES:
        raise ValueError(f"input.step_deg: {float(start_deg):g} to {float(stop_deg):g} deg in steps of "
                         f"{float(step_deg):g} deg is {steps + 1:.3g} angles, more than the {MAX_INPUT_ANGLES:,} "
                         "allowed per reducer: use a larger step_deg or a shorter range")
    return int(np.floor(steps + 1e-9)) + 1


def input_grid_deg(start_deg: float, stop_deg: float, step_deg: float) -> np.ndarray:
    """Inclusive input grid start, start+step, …, stop (DESIGN.md §2), degrees.

    Parameters
    ----------
    start_deg, stop_deg : float
        First and last input crank angle φ1, degrees (``stop_deg`` is included when on the grid).
    step_deg : float
        Grid step, degrees, > 0.

    Returns
    -------
    numpy.ndarray
        The input angles, degrees; at most :data:`MAX_INPUT_ANGLES`. Bad values raise ``ValueError``
        naming ``input.<key>`` (:func:`input_angle_count`).
    """
    count = input_angle_count(start_deg, stop_deg, step_deg)
    return start_deg + step_deg * np.arange(count)


@dataclass(frozen=True)
class Analysis:
    """KE and backlash of one reducer over an input grid (all angles arcsec, NaN = interfering).

    The single disk's view; an assembly's analysis (:class:`engine.assembly.AssemblyAnalysis`) is this
    with its disks' curves, states and binding added."""

    solver: str
    input_deg: np.ndarray
    lag_arcsec: np.ndarray
    lead_arcsec: np.ndarray
    contact_pin_lag: np.ndarray
    contact_pin_lead: np.ndarray
    clearance_mm: np.ndarray

    @property
    def is_interfering_at(self) -> np.ndarray:
        return np.isnan(self.lag_arcsec)

    @property
    def is_free_at(self) -> np.ndarray:
        """Angles with a lag and a lead (not interfering; for an assembly, not binding either)."""
        return ~np.isnan(self.lag_arcsec)

    @property
    def interference(self) -> bool:
        return bool(self.is_interfering_at.any())

    @property
    def n_interfering_angles(self) -> int:
        return int(self.is_interfering_at.sum())

    @property
    def ke_arcsec(self) -> np.ndarray:
        """KE(φ1) = δ−(φ1) − δ−(φ1_0), φ1_0 the first non-interfering angle (Eq. 2.25)."""
        ok = np.flatnonzero(self.is_free_at)
        if ok.size == 0:
            return np.full_like(self.lag_arcsec, np.nan)
        return self.lag_arcsec - self.lag_arcsec[ok[0]]

    @property
    def backlash_arcsec(self) -> np.ndarray:
        return self.lead_arcsec - self.lag_arcsec

    @property
    def max_ke_arcsec(self) -> float | None:
        """Peak-to-peak KE over the non-interfering angles; None if every angle interferes."""
        lag = self.lag_arcsec[self.is_free_at]
        return float(lag.max() - lag.min()) if lag.size else None

    @property
    def max_backlash_arcsec(self) -> float | None:
        bl = self.backlash_arcsec[self.is_free_at]
        return float(bl.max()) if bl.size else None

    @property
    def min_clearance_mm(self) -> float:
        return float(self.clearance_mm.min())


def analyze(geometry: ReducerGeometry, input_deg, solver: str = "exact", profile=None) -> Analysis:
    """Lag/lead curves of the single reducer in ``geometry`` at ``input_deg`` (degrees).

    Parameters
    ----------
    geometry : ReducerGeometry
        Exactly one reducer (``geometry.n == 1``); use ``engine.batch.evaluate`` for many.
    input_deg : array_like
        Input crank angles φ1, degrees.
    solver : {"exact", "tpdpm"}
        ``exact``: clearance roots to 1e-13 rad (DESIGN.md §4); ``tpdpm``: the thesis's discrete
        method (§2.6–2.7, 0.1″ steps).
    profile : engine.measured_profile.MeasuredProfile, optional
        A measured disk profile used instead of the geometry's parametric one (its Rg, rg, eg and
        tooth angles are then ignored; pins and crank still come from ``geometry``).

    Returns
    -------
    Analysis
        Lag δ−, lead δ+ (arcsec), contact pins and min clearance at every angle; KE (Eq. 2.25),
        backlash and their maxima as properties.
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {SOLVERS}, got {solver!r}")
    if geometry.n != 1:
        raise ValueError(f"analyze takes one reducer, got {geometry.n}; use engine.batch.evaluate")
    input_deg = np.ascontiguousarray(np.asarray(input_deg, dtype=float))
    traces, rows = traces_of([profile], geometry.nc)
    reducer = one(single_disk_batch(geometry, slice(0, 1), rows[0], traces))
    disks, _ = curves(reducer, np.deg2rad(input_deg), solver)
    lag, lead, pin_lag, pin_lead, clearance = (a[0] for a in disks)
    return Analysis(
        solver=solver,
        input_deg=input_deg,
        lag_arcsec=lag * RAD_TO_ARCSEC,
        lead_arcsec=lead * RAD_TO_ARCSEC,
        contact_pin_lag=pin_lag,
        contact_pin_lead=pin_lead,
        clearance_mm=clearance,
    )


def curves(reducer: Reducer, input_rad: np.ndarray, solver: str):
    """The disks' and the output's curves of one reducer record (engine/records.py) at ``input_rad``:
    ``(DiskCurves (N, m), OutputCurves)`` from :func:`engine.assembly_numba.assembly_curves`."""
    from .assembly_numba import assembly_curves

    input_rad = np.ascontiguousarray(input_rad, dtype=float)
    m, N = input_rad.shape[0], reducer.disks.Rg.shape[0]
    disks, out = disk_curves(N, m), output_curves(N, m)
    assembly_curves(reducer, input_rad, solver == "tpdpm", disks, out)
    return disks, out
