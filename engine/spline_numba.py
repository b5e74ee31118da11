"""Numba primitives of a traced profile (per-tooth cubic splines, engine/measured_profile.py).

The disk profile is no longer the parallel curve of a trochoid but, on tooth k, the spline curve
S_k(u) = (X_k(u), Y_k(u)), u = φ − 2πk the local trochoid parameter of the nominal profile. The
measured points already carry form, pitch and equidistant deviations, so no tooth is turned.

Clearance of a pin (centre c in the disk frame, radius r): g = (c − S(u*))·n_out(u*) − r at the foot
u* of the perpendicular from c on the tooth facing the pin (Newton on (c − S)·S' = 0); past a tooth's
first or last point its end point is the nearest. dg/dδ = (perp c)·n_out by the envelope theorem, as
for the parametric profile (engine/profile_numba.py). The solvers that use these (one exact, one
TPDPM) reach them through engine/contact_numba.py.
"""
import math

from .accelerate import njit
from .profile_numba import FOOT_TOL, TWO_PI, pin_in_disk_frame, tooth_of

#: near a tooth's end (this fraction of its arc) the neighbouring tooth is checked too
END_FRACTION = 0.02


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
def spline_point(prof, k, u):
    """S_k(u), S_k'(u), S_k''(u) (6 floats); beyond the ends the end intervals' cubics continue."""
    knots, coef_x, coef_y = prof.knots, prof.coef_x, prof.coef_y
    i = _interval(k, u, knots, prof.count)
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
def spline_profile_point(prof, phi):
    """Point of the traced profile at trochoid parameter φ (on the tooth holding φ)."""
    knots, coef_x, coef_y = prof.knots, prof.coef_x, prof.coef_y
    q = math.floor(phi / TWO_PI)
    k = int(q) % prof.nc
    u = phi - TWO_PI * q
    i = _interval(k, u, knots, prof.count)
    t = u - knots[k, i]
    x = ((coef_x[k, i, 0] * t + coef_x[k, i, 1]) * t + coef_x[k, i, 2]) * t + coef_x[k, i, 3]
    y = ((coef_y[k, i, 0] * t + coef_y[k, i, 1]) * t + coef_y[k, i, 2]) * t + coef_y[k, i, 3]
    return x, y


@njit
def tooth_clearance(prof, cx, cy, r, k, u):
    """Clearance of a pin (centre c in the disk frame) to tooth k alone, foot by Newton from local u.

    Returns (clearance, local u of the foot, dclearance/dδ).
    """
    n = prof.count[k]
    u_lo, u_hi = prof.knots[k, 0], prof.knots[k, n - 1]
    u = min(max(u, u_lo), u_hi)
    for _ in range(40):
        x, y, dx, dy, ddx, ddy = spline_point(prof, k, u)
        rx, ry = cx - x, cy - y
        f = rx * dx + ry * dy
        df = -(dx * dx + dy * dy) + rx * ddx + ry * ddy
        step = f / (dx * dx + dy * dy) if df >= 0.0 else -f / df
        u_new = min(max(u + step, u_lo), u_hi)
        if abs(u_new - u) < FOOT_TOL:
            u = u_new
            break
        u = u_new
    x, y, dx, dy, _, _ = spline_point(prof, k, u)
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
def spline_clearance(prof, px, py, r, ocx, ocy, output_angle, phi_guess):
    """Clearance (mm) of one pin at one disk angle to the traced profile.

    Returns (clearance, φ of the foot, dclearance/dδ); near a tooth's end the neighbouring tooth is
    checked too and the smaller clearance kept.
    """
    nc = prof.nc
    cx, cy = pin_in_disk_frame(px, py, ocx, ocy, output_angle)
    k = tooth_of(phi_guess, nc)
    base = TWO_PI * math.floor(phi_guess / TWO_PI)
    g, u, dg = tooth_clearance(prof, cx, cy, r, k, phi_guess - base)
    phi = base + u
    frac = u / TWO_PI
    if frac < END_FRACTION or frac > 1.0 - END_FRACTION:
        if frac < 0.5:
            kb, base_b = (k - 1) % nc, base - TWO_PI
        else:
            kb, base_b = (k + 1) % nc, base + TWO_PI
        gb, ub, dgb = tooth_clearance(prof, cx, cy, r, kb, phi - base_b)
        if gb < g:
            g, phi, dg = gb, base_b + ub, dgb
    return g, phi, dg
