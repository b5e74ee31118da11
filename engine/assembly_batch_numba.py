"""Batch kernel of many assemblies on one input grid: the loop over assemblies and their summaries, compiled.

Every assembly is :func:`engine.assembly_numba.assembly_curves` on the grid (the same calls, so the
same bits as one assembly at a time); its summary row (``SUMMARY`` order, docs/assemblies.md) is
reduced from the curves here instead of in numpy. Arrays carry the leading reducer axis of
:class:`engine.assembly.AssemblyGeometry`; for the ideal output the output-pin arrays are (n, 1) and
(n, N, 1) placeholders with ``has_output`` False.
"""
import math

import numpy as np

from .accelerate import njit
from .analysis import RAD_TO_ARCSEC
from .assembly_numba import BINDING, FREE, HOLE_INTERFERING, INTERFERING, assembly_curves

#: summary row: max KE ″, max backlash ″, interfering angles, hole-interfering angles, binding angles,
#: max binding overlap ″, min clearance mm (engine.assembly_batch.SUMMARY_COLUMNS)
N_SUMMARY = 7


@njit
def grid_summary(lag, lead, state, disk_clearance, row):
    """Fill ``row`` (N_SUMMARY,) from one assembly's output curves on the grid.

    Max KE = max − min of the lag over free angles, max backlash = max of lead − lag there (NaN when
    no angle is free); interfering angles count pin-ring and hole interference; the binding overlap
    is the largest lag − lead over binding angles (NaN when none); the min clearance is the smallest
    of every disk's clearance at every angle (NaN if any is NaN, as numpy's min).
    """
    lag_hi, lag_lo, bl, overlap = -math.inf, math.inf, -math.inf, -math.inf
    n_free, n_bad, n_hole, n_bind = 0, 0, 0, 0
    for i in range(state.shape[0]):
        st = state[i]
        if st == FREE:
            n_free += 1
            lag_hi = max(lag_hi, lag[i])
            lag_lo = min(lag_lo, lag[i])
            bl = max(bl, lead[i] - lag[i])
        elif st == BINDING:
            n_bind += 1
            overlap = max(overlap, lag[i] - lead[i])
        elif st == INTERFERING or st == HOLE_INTERFERING:
            n_bad += 1
            if st == HOLE_INTERFERING:
                n_hole += 1
    clearance = math.inf
    for d in range(disk_clearance.shape[0]):
        for i in range(disk_clearance.shape[1]):
            c = disk_clearance[d, i]
            if math.isnan(c):
                clearance = math.nan
                break
            clearance = min(clearance, c)
        if math.isnan(clearance):
            break
    row[0] = (lag_hi - lag_lo) * RAD_TO_ARCSEC if n_free else math.nan
    row[1] = bl * RAD_TO_ARCSEC if n_free else math.nan
    row[2] = n_bad
    row[3] = n_hole
    row[4] = n_bind
    row[5] = overlap * RAD_TO_ARCSEC if n_bind else math.nan
    row[6] = clearance


@njit
def batch_grid(pin_x, pin_y, pin_r, Rg, rg, eg, ea, teeth, nc, crank_offset, output_shift, has_output,
               wx, wy, wr, hx, hy, hr, input_rad, use_tpdpm, results):
    """Summary rows (``results``, (n, N_SUMMARY)) of assemblies 0..n−1 on ``input_rad``."""
    n, n_disks, m = pin_x.shape[0], Rg.shape[1], input_rad.shape[0]
    d_lag, d_lead, d_clear = np.empty((n_disks, m)), np.empty((n_disks, m)), np.empty((n_disks, m))
    d_pl, d_pd = np.empty((n_disks, m), np.int64), np.empty((n_disks, m), np.int64)
    h_lo, h_hi = np.empty((n_disks, m)), np.empty((n_disks, m))
    lag, lead = np.empty(m), np.empty(m)
    at_lag, at_lead, state = np.empty(m, np.int64), np.empty(m, np.int64), np.empty(m, np.int64)
    for r in range(n):
        assembly_curves(pin_x[r], pin_y[r], pin_r[r], Rg[r], rg[r], eg[r], ea[r], teeth[r], nc, crank_offset[r],
                        output_shift[r], has_output, wx[r], wy[r], wr[r], hx[r], hy[r], hr[r], input_rad, use_tpdpm,
                        d_lag, d_lead, d_pl, d_pd, d_clear, h_lo, h_hi, lag, lead, at_lag, at_lead, state)
        grid_summary(lag, lead, state, d_clear, results[r])
