"""Grid-free maxima: KE, backlash and min clearance as extrema over the continuous input angle.

Four objectives are maximised over φ1 ∈ [start, stop] on the exact solver (``exact_angle``):
lag δ− (for max KE = max δ− − min δ−, Eq. 2.25), −δ−, backlash δ+ − δ− (§2.5.2) and −g_min
(the min clearance at the theoretical output, DESIGN.md §2). Method: a coarse inclusive grid of
step h, then a branch-and-bound that bisects only intervals whose upper bound could exceed the best
value found by more than ``tol``.

The bound. Each curve is, locally, one *branch*: the root δ_i(φ1) of one pin's clearance against
one tooth (or that pin's clearance itself for g_min). A branch is smooth wherever its contact is
regular (∂g/∂δ ≠ 0), and its slope follows from the implicit function theorem with the envelope
theorem's dg/dδ: dδ/dφ1 = −(∂g/∂φ1)/(∂g/∂δ). Both derivatives come from one clearance solve per
contact pin and its foot's outward normal (engine.contact_numba.clearance_gradient: ∂g/∂φ1 at fixed
δ = (∂g/∂δ)/nc − ∇_P g · dO_c/dφ1, exact to the foot's convergence), and every pin's clearance slope
from the solves the exact solver made at δ = 0, with no further solve; where a foot is not a regular
one (a tooth's end, a valley between turned teeth: ~0.15 % of them) the slope is a difference quotient
as before (central, step 1e-5 rad, for a contact pin; forward for a pin at rest). Measured 20–23 % less
CPU per screened reducer than the quotients everywhere, every decision unchanged
(docs/recommendations_measured.md §21). So at every evaluated angle we know F,
F' and the branch id (pin, tooth). On [a, b] of width w, a branch with |F''| ≤ K lies below the
Taylor parabolas T_a(x) = F(a) + F'(a)(x−a) + K(x−a)²/2 and T_b(x) = F(b) − F'(b)(b−x) + K(b−x)²/2.
- −δ− = min_i t_i and δ+ − δ− = min_i t⁺_i + min_j t⁻_j are *minima* of branches (a concave cusp
  where the contact changes pin): F ≤ branch_a ≤ T_a and F ≤ branch_b ≤ T_b everywhere, so
  U = max over [a, b] of min(T_a, T_b) bounds F rigorously, given K, however many pins take over
  inside (a third branch can only lower a minimum).
- −g_min = max_i(−g_i): every pin's clearance g_i and its slope (a forward difference) are kept at
  every evaluated angle, and U is the largest per-pin two-sided bound (one-sided where the pin
  faces another tooth at the other end): rigorous given K_i, a pin coming nearest between
  evaluated angles included.
- δ− = max_i(−t_i) is a *maximum* of branches (convex kinks, where δ− has its minima, not its
  maxima): with one branch at both ends the two-sided bound is used; with two, U = max(max T_a,
  max T_b). Assumption: no third pin, nearest at neither end, gives the nearest contact inside
  [a, b] (only the two contact pins' roots are solved per angle).
K per objective (K_i per pin for the clearance) is measured: SAFETY × the largest |ΔF'|/w over the
intervals with one branch at both ends (grid intervals, then every interval the bisection makes),
plus a floor; on an interval where the branch changes, at least SAFETY × |ΔF'|/w of that interval
(near a contact change the slope can grow several-fold within a few degrees). Assumption: a
branch's curvature varies little enough over an interval that these cover it. Intervals are split
where their bound peaks (for a cusp, near the intersection of the two branches' extrapolations),
at least SPLIT_MARGIN of the width from either end. Between two *interfering* evaluated angles δ± are
undefined and unbounded (a clear island may lie there): for interfering reducers KE and backlash
are the extrema over the clear stretches found, and their upper bounds are reported as +inf.
The assumptions are checked against dense 0.01° scans (benchmarks/maxima.py).
Bisection stops at w < MIN_WIDTH_RAD; with K w²/8 < tol that never binds in practice.

Early exit: after the grid, the bounds give an interval [lower, upper] for each quantity. Against
limits (fail = value > limit, interference = min clearance < −1e-12 mm) a reducer is decided when
a lower bound fails or every upper bound passes; it is then returned as bounded only.
"""
import math
from collections import namedtuple

