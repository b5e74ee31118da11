"""Kernels of assemblies whose disks carry measured profiles (docs/assemblies.md, docs/measured-profiles.md).

Only the per-disk kernel changes: a measured disk's lag, lead and clearance at φ_d = φ1 + crank_offset[d]
come from the measured exact or TPDPM kernel (engine/measured_numba.py) instead of the parametric one;
the output's combination (ideal output, output-pin holes, binding) is
:func:`engine.assembly_numba.combine_curves`, unchanged. The Python side: engine/assembly_measured.py.
"""
from __future__ import annotations

import math

import numpy as np

from .accelerate import njit
from .assembly_numba import combine_angle, combine_curves, disk_constants
from .exact_numba import exact_angle, exact_curves
from .measured_numba import CURVATURE_MARGIN, measured_exact_angle, measured_exact_curves, measured_tpdpm_curves
from .tpdpm_numba import tpdpm_angle, tpdpm_curves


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
