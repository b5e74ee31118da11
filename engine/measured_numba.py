"""The exact and TPDPM kernels on a measured profile (per-tooth cubic splines, engine/measured_profile.py).

The disk profile is no longer the parallel curve of a trochoid but, on tooth k, the spline curve
S_k(u) = (X_k(u), Y_k(u)), u = φ − 2πk the local trochoid parameter of the nominal profile. The
measured points already carry form, pitch and equidistant deviations, so no tooth is turned.

- Clearance of a pin (centre c in the disk frame, radius r): g = (c − S(u*))·n_out(u*) − r at the
  foot u* of the perpendicular from c on the tooth facing the pin (Newton on (c − S)·S' = 0); past a
  tooth's first or last point its end point is the nearest. dg/dδ = (perp c)·n_out by the envelope
  theorem, as in the parametric kernel (engine/profile_numba.py).
- exact: the parametric kernel's method (engine/exact_numba.py): the roots of min_i g_i(δ) nearest
  δ = 0, first the pins whose linear root estimate is smallest (bracketed Newton), then every other
  pin that the curvature bound g(t) ≥ g(0) + g'(0)·t − ½·M·t² lets touch earlier, checked at the
  root. M uses the nominal trochoid's largest curvature with a 25 % margin.
- TPDPM: the thesis's discrete method (§2.6–2.7) unchanged, its discrete points taken on the
  splines: the measured points refined to the method's resolution (0.1″ of output is 1″·nc of φ).
"""
import math

import numpy as np

from .accelerate import njit
from .errors import INTERFERENCE_TOL_MM
from .profile_numba import FOOT_TOL, TWO_PI, nominal_contact_parameter, pin_in_disk_frame, tooth_of
from .exact_numba import LARGE_OFFSET_MM, ROOT_TOL_RAD, SLOPE_TOL, WARM_START_MAX_STEP_RAD
from .tpdpm_numba import STAGE1_MAX_WIDENINGS, STAGE1_STEP_RAD, STAGE1_STEPS, STAGE2_STEP_RAD, STAGE2_STEPS

#: near a tooth's end (this fraction of its arc) the neighbouring tooth is checked too
END_FRACTION = 0.02
#: margin on the nominal trochoid curvature in the exact kernel's bound
CURVATURE_MARGIN = 1.25


@njit(inline="always")
def _interval(k, u, knots, count):
    """Index i of the spline interval of tooth k holding local u (the end intervals beyond the ends)."""
    n = count[k]
    u0, u1 = knots[k, 0], knots[k, n - 1]
    if u <= u0:
        return 0
    if u >= u1:
        return n - 2
    # start where equally spaced knots would put u, then walk (a step or two for real traces)
    i = min(int((u - u0) / (u1 - u0) * (n - 1)), n - 2)
    while knots[k, i] > u:
        i -= 1
    while knots[k, i + 1] <= u:
        i += 1
    return i


@njit
def spline_point(k, u, knots, count, coef_x, coef_y):
    """S_k(u), S_k'(u), S_k''(u) (6 floats); beyond the ends the end intervals' cubics continue."""
    i = _interval(k, u, knots, count)
    t = u - knots[k, i]
    a, b, c, d = coef_x[k, i, 0], coef_x[k, i, 1], coef_x[k, i, 2], coef_x[k, i, 3]
    x = ((a * t + b) * t + c) * t + d
    dx = (3.0 * a * t + 2.0 * b) * t + c
    ddx = 6.0 * a * t + 2.0 * b
    a, b, c, d = coef_y[k, i, 0], coef_y[k, i, 1], coef_y[k, i, 2], coef_y[k, i, 3]
    y = ((a * t + b) * t + c) * t + d
    dy = (3.0 * a * t + 2.0 * b) * t + c
    ddy = 6.0 * a * t + 2.0 * b
    return x, y, dx, dy, ddx, ddy