import numpy as np

from .accelerate import njit
from .contact_numba import clearance, clearance_gradient, disk_profile, prepare, reducer_at
from .errors import INTERFERENCE_TOL_MM
from .exact_numba import ExactWork, exact_angle
from .profile_numba import nominal_contact_parameter, tooth_of

N_OBJ = 4  # 0: δ−, 1: −δ−, 2: δ+ − δ−, 3: −g_min
#: objectives that are minima of branches (rigorous two-sided bound across a pin change)
MIN_TYPE = (False, True, True, False)
SAFETY = 3.0
#: curvature floors, rad/rad² for the angle objectives, mm/rad² for the clearance
K_FLOOR_RAD = 1e-4
K_FLOOR_MM = 1e-6
FD_STEP_RAD = 1e-5
MIN_WIDTH_RAD = 1e-9
#: an interval is split where its bound peaks, but at least this fraction of its width from an end
SPLIT_MARGIN = 0.1
#: evaluated points allowed beyond the grid per reducer; past it the result is bounded only
MAX_REFINE_POINTS = 5000

#: the evaluated angles of one reducer: angle ``x`` (cap,), objective values, slopes and branch ids
#: (cap, N_OBJ), every pin's clearance, its slope and the tooth it faces (cap, np)
Points = namedtuple("Points", ["x", "val", "der", "br", "g", "dg", "k"])
#: limits against which a reducer may be decided on its grid bounds: (use them, KE rad, backlash rad,
#: refine a reducer they leave undecided: with False it is returned bounded only, decision −1, for a
#: finer screen to take up)
Limits = namedtuple("Limits", ["use", "ke_rad", "backlash_rad", "refine"])


@njit
def _clearance_at(prof, px, py, r, ocx, ocy, phi1, delta):
    """(g, ∂g/∂δ, tooth) of one pin at input φ1 (disk centre ``ocx, ocy`` there) and output φ1/nc + δ."""
    nc = prof.nc
    guess = nominal_contact_parameter(px, py, phi1, nc) - nc * delta
    g, _, k, dg = clearance(prof, px, py, r, ocx, ocy, phi1 / nc + delta, guess)
    return g, dg, k


@njit
def _dg_dphi(prof, px, py, r, fd, delta):
    """∂g/∂φ1 at fixed δ (central difference), ∂g/∂δ and the tooth faced at φ1, from the clearances at
    φ1 ± FD_STEP_RAD only (``fd``: φ1 − ε, φ1 + ε and the disk centre at each; two clearance solves, not
    three): ∂g/∂δ is the mean of the two ends' (its error O(ε²), ~1e-10 of it), and the tooth is theirs
    when both face the same one, else −1 (a tooth boundary within ±ε: no branch, the bounds of the
    intervals at this angle then take the branch-change form, the larger one)."""
    phi_m, phi_p, ocx_m, ocy_m, ocx_p, ocy_p = fd
    gp, dgp, kp = _clearance_at(prof, px, py, r, ocx_p, ocy_p, phi_p, delta)
    gm, dgm, km = _clearance_at(prof, px, py, r, ocx_m, ocy_m, phi_m, delta)
    return (gp - gm) / (2.0 * FD_STEP_RAD), 0.5 * (dgp + dgm), kp if kp == km else -1


