"""Numba primitives of the parametric profile: trochoid, profile point, pin clearance.

The disk profile (Eq. 2.13–2.18) is the inward parallel curve, at distance rg, of the
pin-centre trochoid T(φ) = (Rg cos(φ/nc) − eg cos(φ·np/nc), −Rg sin(φ/nc) + eg sin(φ·np/nc)).
Tooth k (φ ∈ [2πk, 2π(k+1)]) is turned rigidly by θ_k about the disk centre (pitch error).
A pin of centre P and radius r, seen from the disk at output φ2 = φ1/nc + δ, sits at
c = Rot(φ2)(P − O_c) in the disk frame; its clearance to tooth k is
    g = d(Rot(−θ_k) c, T) + rg − r,
with d the signed distance to T, positive outside the disk (DESIGN.md §4).
"""
import math

from .accelerate import njit

TWO_PI = 2.0 * math.pi
#: Newton step (rad of φ) below which the foot is converged: the remaining distance error is
#: second order, ~|T'|²·step² < 1e-13 mm
FOOT_TOL = 1e-7
#: longest step (rad of φ) of the foot iteration, a fifth of a tooth's arc: a pin's foot moves
#: far less between input angles, and a longer Newton step comes from a near-zero curvature term
MAX_FOOT_STEP_RAD = 0.2


@njit
def trochoid(phi, Rg, eg, nc):
    """T(φ), T'(φ), T''(φ) of the pin-centre trochoid (6 floats)."""
    k = (nc + 1.0) / nc
    a = phi / nc
    b = phi * k
    ca, sa = math.cos(a), math.sin(a)
    cb, sb = math.cos(b), math.sin(b)
    tx = Rg * ca - eg * cb
    ty = -Rg * sa + eg * sb
    dx = -Rg / nc * sa + eg * k * sb
    dy = -Rg / nc * ca + eg * k * cb
    ddx = -Rg / (nc * nc) * ca + eg * k * k * cb
    ddy = Rg / (nc * nc) * sa - eg * k * k * sb
    return tx, ty, dx, dy, ddx, ddy


@njit
def profile_point(phi, Rg, rg, eg, nc):
    """Point of the modified disk profile at parameter φ, disk frame (Eq. 2.18a)."""
    tx, ty, dx, dy, _, _ = trochoid(phi, Rg, eg, nc)
    inv = 1.0 / math.hypot(dx, dy)
    # inward normal = clockwise perpendicular of T' (points into the disk)
    return tx + rg * dy * inv, ty - rg * dx * inv


@njit
def pin_in_disk_frame(px, py, ocx, ocy, angle):
    """c = Rot(angle)·(P − O_c): a fixed-frame point seen in a disk turned clockwise by ``angle``."""
    ca, sa = math.cos(angle), math.sin(angle)
    ux, uy = px - ocx, py - ocy
    return ca * ux - sa * uy, sa * ux + ca * uy


@njit
def trochoid_foot(cx, cy, phi, Rg, eg, nc):
    """Foot of the perpendicular from c onto T, by safeguarded Newton from ``phi``.

    Stops once the Newton step is below FOOT_TOL and returns the values at that iterate: the
    distance is stationary at the foot, so its error is second order in the remaining step.
    Near a strongly curved valley (K1 = e·np/Rp close to 1) |T'| is small and the distance's
    second derivative may vanish; a step longer than MAX_FOOT_STEP_RAD, or one that is not a
    Newton step towards a minimum, is cut to that length and halved until the distance falls,
    so the iteration stays on the local foot instead of jumping to another tooth.
    Returns (φ_foot, signed distance, outward normal x, outward normal y, converged).
    """
    converged = False
    guarded = False
    d2_prev = math.inf
    phi_prev = phi
    step = 0.0
    for _ in range(60):
        tx, ty, dx, dy, ddx, ddy = trochoid(phi, Rg, eg, nc)
        rx, ry = cx - tx, cy - ty
        if guarded:
            d2 = rx * rx + ry * ry
            if d2 > d2_prev:  # the cut step overshot: halve it
                step *= 0.5
                phi = phi_prev + step
                continue
            guarded = False
        f = rx * dx + ry * dy
        df = -(dx * dx + dy * dy) + rx * ddx + ry * ddy
        if df >= 0.0:  # not a distance minimum: fall back to a gradient step
            step = f / (dx * dx + dy * dy)
            guarded = True
        else:
            step = -f / df
        if abs(step) > MAX_FOOT_STEP_RAD:
            step = math.copysign(MAX_FOOT_STEP_RAD, step)
            guarded = True
        if abs(step) < FOOT_TOL:
            converged = True
            break
        if guarded:
            d2_prev = rx * rx + ry * ry
            phi_prev = phi
        phi += step
    inv = 1.0 / math.hypot(dx, dy)
    nx, ny = -dy * inv, dx * inv
    return phi, rx * nx + ry * ny, nx, ny, converged


