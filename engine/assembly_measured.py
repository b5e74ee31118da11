"""Assemblies whose disks carry measured profiles (docs/assemblies.md, docs/measured-profiles.md).

Disk d of an assembly has either its parametric profile (Rg, rg, eg and tooth angles of
:class:`engine.assembly.AssemblyGeometry`) or a measured one (per-tooth splines,
:class:`engine.measured_profile.MeasuredProfile`, in the disk's own frame). Only the per-disk kernel
changes: a measured disk's lag, lead and clearance at φ_d = φ1 + crank_offset[d] come from the
measured exact or TPDPM kernel (engine/measured_numba.py) instead of the parametric one; the output's
combination (ideal output, output-pin holes, binding) is :func:`engine.assembly_numba.combine_curves`,
unchanged. With no measured disk the curves are those of :func:`engine.assembly_numba.assembly_curves`
bit for bit; one measured disk with the ideal output gives ``engine.analyze(..., profile=)``'s curves.

Refined maxima (:func:`measured_assembly_maxima`) are engine/assembly_maxima_numba.py's, the same
code with the disks' profiles passed down to its single-angle output. The kernels:
engine/assembly_measured_numba.py.
"""
from __future__ import annotations

import numpy as np

from .analysis import RAD_TO_ARCSEC, SOLVERS
from .assembly_batch_numba import N_SUMMARY, grid_summary
from .assembly_maxima_numba import refine_assembly
from .assembly_measured_numba import measured_assembly_angle, measured_assembly_curves

__all__ = ["measured_assembly_angle", "measured_assembly_curves", "measured_assembly_maxima", "stack_profiles"]


def stack_profiles(profiles, disks: int, nc: int) -> tuple:
    """``(measured, knots, count, coef_x, coef_y)``: the disks' profiles as padded arrays.

    ``profiles``: N entries, each a MeasuredProfile or None (parametric). ``measured`` (N,) bool;
    the spline arrays carry a leading disk axis, padded to the longest trace (a parametric disk's
    entry is a placeholder the kernels never read).
    """
    profiles = list(profiles)
    if len(profiles) != disks:
        raise ValueError(f"profiles: needs {disks} entries (one per disk, None for parametric), got {len(profiles)}")
    for d, p in enumerate(profiles):
        if p is not None and p.nc != nc:
            raise ValueError(f"profile.teeth of disk {d + 1}: {p.nc} teeth, the design has nc = {nc}")
    m = max([p.knots.shape[1] for p in profiles if p is not None] + [2])
    measured = np.array([p is not None for p in profiles])
    knots = np.zeros((disks, nc, m))
    knots[:, :, 1:] = 1.0
    count = np.full((disks, nc), 2, np.int64)
    coef_x, coef_y = np.zeros((disks, nc, m - 1, 4)), np.zeros((disks, nc, m - 1, 4))
    for d, p in enumerate(profiles):
        if p is None:
            continue
        k = p.knots.shape[1]
        knots[d, :, :k], knots[d, :, k:] = p.knots, p.knots[:, -1:]
        count[d] = p.count
        coef_x[d, :, :k - 1], coef_y[d, :, :k - 1] = p.coef_x, p.coef_y
    return measured, knots, count, coef_x, coef_y


def _curves(geometry, profiles, rad: np.ndarray, solver: str) -> tuple:
    """Grid curves of assembly 0 of ``geometry`` (the arrays of ``measured_assembly_curves``)."""
    m, N = rad.shape[0], geometry.disks
    d_lag, d_lead, d_clear = np.empty((N, m)), np.empty((N, m)), np.empty((N, m))
    d_pin_lag, d_pin_lead = np.empty((N, m), np.int64), np.empty((N, m), np.int64)
    h_lo, h_hi = np.empty((N, m)), np.empty((N, m))
    lag, lead = np.empty(m), np.empty(m)
    at_lag, at_lead, state = np.empty(m, np.int64), np.empty(m, np.int64), np.empty(m, np.int64)
    measured_assembly_curves(*geometry.kernel_args(0), rad, solver == "tpdpm",
                             *stack_profiles(profiles, geometry.disks, geometry.nc),
                             d_lag, d_lead, d_pin_lag, d_pin_lead, d_clear, h_lo, h_hi, lag, lead, at_lag, at_lead,
                             state)
    return d_lag, d_lead, d_pin_lag, d_pin_lead, d_clear, h_lo, h_hi, lag, lead, at_lag, at_lead, state