@njit
def _contact_slope(prof, px, py, r, ocx, ocy, phi1, delta, fd):
    """∂g/∂φ1 at fixed δ, ∂g/∂δ and the tooth of a contact pin at input φ1 and output φ1/nc + δ: one
    clearance solve and its foot normal (:func:`engine.contact_numba.clearance_gradient`, the analytic
    derivative), or, where the foot is not a regular one, :func:`_dg_dphi`'s two solves at φ1 ± ε."""
    nc = prof.nc
    guess = nominal_contact_parameter(px, py, phi1, nc) - nc * delta
    out = phi1 / nc + delta
    g, phi, k, dg = clearance(prof, px, py, r, ocx, ocy, out, guess)
    gx, gy, ok = clearance_gradient(prof, px, py, r, ocx, ocy, out, phi, k, g, dg)
    if ok:
        return dg / nc + gx * ocy - gy * ocx, dg, k
    return _dg_dphi(prof, px, py, r, fd, delta)


@njit
def evaluate_point(prof, ring, ea, work, pt, c):
    """Objective values, slopes d/dφ1 and branch ids at input angle ``pt.x[c]`` (into row c of
    pt.val/der/br), and every pin's clearance, its slope d/dφ1 and the tooth it faces (into row c of
    pt.g/dg/k).

    Slopes are analytic where the pin's foot is a regular one (the foot normal of
    :func:`engine.contact_numba.clearance_gradient`: ∂g/∂φ1 = (∂g/∂δ)/nc − ∇_P g · dO_c/dφ1 with
    dO_c/dφ1 = (−O_c,y, O_c,x)), from the solves the exact solver already made (every pin at δ = 0) or
    one solve per contact pin; elsewhere difference quotients (a forward one for a pin at δ = 0, the
    central one of :func:`_dg_dphi` for a contact pin), as every slope was before (docs/recommendations_measured.md §21).
    Interfering angles give −inf for the three angle objectives. Returns the min clearance (mm).
    """
    phi1 = pt.x[c]
    val, der, branch, pin_g, pin_dg, pin_k = pt.val[c], pt.der[c], pt.br[c], pt.g[c], pt.dg[c], pt.k[c]
    pin_x, pin_y, pin_r, nc = ring.x, ring.y, ring.r, ring.nc
    g0, dg0, phi0 = work.g0, work.dg0, work.phi0
    lag, lead, pin_lag, pin_lead, gmin = exact_angle(prof, ring, ea, phi1, work, False)
    npins = pin_x.shape[0]
    j = 0
    ocx0, ocy0 = ea * math.cos(phi1), ea * math.sin(phi1)
    out0 = phi1 / nc
    phi_f = phi1 + FD_STEP_RAD
    ocx, ocy = ea * math.cos(phi_f), ea * math.sin(phi_f)
    for i in range(npins):
        k = tooth_of(phi0[i], nc)
        gx, gy, ok = clearance_gradient(prof, pin_x[i], pin_y[i], pin_r[i], ocx0, ocy0, out0, phi0[i], k, g0[i],
                                        dg0[i])
        if ok:
            slope = dg0[i] / nc + gx * ocy0 - gy * ocx0
        else:  # a forward difference, its foot started from the one at φ1 (moved by −ε)
            g1, _, _, _ = clearance(prof, pin_x[i], pin_y[i], pin_r[i], ocx, ocy, phi_f / nc, phi0[i] - FD_STEP_RAD)
            slope = (g1 - g0[i]) / FD_STEP_RAD
        pin_g[i], pin_dg[i], pin_k[i] = g0[i], slope, k
        if g0[i] < g0[j]:
            j = i
    val[3], der[3], branch[3] = -gmin, -pin_dg[j], j * nc + pin_k[j]
    if math.isnan(lag) or math.isnan(lead):
        for o in range(3):
            val[o], der[o], branch[o] = -math.inf, 0.0, -1
        return gmin
    phi_m = phi1 - FD_STEP_RAD
    fd = (phi_m, phi_f, ea * math.cos(phi_m), ea * math.sin(phi_m), ocx, ocy)
    p = pin_lag - 1
    gphi, gd, ka = _contact_slope(prof, pin_x[p], pin_y[p], pin_r[p], ocx0, ocy0, phi1, lag, fd)
    dlag = -gphi / gd
    q = pin_lead - 1
    gphi, gd, kb = _contact_slope(prof, pin_x[q], pin_y[q], pin_r[q], ocx0, ocy0, phi1, lead, fd)
    dlead = -gphi / gd
    ba = p * nc + ka if ka >= 0 else -1
    bb = q * nc + kb if kb >= 0 else -1
    val[0], der[0], branch[0] = lag, dlag, ba
    val[1], der[1], branch[1] = -lag, -dlag, ba
    val[2], der[2], branch[2] = lead - lag, dlead - dlag, ba * npins * nc + bb if ba >= 0 and bb >= 0 else -1
    return gmin


