"""Assemblies whose disks carry measured profiles (docs/assemblies.md, docs/measured-profiles.md).

Disk d of an assembly has either its parametric profile (Rg, rg, eg and tooth angles of
:class:`engine.assembly.AssemblyGeometry`) or a measured one (per-tooth splines,
:class:`engine.measured_profile.MeasuredProfile`, in the disk's own frame). Only the per-disk kernel
changes: a measured disk's lag, lead and clearance at φ_d = φ1 + crank_offset[d] come from the
measured exact or TPDPM kernel (engine/measured_numba.py) instead of the parametric one; the output's
combination (ideal output, output-pin holes, binding) is :func:`engine.assembly_numba.combine_curves`,
unchanged. With no measured disk the curves are those of :func:`engine.assembly_numba.assembly_curves`
bit for bit; one measured disk with the ideal output gives ``engine.analyze(..., profile=)``'s curves.

Refined maxima (:func:`measured_assembly_maxima`) follow engine/assembly_maxima_numba.py's method on
this module's single-angle output: grid candidates (grid local maxima of each objective, and for
−δ− and the backlash the grid intervals where the contact disk or pin changes), refined by
golden-section search in order of decreasing ceiling while the ceiling exceeds the best value found.
"""
from __future__ import annotations

import math

import numpy as np

from .accelerate import njit
from .analysis import RAD_TO_ARCSEC, SOLVERS
from .assembly_batch_numba import N_SUMMARY, grid_summary
from .assembly_maxima_numba import GOLD, MARGIN, MAX_STEPS, N_OBJ, XTOL_RAD, objectives
from .assembly_numba import (BINDING, BINDING_TOL_RAD, HOLE_INTERFERING, INTERFERING, WORK_ROWS, combine_angle,
                             combine_curves, disk_constants)
from .errors import INTERFERENCE_TOL_MM
from .exact_numba import exact_angle, exact_curves
from .measured_numba import CURVATURE_MARGIN, measured_exact_angle, measured_exact_curves, measured_tpdpm_curves
from .tpdpm_numba import tpdpm_angle, tpdpm_curves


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


@njit
def measured_assembly_curves(pin_x, pin_y, pin_r, Rg, rg, eg, ea, teeth, nc, crank_offset, output_shift,
                             has_output, wx, wy, wr, hx, hy, hr, input_rad, use_tpdpm,
                             measured, knots, count, coef_x, coef_y,
                             disk_lag, disk_lead, disk_pin_lag, disk_pin_lead, disk_clearance, hole_lo, hole_hi,
                             lag, lead, disk_at_lag, disk_at_lead, state):
    """:func:`engine.assembly_numba.assembly_curves` (same arguments and outputs) with disk d on its
    measured profile where ``measured[d]`` (spline arrays from :func:`stack_profiles`)."""
    n_disks = Rg.shape[0]
    m = input_rad.shape[0]
    phi = np.empty(m)
    w_len, w_arg = np.empty(wx.shape[0]), np.empty(wx.shape[0])
    for k in range(wx.shape[0]):
        w_len[k], w_arg[k] = math.hypot(wx[k], wy[k]), math.atan2(wy[k], wx[k])
    kappa = np.empty(n_disks)
    has_pitch = np.empty(n_disks, np.bool_)
    disk_constants(Rg, eg, teeth, nc, kappa, has_pitch)
    for d in range(n_disks):
        for i in range(m):
            phi[i] = input_rad[i] + crank_offset[d]
        if measured[d] and use_tpdpm:
            measured_tpdpm_curves(pin_x, pin_y, pin_r, ea[d], knots[d], count[d], coef_x[d], coef_y[d], nc, phi,
                                  disk_lag[d], disk_lead[d], disk_pin_lag[d], disk_pin_lead[d], disk_clearance[d])
        elif measured[d]:
            measured_exact_curves(pin_x, pin_y, pin_r, ea[d], knots[d], count[d], coef_x[d], coef_y[d], nc, kappa[d],
                                  phi, disk_lag[d], disk_lead[d], disk_pin_lag[d], disk_pin_lead[d],
                                  disk_clearance[d])
        elif use_tpdpm:
            tpdpm_curves(pin_x, pin_y, pin_r, Rg[d], rg[d], eg[d], ea[d], teeth[d], nc, phi,
                         disk_lag[d], disk_lead[d], disk_pin_lag[d], disk_pin_lead[d], disk_clearance[d])
        else:
            exact_curves(pin_x, pin_y, pin_r, Rg[d], rg[d], eg[d], ea[d], teeth[d], nc, phi,
                         disk_lag[d], disk_lead[d], disk_pin_lag[d], disk_pin_lead[d], disk_clearance[d])
    combine_curves(disk_lag, disk_lead, input_rad, nc, ea, crank_offset, output_shift, has_output, wx, wy, w_len, w_arg,
                   wr, hx, hy, hr, hole_lo, hole_hi, lag, lead, disk_at_lag, disk_at_lead, state)