@njit(inline="always")
def measured_point(phi, knots, count, coef_x, coef_y, nc):
    """Point of the measured profile at trochoid parameter φ (on the tooth holding φ)."""
    q = math.floor(phi / TWO_PI)
    k = int(q) % nc
    u = phi - TWO_PI * q
    i = _interval(k, u, knots, count)
    t = u - knots[k, i]
    x = ((coef_x[k, i, 0] * t + coef_x[k, i, 1]) * t + coef_x[k, i, 2]) * t + coef_x[k, i, 3]
    y = ((coef_y[k, i, 0] * t + coef_y[k, i, 1]) * t + coef_y[k, i, 2]) * t + coef_y[k, i, 3]
    return x, y


@njit
def tooth_clearance(cx, cy, r, k, u, knots, count, coef_x, coef_y):
    """Clearance of a pin (centre c in the disk frame) to tooth k alone, foot by Newton from local u.

    Returns (clearance, local u of the foot, dclearance/dδ).
    """
    n = count[k]
    u_lo, u_hi = knots[k, 0], knots[k, n - 1]
    u = min(max(u, u_lo), u_hi)
    for _ in range(40):
        x, y, dx, dy, ddx, ddy = spline_point(k, u, knots, count, coef_x, coef_y)
        rx, ry = cx - x, cy - y
        f = rx * dx + ry * dy
        df = -(dx * dx + dy * dy) + rx * ddx + ry * ddy
        step = f / (dx * dx + dy * dy) if df >= 0.0 else -f / df
        u_new = min(max(u + step, u_lo), u_hi)
        if abs(u_new - u) < FOOT_TOL:
            u = u_new
            break
        u = u_new
    x, y, dx, dy, _, _ = spline_point(k, u, knots, count, coef_x, coef_y)
    rx, ry = cx - x, cy - y
    if u == u_lo or u == u_hi:
        # foot beyond the tooth: its end point is the nearest (distance, not signed)
        f = rx * dx + ry * dy
        if (u == u_lo and f < 0.0) or (u == u_hi and f > 0.0):
            dist = math.hypot(rx, ry)
            if dist == 0.0:
                return -r, u, 0.0
            return dist - r, u, (-cy * rx + cx * ry) / dist
    inv = 1.0 / math.hypot(dx, dy)
    nx, ny = -dy * inv, dx * inv
    return rx * nx + ry * ny - r, u, -cy * nx + cx * ny


@njit
def measured_clearance(px, py, r, ocx, ocy, output_angle, phi_guess, knots, count, coef_x, coef_y, nc):
    """Clearance (mm) of one pin at one disk angle to the measured profile.

    Returns (clearance, φ of the foot, dclearance/dδ); near a tooth's end the neighbouring tooth is
    checked too and the smaller clearance kept.
    """
    cx, cy = pin_in_disk_frame(px, py, ocx, ocy, output_angle)
    k = tooth_of(phi_guess, nc)
    base = TWO_PI * math.floor(phi_guess / TWO_PI)
    g, u, dg = tooth_clearance(cx, cy, r, k, phi_guess - base, knots, count, coef_x, coef_y)
    phi = base + u
    frac = u / TWO_PI
    if frac < END_FRACTION or frac > 1.0 - END_FRACTION:
        if frac < 0.5:
            kb, base_b = (k - 1) % nc, base - TWO_PI
        else:
            kb, base_b = (k + 1) % nc, base + TWO_PI
        gb, ub, dgb = tooth_clearance(cx, cy, r, kb, phi - base_b, knots, count, coef_x, coef_y)
        if gb < g:
            g, phi, dg = gb, base_b + ub, dgb
    return g, phi, dg