@njit
def tooth_of(phi, nc):
    """Index k of the tooth arc [2πk, 2π(k+1)) holding parameter φ (any real φ)."""
    k = int(math.floor(phi / TWO_PI)) % nc
    return k


@njit
def nominal_contact_parameter(px, py, phi1, nc):
    """Trochoid parameter facing the pin at input φ1: φ = −nc·ψ − φ1, ψ the pin's polar angle.

    Exact for a nominal pin (DESIGN.md §2), a close start for measured ones.
    """
    return -nc * math.atan2(py, px) - phi1


@njit
def pin_clearance(prof, px, py, r, ocx, ocy, output_angle, phi_guess):
    """Clearance (mm) of one pin at one disk angle, with the tooth that faces it.

    Returns (clearance, φ_foot, tooth k, dclearance/dδ). The derivative uses the envelope
    theorem: dg/dδ = (perp c)·n_out at the foot. With pitch error the clearance is the distance to
    the arc of the tooth holding the foot; near a valley the pin may also face the neighbouring,
    differently turned tooth, and when each tooth's foot lies beyond its own arc (the pin faces the
    gap between two turned teeth) the clearance is the smaller of the two arc distances. ``prof``: the
    disk's parametric profile (:class:`engine.records.Profile`).
    """
    Rg, rg, eg, nc, tooth_angle, has_pitch = prof.Rg, prof.rg, prof.eg, prof.nc, prof.teeth, prof.has_pitch
    k = tooth_of(phi_guess, nc)
    theta = tooth_angle[k]
    cx, cy = pin_in_disk_frame(px, py, ocx, ocy, output_angle - theta)
    phi, d, nx, ny, _ = trochoid_foot(cx, cy, phi_guess, Rg, eg, nc)
    k2 = tooth_of(phi, nc)
    if has_pitch and k2 != k:
        k = k2
        theta = tooth_angle[k]
        cx, cy = pin_in_disk_frame(px, py, ocx, ocy, output_angle - theta)
        phi, d, nx, ny, _ = trochoid_foot(cx, cy, phi, Rg, eg, nc)
        if tooth_of(phi, nc) != k:
            # the foot of each tooth lies beyond its own arc: the pin faces the valley between them
            valley = TWO_PI * math.floor(phi / TWO_PI + 0.5)
            ka = tooth_of(valley - 0.5 * math.pi, nc)
            kb = tooth_of(valley + 0.5 * math.pi, nc)
            g, dg = arc_clearance(prof, px, py, r, ocx, ocy, output_angle - tooth_angle[ka], valley, ka)
            gb, dgb = arc_clearance(prof, px, py, r, ocx, ocy, output_angle - tooth_angle[kb], valley, kb)
            if gb < g:
                return gb, valley, kb, dgb
            return g, valley, ka, dg
    if d > 0.0:
        phi_m = _mirror_foot_start(phi, d, Rg, eg, nc)
        if phi_m == phi_m:
            km = tooth_of(phi_m, nc) if has_pitch else k
            cmx, cmy = pin_in_disk_frame(px, py, ocx, ocy, output_angle - tooth_angle[km])
            phi_m, dm, nmx, nmy, _ = trochoid_foot(cmx, cmy, phi_m, Rg, eg, nc)
            if dm < d and (not has_pitch or tooth_of(phi_m, nc) == km):
                phi, d, nx, ny, cx, cy, k = phi_m, dm, nmx, nmy, cmx, cmy, km
    g = d + rg - r
    dg = -cy * nx + cx * ny
    if has_pitch:
        # near a valley the pin may also face the neighbouring, differently turned tooth
        frac = phi / TWO_PI - math.floor(phi / TWO_PI)
        if frac < 0.02 or frac > 0.98:
            kb = (k - 1) % nc if frac < 0.5 else (k + 1) % nc
            valley = TWO_PI * math.floor(phi / TWO_PI + 0.5)
            gb, dgb = arc_clearance(prof, px, py, r, ocx, ocy, output_angle - tooth_angle[kb], valley, kb)
            if gb < g:
                g, dg = gb, dgb
    return g, phi, k, dg