@njit
def measured_assembly_angle(pin_x, pin_y, pin_r, Rg, rg, eg, ea, teeth, nc, crank_offset, output_shift,
                            has_output, wx, wy, w_len, w_arg, wr, hx, hy, hr, phi1, use_tpdpm,
                            measured, knots, count, coef_x, coef_y, kappa, has_pitch, work, tpdpm_state,
                            disk_lag, disk_lead, hole_lo, hole_hi):
    """:func:`engine.assembly_numba.assembly_angle` (lag, lead, state, min clearance at φ1) with the
    measured disks on their measured single-angle kernels."""
    gmin = math.inf
    one = np.empty(1)
    o_lag, o_lead, o_clear = np.empty(1), np.empty(1), np.empty(1)
    o_pl, o_pd = np.empty(1, np.int64), np.empty(1, np.int64)
    for d in range(Rg.shape[0]):
        phi_d = phi1 + crank_offset[d]
        if measured[d] and use_tpdpm:
            one[0] = phi_d
            measured_tpdpm_curves(pin_x, pin_y, pin_r, ea[d], knots[d], count[d], coef_x[d], coef_y[d], nc, one,
                                  o_lag, o_lead, o_pl, o_pd, o_clear)
            a, b, c = o_lag[0], o_lead[0], o_clear[0]
        elif measured[d]:
            a, b, _, _, c = measured_exact_angle(pin_x, pin_y, pin_r, ea[d], knots[d], count[d], coef_x[d], coef_y[d],
                                                 nc, phi_d, kappa[d] * CURVATURE_MARGIN, work[0], work[1], work[2],
                                                 False)
        elif use_tpdpm:
            a, b, _, _, c = tpdpm_angle(pin_x, pin_y, pin_r, Rg[d], rg[d], eg[d], ea[d], teeth[d], nc, phi_d,
                                        work[3], work[4], work[5], work[6], work[7], tpdpm_state)
        else:
            a, b, _, _, c = exact_angle(pin_x, pin_y, pin_r, Rg[d], rg[d], eg[d], ea[d], teeth[d], has_pitch[d], nc,
                                        phi_d, kappa[d], work[0], work[1], work[2], False)
        disk_lag[d], disk_lead[d] = a, b
        gmin = min(gmin, c)
    lag, lead, st = combine_angle(disk_lag, disk_lead, phi1, nc, ea, crank_offset, output_shift, has_output, wx, wy,
                                  w_len, w_arg, wr, hx, hy, hr, hole_lo, hole_hi)
    return lag, lead, st, gmin