@njit
def _pin_root(px, py, r, ocx, ocy, out0, side, t_est, hi, phi_guess, knots, count, coef_x, coef_y, nc):
    """|δ| of the first contact of one pin turning the disk in direction ``side`` (±1): bracketed
    Newton on g(side·t) from ``t_est``; ``hi`` is a known touching |δ| (or inf); inf if none."""
    lo = 0.0
    t = min(t_est, 0.5 * hi) if hi < math.inf else t_est
    phi = phi_guess
    for _ in range(80):
        g, phi, dg = measured_clearance(px, py, r, ocx, ocy, out0 + side * t, phi,
                                        knots, count, coef_x, coef_y, nc)
        if g > 0.0:
            lo = t
        else:
            hi = t
        slope = side * dg
        t_new = t - g / slope if slope < 0.0 else math.inf
        if not (lo < t_new < hi):
            if hi == math.inf:
                t_new = 2.0 * t + 1e-6
                if t_new > 0.5:
                    return math.inf
            else:
                t_new = 0.5 * (lo + hi)
        # the facing point moves by −nc·Δδ: start the next foot there
        phi -= nc * side * (t_new - t)
        if abs(t_new - t) < ROOT_TOL_RAD:
            return t_new
        t = t_new
    return t


@njit
def measured_exact_angle(pin_x, pin_y, pin_r, ea, knots, count, coef_x, coef_y, nc, phi1, kappa, g0, dg0, phi0,
                         warm):
    """Lag, lead (rad), contact pins (1-based) and min clearance at one input angle (exact)."""
    npins = pin_x.shape[0]
    ocx, ocy = ea * math.cos(phi1), ea * math.sin(phi1)
    out0 = phi1 / nc
    gmin = math.inf
    for j in range(npins):
        guess = phi0[j] if warm else nominal_contact_parameter(pin_x[j], pin_y[j], phi1, nc)
        g, phi, dg = measured_clearance(pin_x[j], pin_y[j], pin_r[j], ocx, ocy, out0, guess,
                                        knots, count, coef_x, coef_y, nc)
        g0[j], dg0[j], phi0[j] = g, dg, phi
        gmin = min(gmin, g)
    if gmin < -INTERFERENCE_TOL_MM:
        return math.nan, math.nan, 0, 0, gmin
    lag, lead, pin_lag, pin_lead = math.nan, math.nan, 0, 0
    for side in (-1.0, 1.0):
        limit = math.inf
        for j in range(npins):
            slope = side * dg0[j]
            if slope < -SLOPE_TOL:
                limit = min(limit, max(g0[j], 0.0) / -slope)
        t_best, j_best = math.inf, -1
        for j in range(npins):
            slope = side * dg0[j]
            if slope >= -SLOPE_TOL:
                continue
            t_est = max(g0[j], 0.0) / -slope
            if t_est > limit:
                continue
            t = _pin_root(pin_x[j], pin_y[j], pin_r[j], ocx, ocy, out0, side, t_est, math.inf,
                          phi0[j] - nc * side * t_est, knots, count, coef_x, coef_y, nc)
            if t < t_best:
                t_best, j_best = t, j
        # any other pin the curvature bound lets touch before t_best: checked there, bracketed if touching
        for j in range(npins):
            if j == j_best:
                continue
            v = side * dg0[j]
            radius = math.hypot(pin_x[j] - ocx, pin_y[j] - ocy)
            M = radius + radius * radius * kappa / max(1.0 - kappa * LARGE_OFFSET_MM, 0.1)
            t_lower = (v + math.sqrt(v * v + 2.0 * M * max(g0[j], 0.0))) / M
            if t_lower >= t_best:
                continue
            if t_best < math.inf:
                g_at, _, _ = measured_clearance(pin_x[j], pin_y[j], pin_r[j], ocx, ocy, out0 + side * t_best,
                                                phi0[j] - nc * side * t_best, knots, count, coef_x, coef_y, nc)
                if g_at >= 0.0:
                    continue
            t = _pin_root(pin_x[j], pin_y[j], pin_r[j], ocx, ocy, out0, side, max(t_lower, 1e-9), t_best,
                          phi0[j], knots, count, coef_x, coef_y, nc)
            if t < t_best:
                t_best, j_best = t, j
        if t_best == math.inf:
            j_best, t_best = -1, math.nan
        if side < 0.0:
            lag, pin_lag = -t_best, j_best + 1
        else:
            lead, pin_lead = t_best, j_best + 1
    return lag, lead, pin_lag, pin_lead, gmin