@njit
def interval_bound(fa, da, fb, db, w, K, same_branch, min_type):
    """Upper bound of F on an interval of width w from the ends' values and slopes (module docstring),
    and the offset from the left end where the bound is reached."""
    fa_ok = fa > -math.inf
    fb_ok = fb > -math.inf
    if not fa_ok and not fb_ok:
        return -math.inf, 0.5 * w
    half = 0.5 * K * w * w
    ta_end = fa + da * w + half  # T_a at b
    tb_end = fb - db * w + half  # T_b at a
    if not fb_ok:
        return (fa, 0.0) if fa >= ta_end else (ta_end, w)
    if not fa_ok:
        return (fb, w) if fb >= tb_end else (tb_end, 0.0)
    if not (min_type or same_branch):
        u, t_at = fa, 0.0
        if ta_end > u:
            u, t_at = ta_end, w
        if fb > u:
            u, t_at = fb, w
        if tb_end > u:
            u, t_at = tb_end, 0.0
        return u, t_at
    u, t_at = min(fa, tb_end), 0.0
    if min(ta_end, fb) > u:
        u, t_at = min(ta_end, fb), w
    # T_a − T_b is linear in t = x − a: D0 + D1·t
    d0 = fa - fb + db * w - half
    d1 = da - db + K * w
    if d1 != 0.0:
        t = -d0 / d1
        if 0.0 < t < w:
            v = fa + da * t + 0.5 * K * t * t
            if v > u:
                u, t_at = v, t
    return u, t_at


@njit
def _bounds_of(pt, ia, ib, K, K_pin, out, at):
    """Per-objective upper bounds on [x_ia, x_ib] (into out) and where each is reached (into at)."""
    pt_x, pt_val, pt_der, pt_br, pt_g, pt_dg, pt_k = pt.x, pt.val, pt.der, pt.br, pt.g, pt.dg, pt.k
    w = pt_x[ib] - pt_x[ia]
    for o in range(N_OBJ - 1):
        same = pt_br[ia, o] == pt_br[ib, o] and pt_br[ia, o] >= 0
        # across a change of branch, at least the curvature that the slope jump spread over w implies
        k_o = K[o] if same else max(K[o], SAFETY * abs(pt_der[ib, o] - pt_der[ia, o]) / w)
        out[o], at[o] = interval_bound(pt_val[ia, o], pt_der[ia, o], pt_val[ib, o], pt_der[ib, o], w, k_o,
                                       same, MIN_TYPE[o])
    # −g_min = max over pins of −g_i: the largest of the per-pin bounds
    u, t_u = -math.inf, 0.5 * w
    for j in range(pt_g.shape[1]):
        same = pt_k[ia, j] == pt_k[ib, j]
        k_j = K_pin[j] if same else max(K_pin[j], SAFETY * abs(pt_dg[ib, j] - pt_dg[ia, j]) / w)
        v, t_v = interval_bound(-pt_g[ia, j], -pt_dg[ia, j], -pt_g[ib, j], -pt_dg[ib, j], w, k_j, same, False)
        if v > u:
            u, t_u = v, t_v
    out[N_OBJ - 1], at[N_OBJ - 1] = u, t_u