def measured_assembly_maxima(geometry, profiles, input_deg, solver: str = "exact", *, refine: bool = True,
                             tol_arcsec: float = 1e-4, tol_mm: float = 1e-7) -> dict:
    """Summaries of the single assembly in ``geometry`` with disk profiles ``profiles`` (per disk a
    MeasuredProfile or None), the keys of ``engine.assembly_batch.evaluate_assemblies`` as scalars.

    ``refine``: extrema over the continuous input angle between the first and last of ``input_deg``
    (increasing, at most 1° apart advised), by the module's golden-section refinement, within
    ``tol_arcsec`` per extremum (KE twice that) and ``tol_mm``, under the assumption of
    engine/assembly_maxima_numba.py (each maximum in a refined bracket, unimodal there);
    ``n_evaluations`` counts the single-angle evaluations beyond the grid. Otherwise grid maxima.
    """
    from .assembly_batch import SUMMARY_COLUMNS

    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {SOLVERS}, got {solver!r}")
    if geometry.n != 1:
        raise ValueError(f"measured_assembly_maxima takes one assembly, got {geometry.n}")
    rad = np.ascontiguousarray(np.deg2rad(np.asarray(input_deg, dtype=float)))
    if rad.ndim != 1 or rad.shape[0] == 0:
        raise ValueError("input_deg: needs at least one angle")
    if refine and np.any(np.diff(rad) <= 0):
        raise ValueError("input_deg: must be increasing to refine the maxima")
    d_lag, d_lead, d_pin_lag, d_pin_lead, d_clear, h_lo, h_hi, lag, lead, at_lag, at_lead, state = \
        _curves(geometry, profiles, rad, solver)
    row = np.empty(N_SUMMARY + 1)
    if refine:
        cols = np.arange(rad.shape[0])
        # contact ids as engine.assembly_maxima_numba.batch_refined encodes them (disk·64 + pin, −1: none)
        lag_branch = np.where(at_lag > 0, at_lag * 64 + d_pin_lag[np.maximum(at_lag - 1, 0), cols], -1)
        lead_branch = np.where(at_lead > 0, at_lead * 64 + d_pin_lead[np.maximum(at_lead - 1, 0), cols], -1)
        args = geometry.kernel_args(0)
        wx, wy = args[12], args[13]
        geo = (*args[:14], np.hypot(wx, wy), np.arctan2(wy, wx), *args[14:])
        prof = stack_profiles(profiles, geometry.disks, geometry.nc)
        refine_assembly(geo, rad, lag, lead, state, d_clear, np.ascontiguousarray(lag_branch, dtype=np.int64),
                        np.ascontiguousarray(lead_branch, dtype=np.int64), solver == "tpdpm",
                        float(tol_arcsec) / RAD_TO_ARCSEC, float(tol_mm), row, prof)
    else:
        grid_summary(lag, lead, state, d_clear, row)
        row[N_SUMMARY] = 0
    out = {c: float(row[k]) for k, c in enumerate(SUMMARY_COLUMNS)}
    for c in ("n_interfering_angles", "n_hole_interfering_angles", "n_binding_angles"):
        out[c] = int(out[c])
    out["is_interfering"] = out["n_interfering_angles"] > 0
    out["is_binding"] = out["n_binding_angles"] > 0
    out["n_evaluations"] = int(row[N_SUMMARY])
    return out