@njit
def _mirror_foot_start(phi, d, Rg, eg, nc):
    """Start for a second foot across the valley, or NaN when there can be none.

    A valley of T is concave with radius ρ_v = (Rg/nc − eg·k)² / (eg·k² − Rg/nc²), k = np/nc, which
    is small when K1 = eg·np/Rg nears 1 (ρ_v → 0: the epicycloid's cusp). A pin centre outside T
    farther than about ρ_v from it (pins larger than rg) sees the valley bottom as a distance maximum,
    with one foot on each side; a foot within a quarter tooth of a valley, at a distance over ρ_v / 2,
    is checked against the foot found from its mirror image across the valley.
    """
    kk = (nc + 1.0) / nc
    den = eg * kk * kk - Rg / (nc * nc)
    if den <= 0.0:
        return math.nan
    rho_valley = (Rg / nc - eg * kk) ** 2 / den
    if d <= 0.5 * rho_valley:
        return math.nan
    valley = TWO_PI * math.floor(phi / TWO_PI + 0.5)
    if abs(phi - valley) > 0.25 * TWO_PI:
        return math.nan
    return 2.0 * valley - phi


@njit
def arc_clearance(prof, px, py, r, ocx, ocy, angle, valley, k):
    """Clearance of a pin to the arc of tooth k only: its foot, or else the profile end at the valley."""
    Rg, rg, eg, nc = prof.Rg, prof.rg, prof.eg, prof.nc
    cx, cy = pin_in_disk_frame(px, py, ocx, ocy, angle)
    phi, d, nx, ny, _ = trochoid_foot(cx, cy, valley, Rg, eg, nc)
    if tooth_of(phi, nc) == k:
        return d + rg - r, -cy * nx + cx * ny
    # foot beyond the arc: the nearest point of this tooth is the profile's end at the valley
    ex, ey = profile_point(valley, Rg, rg, eg, nc)
    ux, uy = cx - ex, cy - ey
    dist = math.hypot(ux, uy)
    if dist == 0.0:
        return -r, 0.0
    return dist - r, (-cy * ux + cx * uy) / dist


@njit
def convex_curvature_radius(phi, Rg, eg, nc):
    """Radius of curvature (mm) of the trochoid at φ where it bends round the disk centre, else inf."""
    _, _, dx, dy, ddx, ddy = trochoid(phi, Rg, eg, nc)
    cross = dx * ddy - dy * ddx
    if cross >= 0.0:
        return math.inf
    return math.hypot(dx, dy) ** 3 / -cross


@njit
def min_convex_curvature_radii(Rg, eg, nc, out):
    """Per reducer, the smallest convex radius of curvature over one tooth: a 129-point scan, then a
    golden-section refinement between the neighbours of the smallest sample."""
    coarse = 128
    h = TWO_PI / coarse
    golden = 0.5 * (math.sqrt(5.0) - 1.0)
    for r in range(Rg.shape[0]):
        best, i_best = math.inf, -1
        for i in range(coarse + 1):
            v = convex_curvature_radius(i * h, Rg[r], eg[r], nc)
            if v < best:
                best, i_best = v, i
        if i_best >= 0:
            a, b = (i_best - 1) * h, (i_best + 1) * h
            c, d = b - golden * (b - a), a + golden * (b - a)
            fc, fd = convex_curvature_radius(c, Rg[r], eg[r], nc), convex_curvature_radius(d, Rg[r], eg[r], nc)
            for _ in range(40):
                if fc < fd:
                    b, d, fd = d, c, fc
                    c = b - golden * (b - a)
                    fc = convex_curvature_radius(c, Rg[r], eg[r], nc)
                else:
                    a, c, fc = c, d, fd
                    d = a + golden * (b - a)
                    fd = convex_curvature_radius(d, Rg[r], eg[r], nc)
            best = min(best, fc, fd)
        out[r] = best