@njit
def reducer_maxima(prof, ring, ea, grid_rad, tol_rad, tol_mm, limits, result):
    """Maxima of one disk (``prof``, eccentricity ``ea``) on ``ring``; ``result`` (float64[16]) gets,
    in order: best[0:4] (objective values), argmax angle[4:8] (rad), upper bound[8:12],
    n_interfering_grid, bounded_only (0/1), evaluations, limit decision (−1 none, 0 pass, 1 fail).
    ``limits``: a :data:`Limits`.
    """
    use_limits, ke_limit_rad, bl_limit_rad = limits.use, limits.ke_rad, limits.backlash_rad
    npins = ring.x.shape[0]
    work = ExactWork(np.empty(npins), np.empty(npins), np.empty(npins))
    m = grid_rad.shape[0]
    cap = m + MAX_REFINE_POINTS
    pt_x = np.empty(cap)
    pt_val = np.empty((cap, N_OBJ))
    pt_der = np.empty((cap, N_OBJ))
    pt_br = np.empty((cap, N_OBJ), np.int64)
    pt_g = np.empty((cap, npins))
    pt_dg = np.empty((cap, npins))
    pt_k = np.empty((cap, npins), np.int64)
    pt = Points(pt_x, pt_val, pt_der, pt_br, pt_g, pt_dg, pt_k)
    best = np.full(N_OBJ, -math.inf)
    arg = np.full(N_OBJ, math.nan)
    n_bad = 0
    for i in range(m):
        pt_x[i] = grid_rad[i]
        gmin = evaluate_point(prof, ring, ea, work, pt, i)
        if gmin < -INTERFERENCE_TOL_MM:
            n_bad += 1
        for o in range(N_OBJ):
            if pt_val[i, o] > best[o]:
                best[o], arg[o] = pt_val[i, o], grid_rad[i]
    tol = np.array([tol_rad, tol_rad, tol_rad, tol_mm])
    # curvature bound per objective from the slope changes within one branch
    K = np.array([K_FLOOR_RAD, K_FLOOR_RAD, K_FLOOR_RAD, K_FLOOR_MM])
    K_pin = np.full(npins, K_FLOOR_MM)
    for i in range(m - 1):
        w = pt_x[i + 1] - pt_x[i]
        if w <= 0.0:
            continue
        for o in range(N_OBJ):
            if pt_br[i, o] >= 0 and pt_br[i, o] == pt_br[i + 1, o]:
                K[o] = max(K[o], SAFETY * abs(pt_der[i + 1, o] - pt_der[i, o]) / w + K_FLOOR_RAD)
        for j in range(npins):
            if pt_k[i, j] == pt_k[i + 1, j]:
                K_pin[j] = max(K_pin[j], SAFETY * abs(pt_dg[i + 1, j] - pt_dg[i, j]) / w + K_FLOOR_MM)
    # stack of intervals (point indices) that may still hold a higher value
    st_a = np.empty(m + 2 * MAX_REFINE_POINTS + 2, np.int64)
    st_b = np.empty(m + 2 * MAX_REFINE_POINTS + 2, np.int64)
    leftover = np.full(N_OBJ, -math.inf)
    top = 0
    upper = best.copy()
    ub = np.empty(N_OBJ)
    at = np.empty(N_OBJ)
    for i in range(m - 1):
        if pt_x[i + 1] <= pt_x[i]:
            continue
        _bounds_of(pt, i, i + 1, K, K_pin, ub, at)
        active = False
        for o in range(N_OBJ):
            upper[o] = max(upper[o], ub[o])
            if ub[o] > best[o] + tol[o]:
                active = True
        if active:
            st_a[top], st_b[top] = i, i + 1
            top += 1
    decision = -1.0
    if use_limits:
        interferes = best[3] > INTERFERENCE_TOL_MM
        ke_lo, bl_lo = best[0] + best[1], best[2]
        if interferes or ke_lo > ke_limit_rad or bl_lo > bl_limit_rad:
            decision = 1.0
        elif -upper[3] >= -INTERFERENCE_TOL_MM and upper[0] + upper[1] <= ke_limit_rad \
                and upper[2] <= bl_limit_rad:
            decision = 0.0
    n_pts = m
    bounded_only = decision >= 0.0 or (use_limits and not limits.refine)
    if not bounded_only:
        while top > 0:
            top -= 1
            ia, ib = st_a[top], st_b[top]
            _bounds_of(pt, ia, ib, K, K_pin, ub, at)
            active = False
            worst, split = 0.0, 0.5
            for o in range(N_OBJ):
                excess = (ub[o] - best[o] - tol[o]) / tol[o]
                if excess > 0.0:
                    active = True
                    if excess > worst:
                        worst, split = excess, at[o] / (pt_x[ib] - pt_x[ia])
            if not active:
                continue
            if pt_x[ib] - pt_x[ia] < MIN_WIDTH_RAD:
                for o in range(N_OBJ):
                    leftover[o] = max(leftover[o], ub[o])
                continue
            if n_pts == cap:
                bounded_only = True
                top += 1  # the interval just popped stays on the stack: it bounds the maxima too
                break
            c = n_pts
            n_pts += 1
            # split where the bound peaks (a cusp is found like a secant step), away from the ends
            split = min(max(split, SPLIT_MARGIN), 1.0 - SPLIT_MARGIN)
            pt_x[c] = pt_x[ia] + split * (pt_x[ib] - pt_x[ia])
            gmin = evaluate_point(prof, ring, ea, work, pt, c)
            for o in range(N_OBJ):
                if pt_val[c, o] > best[o]:
                    best[o], arg[o] = pt_val[c, o], pt_x[c]
            # the curvature bounds learn from every new interval that keeps one branch
            for lo, hi in ((ia, c), (c, ib)):
                w = pt_x[hi] - pt_x[lo]
                for o in range(N_OBJ):
                    if pt_br[lo, o] >= 0 and pt_br[lo, o] == pt_br[hi, o]:
                        K[o] = max(K[o], SAFETY * abs(pt_der[hi, o] - pt_der[lo, o]) / w + K_FLOOR_RAD)
                for j in range(npins):
                    if pt_k[lo, j] == pt_k[hi, j]:
                        K_pin[j] = max(K_pin[j], SAFETY * abs(pt_dg[hi, j] - pt_dg[lo, j]) / w + K_FLOOR_MM)
            st_a[top], st_b[top] = ia, c
            st_a[top + 1], st_b[top + 1] = c, ib
            top += 2
        if bounded_only:
            # what is left on the stack bounds the maxima
            upper[:] = best
            for s in range(top):
                _bounds_of(pt, st_a[s], st_b[s], K, K_pin, ub, at)
                for o in range(N_OBJ):
                    upper[o] = max(upper[o], ub[o])
        else:
            for o in range(N_OBJ):
                upper[o] = max(best[o] + tol[o], leftover[o])
    for o in range(N_OBJ):
        result[o] = best[o]
        result[4 + o] = arg[o]
        result[8 + o] = upper[o]
    result[12] = n_bad
    result[13] = 1.0 if bounded_only else 0.0
    result[14] = n_pts
    result[15] = decision


@njit
def maxima_batch(batch, grid_rad, tol_rad, tol_mm, limits, results):
    """:func:`reducer_maxima` of the one disk of reducers 0..n−1 of ``batch`` (``results`` (n, 16))."""
    for r in range(batch.ring.x.shape[0]):
        reducer = reducer_at(batch, r)
        prepare(reducer)
        reducer_maxima(disk_profile(reducer, 0), reducer.ring, reducer.disks.ea[0], grid_rad, tol_rad, tol_mm, limits,
                       results[r])
