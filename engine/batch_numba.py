"""Batch kernel: many reducers, one input grid, per-reducer KE/backlash summaries."""
import math

import numpy as np

from .accelerate import njit
from .exact_numba import exact_curves
from .tpdpm_numba import tpdpm_curves

RAD_TO_ARCSEC = 180.0 / math.pi * 3600.0


@njit
def summarize_curves(lag, lead, clearance):
    """(max KE, max backlash) in arcsec, interfering-angle count and min clearance of one curve set."""
    lag_min, lag_max, bl_max = math.inf, -math.inf, -math.inf
    n_bad = 0
    cmin = math.inf
    for i in range(lag.shape[0]):
        cmin = min(cmin, clearance[i])
        if math.isnan(lag[i]) or math.isnan(lead[i]):
            n_bad += 1
            continue
        lag_min = min(lag_min, lag[i])
        lag_max = max(lag_max, lag[i])
        bl_max = max(bl_max, lead[i] - lag[i])
    if n_bad == lag.shape[0]:
        return math.nan, math.nan, n_bad, cmin
    return (lag_max - lag_min) * RAD_TO_ARCSEC, bl_max * RAD_TO_ARCSEC, n_bad, cmin


@njit
def evaluate_batch(pin_x, pin_y, pin_r, Rg, rg, eg, ea, teeth, nc, input_rad, use_tpdpm,
                   max_ke, max_bl, n_interfering, min_clearance):
    """Fill the per-reducer summaries for reducers 0..n−1 (arrays with a leading reducer axis)."""
    m = input_rad.shape[0]
    lag, lead, clearance = np.empty(m), np.empty(m), np.empty(m)
    pin_lag, pin_lead = np.empty(m, np.int64), np.empty(m, np.int64)
    for r in range(pin_x.shape[0]):
        if use_tpdpm:
            tpdpm_curves(pin_x[r], pin_y[r], pin_r[r], Rg[r], rg[r], eg[r], ea[r], teeth[r], nc, input_rad,
                         lag, lead, pin_lag, pin_lead, clearance)
        else:
            exact_curves(pin_x[r], pin_y[r], pin_r[r], Rg[r], rg[r], eg[r], ea[r], teeth[r], nc, input_rad,
                         lag, lead, pin_lag, pin_lead, clearance)
        max_ke[r], max_bl[r], n_interfering[r], min_clearance[r] = summarize_curves(lag, lead, clearance)
