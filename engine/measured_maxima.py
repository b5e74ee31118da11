"""Maxima of KE, backlash and min clearance over the continuous input angle, on a measured profile.

The counterpart of :mod:`engine.maxima` for the measured-profile exact kernel
(:func:`engine.measured_numba.measured_exact_angle`). Four objectives of the input angle φ1 are
maximised over [start, stop]: lag δ− and −δ− (max KE = max δ− − min δ−, Eq. 2.25), backlash
δ+ − δ− (§2.5.2) and −g_min (min clearance at the theoretical output, DESIGN.md §2).

Method: an inclusive grid of step h (default 1°: a measured form carries shorter features than the
parametric profile), then every grid local maximum of each objective (grid point not below its
neighbours, the ends included) is refined by golden-section search on the bracket of its two
neighbouring grid intervals. A candidate is refined only if the Lipschitz bound lets its bracket
exceed the best value so far, f_i + L·h > best + tol; candidates are taken in decreasing order of
f_i. Golden section stops when L·w ≤ tol on the bracket width w: with |F'| ≤ L on the bracket the
value found is then within tol of the bracket's supremum. L per objective is SAFETY × the largest
|Δf|/h between finite neighbours on the grid, plus a floor.

Assumptions (checked against dense 0.01° scans in tests/test_measured_maxima.py): each objective is
unimodal on the bracket of each grid local maximum (no second peak hidden between grid points: the
grid must resolve the form's waviness; 1° resolves several waves per tooth), and its slope stays
within SAFETY × the largest grid slope. A golden-section search also converges to a kink, so the
concave cusps of −δ− and δ+ − δ− (where the contact changes pin) are maxima it finds. KE is the sum
of two objectives and so within 2·tol. Interfering angles (g_min < −1e-12 mm) give −inf for the
three angle objectives: for an interfering reducer KE and backlash are maxima over the clear
angles found, as in :mod:`engine.maxima`.
"""
from __future__ import annotations

import math

import numpy as np

from .accelerate import njit
from .contact_numba import disk_profile, prepare
from .errors import INTERFERENCE_TOL_MM
from .exact_numba import WARM_START_MAX_STEP_RAD, ExactWork, exact_angle
from .records import RAD_TO_ARCSEC

N_OBJ = 4  # 0: δ−, 1: −δ−, 2: δ+ − δ−, 3: −g_min
SAFETY = 3.0
#: Lipschitz floors: rad/rad for the angle objectives, mm/rad for the clearance
L_FLOOR_RAD = 1e-6
L_FLOOR_MM = 1e-6
DEFAULT_GRID_STEP_DEG = 1.0
DEFAULT_TOL_ARCSEC = 1e-4
DEFAULT_TOL_MM = 1e-7
#: golden-section iterations allowed per candidate (the bracket shrinks by 0.618 each)
MAX_GOLDEN_STEPS = 200
_INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0


@njit
def _objectives(prof, ring, ea, phi1, work, last, val):
    """The four objectives at input angle φ1 into ``val``; returns the min clearance (mm).

    ``last[0]``: the previous angle evaluated (NaN: none); within the kernel's warm-start step its
    feet start from there, moved by −Δφ1, as in ``engine.exact_numba.exact_curves``.
    """
    phi0 = work.phi0
    warm = abs(phi1 - last[0]) < WARM_START_MAX_STEP_RAD  # False for NaN
    if warm:
        for j in range(phi0.shape[0]):
            phi0[j] -= phi1 - last[0]
    last[0] = phi1
    lag, lead, _, _, gmin = exact_angle(prof, ring, ea, phi1, work, warm)
    val[3] = -gmin
    if math.isnan(lag) or math.isnan(lead):
        val[0], val[1], val[2] = -math.inf, -math.inf, -math.inf
    else:
        val[0], val[1], val[2] = lag, -lag, lead - lag
    return gmin