@njit
def measured_exact_curves(pin_x, pin_y, pin_r, ea, knots, count, coef_x, coef_y, nc, kappa, input_rad,
                          lag, lead, pin_lag, pin_lead, clearance):
    """Fill lag/lead (rad), contact pins and min clearance (mm) at every input angle (exact).

    ``kappa``: the nominal pin-centre trochoid's largest curvature (1/mm), for the bound.
    """
    npins = pin_x.shape[0]
    g0, dg0, phi0 = np.empty(npins), np.empty(npins), np.empty(npins)
    kappa_b = kappa * CURVATURE_MARGIN
    for i in range(input_rad.shape[0]):
        warm = i > 0 and abs(input_rad[i] - input_rad[i - 1]) < WARM_START_MAX_STEP_RAD
        if warm:
            for j in range(npins):
                phi0[j] -= input_rad[i] - input_rad[i - 1]
        a, b, pa, pb, c = measured_exact_angle(pin_x, pin_y, pin_r, ea, knots, count, coef_x, coef_y, nc,
                                               input_rad[i], kappa_b, g0, dg0, phi0, warm)
        lag[i], lead[i], pin_lag[i], pin_lead[i], clearance[i] = a, b, pa, pb, c


# --- TPDPM on the measured profile: engine/tpdpm_numba.py with its discrete points on the splines ---

@njit(inline="always")
def _distance(cx, cy, r, phi, knots, count, coef_x, coef_y, nc):
    """Distance (mm) from the pin centre c (disk frame) to the discrete profile point at φ, minus r."""
    qx, qy = measured_point(phi, knots, count, coef_x, coef_y, nc)
    return math.hypot(cx - qx, cy - qy) - r


@njit
def _nearest_point(ux, uy, r, out_angle, base, h, m, knots, count, coef_x, coef_y, nc):
    """Discrete descent from point index m to the locally nearest point; (index, distance − r).

    ``u = P − O_c``: the pin centre relative to the disk centre, fixed frame.
    """
    ca, sa = math.cos(out_angle), math.sin(out_angle)
    cx, cy = ca * ux - sa * uy, sa * ux + ca * uy
    f0 = _distance(cx, cy, r, base + m * h, knots, count, coef_x, coef_y, nc)
    fp = _distance(cx, cy, r, base + (m + 1) * h, knots, count, coef_x, coef_y, nc)
    if fp < f0:
        direction, f1 = 1, fp
    else:
        fm = _distance(cx, cy, r, base + (m - 1) * h, knots, count, coef_x, coef_y, nc)
        if fm >= f0:
            return m, f0
        direction, f1 = -1, fm
    best, fbest = m + direction, f1
    step = 2
    while True:
        cand = best + direction * step
        fc = _distance(cx, cy, r, base + cand * h, knots, count, coef_x, coef_y, nc)
        if fc >= fbest:
            break
        best, fbest = cand, fc
        step *= 2
    step //= 2
    while step >= 1:
        for cand in (best - step, best + step):
            fc = _distance(cx, cy, r, base + cand * h, knots, count, coef_x, coef_y, nc)
            if fc < fbest:
                best, fbest = cand, fc
        step //= 2
    return best, fbest


@njit
def _scan(ux, uy, pin_r, out_start, side, h_out, steps, base, best_m, last, dist, next_check, radius,
          knots, count, coef_x, coef_y, nc):
    """Candidates out_start + side·i·h_out until the first interfering: (candidate, pin) or (−1, −1)."""
    npins = ux.shape[0]
    h_p = nc * h_out
    step = -int(side)
    for i in range(steps):
        out_angle = out_start + side * i * h_out
        for j in range(npins):
            if i < next_check[j]:
                continue
            start = best_m[j] + step * (i - last[j])
            m, d = _nearest_point(ux[j], uy[j], pin_r[j], out_angle, base[j], h_p, start,
                                  knots, count, coef_x, coef_y, nc)
            best_m[j], last[j], dist[j] = m, i, d
            if d < -INTERFERENCE_TOL_MM:
                return i, j
            next_check[j] = i + 1 + int(d / (radius[j] * h_out))
    return -1, -1