@njit
def _evaluate(phi1, geo, prof, use_tpdpm, kappa, has_pitch, work, tstate, d_lag, d_lead, h_lo, h_hi, vals, best,
              flags):
    """Objectives at φ1 into ``vals``; raise ``best``; flags: [0] interference, [1] hole interference,
    [2] binding seen, [3] evaluations."""
    (pin_x, pin_y, pin_r, Rg, rg, eg, ea, teeth, nc, crank_offset, output_shift, has_output, wx, wy, w_len, w_arg,
     wr, hx, hy, hr) = geo
    measured, knots, count, coef_x, coef_y = prof
    lag, lead, st, gmin = measured_assembly_angle(pin_x, pin_y, pin_r, Rg, rg, eg, ea, teeth, nc, crank_offset,
                                                  output_shift, has_output, wx, wy, w_len, w_arg, wr, hx, hy, hr,
                                                  phi1, use_tpdpm, measured, knots, count, coef_x, coef_y, kappa,
                                                  has_pitch, work, tstate, d_lag, d_lead, h_lo, h_hi)
    objectives(lag, lead, st, gmin, vals)
    for o in range(N_OBJ):
        if vals[o] > best[o]:
            best[o] = vals[o]
    if st == INTERFERING or st == HOLE_INTERFERING:
        flags[0] = 1
    if st == HOLE_INTERFERING:
        flags[1] = 1
    if st == BINDING:
        flags[2] = 1
    flags[3] += 1


@njit
def _golden(o, a, fa, b, fb, c, fc, tol, geo, prof, use_tpdpm, kappa, has_pitch, work, tstate, d_lag, d_lead, h_lo,
            h_hi, vals, best, flags):
    """Golden-section search for the maximum of objective ``o`` on [a, c] from the triple (a, b, c)."""
    for _ in range(MAX_STEPS):
        top = max(fa, fb, fc)
        if top == -math.inf or c - a < XTOL_RAD or top - min(fa, fb, fc) <= tol:
            break
        x = b + GOLD * (c - b) if c - b > b - a else b - GOLD * (b - a)
        _evaluate(x, geo, prof, use_tpdpm, kappa, has_pitch, work, tstate, d_lag, d_lead, h_lo, h_hi, vals, best,
                  flags)
        fx = vals[o]
        if fx > fb:
            if x > b:
                a, fa = b, fb
            else:
                c, fc = b, fb
            b, fb = x, fx
        elif x > b:
            c, fc = x, fx
        else:
            a, fa = x, fx