@njit
def measured_reducer_maxima(reducer, grid_rad, tol_rad, tol_mm, result):
    """Maxima of the one-disk reducer ``reducer`` on its traced profile; ``result`` (float64[14]) gets
    best[0:4] (objective values), their angles[4:8] (rad), the Lipschitz constants[8:12], interfering
    grid angles[12] and exact solves[13]."""
    prepare(reducer)
    prof, ring, ea = disk_profile(reducer, 0), reducer.ring, reducer.disks.ea[0]
    npins = ring.x.shape[0]
    work = ExactWork(np.empty(npins), np.empty(npins), np.empty(npins))
    last = np.full(1, math.nan)
    m = grid_rad.shape[0]
    f = np.empty((m, N_OBJ))
    n_bad = 0
    for i in range(m):
        gmin = _objectives(prof, ring, ea, grid_rad[i], work, last, f[i])
        if gmin < -INTERFERENCE_TOL_MM:
            n_bad += 1
    n_eval = m
    tol = np.array([tol_rad, tol_rad, tol_rad, tol_mm])
    floor = np.array([L_FLOOR_RAD, L_FLOOR_RAD, L_FLOOR_RAD, L_FLOOR_MM])
    val = np.empty(N_OBJ)
    for o in range(N_OBJ):
        best, arg = -math.inf, math.nan
        for i in range(m):
            if f[i, o] > best:
                best, arg = f[i, o], grid_rad[i]
        L = floor[o]
        h = 0.0
        for i in range(m - 1):
            w = grid_rad[i + 1] - grid_rad[i]
            h = max(h, w)
            if w > 0.0 and f[i, o] > -math.inf and f[i + 1, o] > -math.inf:
                L = max(L, SAFETY * abs(f[i + 1, o] - f[i, o]) / w + floor[o])
        # grid local maxima, highest first
        cand = np.empty(m, np.int64)
        nk = 0
        for i in range(m):
            if f[i, o] == -math.inf:
                continue
            if (i == 0 or f[i, o] >= f[i - 1, o]) and (i == m - 1 or f[i, o] >= f[i + 1, o]):
                cand[nk] = i
                nk += 1
        order = np.argsort(-f[cand[:nk], o])
        w_stop = tol[o] / L
        for r in range(nk):
            i = cand[order[r]]
            if f[i, o] + L * h <= best + tol[o]:
                break  # the rest are lower still
            a = grid_rad[i - 1] if i > 0 else grid_rad[i]
            b = grid_rad[i + 1] if i < m - 1 else grid_rad[i]
            # golden section on [a, b], keeping the best point seen
            x1 = b - _INV_PHI * (b - a)
            x2 = a + _INV_PHI * (b - a)
            _objectives(prof, ring, ea, x1, work, last, val)
            f1 = val[o]
            _objectives(prof, ring, ea, x2, work, last, val)
            f2 = val[o]
            n_eval += 2
            for _ in range(MAX_GOLDEN_STEPS):
                if f1 > best:
                    best, arg = f1, x1
                if f2 > best:
                    best, arg = f2, x2
                if b - a <= w_stop:
                    break
                if f1 >= f2:
                    b, x2, f2 = x2, x1, f1
                    x1 = b - _INV_PHI * (b - a)
                    _objectives(prof, ring, ea, x1, work, last, val)
                    f1 = val[o]
                else:
                    a, x1, f1 = x1, x2, f2
                    x2 = a + _INV_PHI * (b - a)
                    _objectives(prof, ring, ea, x2, work, last, val)
                    f2 = val[o]
                n_eval += 1
        result[o], result[4 + o], result[8 + o] = best, arg, L
    result[12] = n_bad
    result[13] = n_eval


def measured_maxima(geometry, profile, start_deg: float = 0.0, stop_deg: float = 360.0, *,
                    grid_step_deg: float = DEFAULT_GRID_STEP_DEG, tol_arcsec: float = DEFAULT_TOL_ARCSEC,
                    tol_mm: float = DEFAULT_TOL_MM) -> dict:
    """Refined extrema of one reducer (``geometry.n == 1``) on a measured profile, φ1 ∈ [start, stop].

    Returns floats: ``max_ke_arcsec``, ``max_backlash_arcsec`` (NaN if every angle found interferes),
    ``min_clearance_mm``, ``n_interfering_angles`` (of the grid; at least 1 when the refined min
    clearance interferes), ``is_interfering``, ``lag_max_deg``, ``lag_min_deg``,
    ``backlash_argmax_deg``, ``clearance_argmin_deg``, ``n_evaluations``, and ``method`` ("refined").
    Each objective is within ``tol`` of its supremum under the module's assumptions (KE within 2·tol).
    """
    from .maxima import _grid_rad
    from .records import single_disk_batch, traces_of, one

    if geometry.n != 1:
        raise ValueError(f"measured_maxima takes one reducer, got {geometry.n}")
    traces, rows = traces_of([profile], geometry.nc)
    grid = _grid_rad(float(start_deg), float(stop_deg), float(grid_step_deg))
    res = np.empty(14)
    measured_reducer_maxima(one(single_disk_batch(geometry, slice(0, 1), rows[0], traces)), grid,
                            float(tol_arcsec) / RAD_TO_ARCSEC, float(tol_mm), res)
    clear = math.isfinite(res[0]) and math.isfinite(res[1])
    clearance = -res[3]
    n_bad = int(res[12])
    if clearance < -INTERFERENCE_TOL_MM and n_bad == 0:
        n_bad = 1
    return {
        "max_ke_arcsec": (res[0] + res[1]) * RAD_TO_ARCSEC if clear else math.nan,
        "max_backlash_arcsec": res[2] * RAD_TO_ARCSEC if clear else math.nan,
        "min_clearance_mm": clearance,
        "n_interfering_angles": n_bad,
        "is_interfering": n_bad > 0,
        "lag_max_deg": math.degrees(res[4]),
        "lag_min_deg": math.degrees(res[5]),
        "backlash_argmax_deg": math.degrees(res[6]),
        "clearance_argmin_deg": math.degrees(res[7]),
        "n_evaluations": int(res[13]),
        "method": "refined",
    }