@njit
def _side(ux, uy, pin_r, out0, side, base1, dist0, radius, knots, count, coef_x, coef_y, nc):
    """Two-stage TPDPM search on one side; (δ in rad or NaN, contact pin 1-based or 0)."""
    npins = ux.shape[0]
    h1, h2 = STAGE1_STEP_RAD, STAGE2_STEP_RAD
    best = np.zeros(npins, np.int64)
    last = np.zeros(npins, np.int64)
    dist = dist0.copy()
    next_check = np.empty(npins, np.int64)
    for j in range(npins):
        next_check[j] = int(dist0[j] / (radius[j] * h1))
    i1, j1 = _scan(ux, uy, pin_r, out0, side, h1, STAGE1_STEPS * STAGE1_MAX_WIDENINGS + 1,
                   base1, best, last, dist, next_check, radius, knots, count, coef_x, coef_y, nc)
    if i1 < 0:
        return math.nan, 0
    if i1 == 0:
        return 0.0, j1 + 1
    base2 = np.empty(npins)
    best2 = np.zeros(npins, np.int64)
    last2 = np.zeros(npins, np.int64)
    dist2 = np.empty(npins)
    next2 = np.empty(npins, np.int64)
    i_start = i1 - 1
    while True:
        for j in range(npins):
            base2[j] = base1[j] + (best[j] - int(side) * (i_start - last[j])) * nc * h1
            lower = dist[j] - radius[j] * h1 * abs(i_start - last[j]) - 1e-8
            next2[j] = 0 if (j == j1 or lower <= 0.0) else int(lower / (radius[j] * h2))
            best2[j] = 0
            last2[j] = 0
        start = out0 + side * i_start * h1
        i2, j2 = _scan(ux, uy, pin_r, start, side, h2, STAGE2_STEPS + 1,
                       base2, best2, last2, dist2, next2, radius, knots, count, coef_x, coef_y, nc)
        if i2 != 0 or i_start == 0:
            break
        i_start -= 1
    if i2 < 0:
        return side * (i_start * h1 + STAGE2_STEPS * h2), j1 + 1
    if i2 == 0:
        return 0.0, j2 + 1
    return side * (i_start * h1 + (i2 - 1) * h2), j2 + 1


@njit
def measured_tpdpm_curves(pin_x, pin_y, pin_r, ea, knots, count, coef_x, coef_y, nc, input_rad,
                          lag, lead, pin_lag, pin_lead, clearance):
    """Fill lag/lead (rad), contact pins and discrete min clearance (mm) at every input angle (TPDPM)."""
    npins = pin_x.shape[0]
    base, radius = np.empty(npins), np.empty(npins)
    ux, uy, dist0 = np.empty(npins), np.empty(npins), np.empty(npins)
    h_p = nc * STAGE1_STEP_RAD
    for i in range(input_rad.shape[0]):
        phi1 = input_rad[i]
        ocx, ocy = ea * math.cos(phi1), ea * math.sin(phi1)
        out0 = phi1 / nc
        gmin = math.inf
        for j in range(npins):
            ux[j], uy[j] = pin_x[j] - ocx, pin_y[j] - ocy
            radius[j] = math.hypot(ux[j], uy[j])
            base[j] = nominal_contact_parameter(pin_x[j], pin_y[j], phi1, nc)
            m, d = _nearest_point(ux[j], uy[j], pin_r[j], out0, base[j], h_p, 0, knots, count, coef_x, coef_y, nc)
            base[j] += m * h_p
            dist0[j] = d
            gmin = min(gmin, d)
        clearance[i] = gmin
        if gmin < -INTERFERENCE_TOL_MM:
            lag[i], lead[i], pin_lag[i], pin_lead[i] = math.nan, math.nan, 0, 0
            continue
        lag[i], pin_lag[i] = _side(ux, uy, pin_r, out0, -1.0, base, dist0, radius, knots, count, coef_x, coef_y, nc)
        lead[i], pin_lead[i] = _side(ux, uy, pin_r, out0, 1.0, base, dist0, radius, knots, count, coef_x, coef_y, nc)