@njit
def refine_measured_assembly(geo, prof, x, lag, lead, state, disk_clearance, lag_branch, lead_branch, use_tpdpm,
                             tol_rad, tol_mm, row):
    """Refined summary ``row`` (N_SUMMARY + 1: the grid summary's columns, then the evaluations beyond
    the grid) of one assembly from its grid curves at input angles ``x`` (rad, increasing).

    ``lag_branch, lead_branch``: per grid angle an id of the contact (disk and pin) at the lag and
    the lead; where it changes between two grid angles, −δ− and the backlash get that interval as a
    candidate too.
    """
    Rg, eg, teeth, nc = geo[3], geo[5], geo[7], geo[8]
    n_disks, npins = Rg.shape[0], geo[0].shape[0]
    kappa, has_pitch = np.empty(n_disks), np.empty(n_disks, np.bool_)
    disk_constants(Rg, eg, teeth, nc, kappa, has_pitch)
    work, tstate = np.empty((WORK_ROWS, npins)), np.zeros(3)
    d_lag, d_lead, h_lo, h_hi = np.empty(n_disks), np.empty(n_disks), np.empty(n_disks), np.empty(n_disks)
    grid_summary(lag, lead, state, disk_clearance, row)
    m = x.shape[0]
    F = np.empty((m, N_OBJ))
    best = np.full(N_OBJ, -math.inf)
    for i in range(m):
        gmin = math.inf
        for d in range(n_disks):
            gmin = min(gmin, disk_clearance[d, i])
        objectives(lag[i], lead[i], state[i], gmin, F[i])
        for o in range(N_OBJ):
            best[o] = max(best[o], F[i, o])
    vals = np.empty(N_OBJ)
    flags = np.zeros(4, np.int64)
    tol = np.array([tol_rad, tol_rad, tol_rad, tol_mm, tol_rad])
    for o in range(N_OBJ):
        # candidates: (ceiling, lo index, mid index or -1, hi index)
        ceil = np.empty(2 * m)
        lo_i, mid_i, hi_i = np.empty(2 * m, np.int64), np.empty(2 * m, np.int64), np.empty(2 * m, np.int64)
        nk = 0
        for i in range(m):
            f = F[i, o]
            if f == -math.inf:
                continue
            left = F[i - 1, o] if i > 0 else f
            right = F[i + 1, o] if i < m - 1 else f
            if f >= left and f >= right and m > 1:
                low = min(left, right)
                ceil[nk] = f + MARGIN * (f - low if low > -math.inf else 0.0) + tol[o]
                lo_i[nk], mid_i[nk], hi_i[nk] = max(i - 1, 0), i, min(i + 1, m - 1)
                nk += 1
            if (o == 1 or o == 2) and i < m - 1 and F[i + 1, o] > -math.inf:
                changed = lead_branch[i] != lead_branch[i + 1] if o == 2 else False
                if lag_branch[i] != lag_branch[i + 1] or changed:
                    g = F[i + 1, o]
                    ceil[nk] = max(f, g) + MARGIN * abs(g - f) + tol[o]
                    lo_i[nk], mid_i[nk], hi_i[nk] = i, -1, i + 1
                    nk += 1
        order = np.argsort(-ceil[:nk])
        for r in range(nk):
            k = order[r]
            if ceil[k] <= best[o]:
                break
            a, c = x[lo_i[k]], x[hi_i[k]]
            fa, fc = F[lo_i[k], o], F[hi_i[k], o]
            if mid_i[k] >= 0 and lo_i[k] < mid_i[k] < hi_i[k]:
                b, fb = x[mid_i[k]], F[mid_i[k], o]
            else:
                b = a + GOLD * (c - a) if fc >= fa else c - GOLD * (c - a)
                _evaluate(b, geo, prof, use_tpdpm, kappa, has_pitch, work, tstate, d_lag, d_lead, h_lo, h_hi, vals,
                          best, flags)
                fb = vals[o]
            _golden(o, a, fa, b, fb, c, fc, tol[o], geo, prof, use_tpdpm, kappa, has_pitch, work, tstate, d_lag,
                    d_lead, h_lo, h_hi, vals, best, flags)
    if best[0] > -math.inf and best[1] > -math.inf:
        row[0] = (best[0] + best[1]) * RAD_TO_ARCSEC
        row[1] = best[2] * RAD_TO_ARCSEC
    if best[3] > -math.inf:
        row[6] = -best[3]
    if flags[0] and row[2] == 0:
        row[2] = 1
    if flags[1] and row[3] == 0:
        row[3] = 1
    if (flags[2] or best[4] > BINDING_TOL_RAD) and row[4] == 0:
        row[4] = 1
    if row[4] > 0 and best[4] > -math.inf:
        row[5] = max(best[4], 0.0) * RAD_TO_ARCSEC
    if row[6] < -INTERFERENCE_TOL_MM and row[2] == 0:
        row[2] = 1
    row[N_SUMMARY] = flags[3]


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
        pin_lag = np.where(at_lag > 0, d_pin_lag[np.maximum(at_lag - 1, 0), cols], 0)
        pin_lead = np.where(at_lead > 0, d_pin_lead[np.maximum(at_lead - 1, 0), cols], 0)
        args = geometry.kernel_args(0)
        wx, wy = args[12], args[13]
        geo = (*args[:14], np.hypot(wx, wy), np.arctan2(wy, wx), *args[14:])
        prof = stack_profiles(profiles, geometry.disks, geometry.nc)
        refine_measured_assembly(geo, prof, rad, lag, lead, state, d_clear,
                                 np.ascontiguousarray(at_lag * 100000 + pin_lag),
                                 np.ascontiguousarray(at_lead * 100000 + pin_lead), solver == "tpdpm",
                                 float(tol_arcsec) / RAD_TO_ARCSEC, float(tol_mm), row)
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
