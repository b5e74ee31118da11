"""Exact contact kernel: lag δ− and lead δ+ as the nearest clearance roots (DESIGN.md §4).

Equivalent to the thesis's TCA (Eq. 2.23–2.24): at contact the pin centre lies on the
parallel curve of the pin-centre trochoid at distance r − rg, and the common normal is the
trochoid normal at the foot. Instead of solving (φ2, φ_TC, β) with fsolve per pin, for every
pin we know its clearance g(δ) and, by the envelope theorem, dg/dδ exactly; δ± are the nearest
roots of min_i g_i(δ) either side of δ = 0. Per side: (1) a joint Newton solve of the contact
equations for the pins whose linear root estimate is near the smallest, giving a first root t*;
(2) every other pin whose clearance *could* reach zero before t* — by the bound
g(t) ≥ g(0) + g'(0)·t − ½·M·t², M ≥ |g''| from the rotation and the trochoid's largest curvature —
is checked at t* and, if it is already touching there, its earlier root is bracketed in (0, t*).
So a contact on a pin with no first-order approach (a valley pin, large errors) is not missed.
The check at t* assumes a pin's clearance does not dip below zero and recover inside (0, t*);
TPDPM, which tests every pin at every 0.1″ candidate, found no such case in 2,100 random reducers
with 2 µm errors (tests/test_engine_properties.py compares the two). Converged to 1e-13 rad.

One solver for every profile: the clearance, the first root of a pin and the curvature bound come
from engine/contact_numba.py's primitive (parametric or traced profile, per disk).
"""
import math
from collections import namedtuple

import numpy as np

from .accelerate import njit
from .contact_numba import clearance, follows_foot, max_trochoid_curvature, uses_contact_newton
from .errors import INTERFERENCE_TOL_MM
from .profile_numba import nominal_contact_parameter, pin_in_disk_frame, tooth_of, trochoid
from .records import Pose

__all__ = ["exact_angle", "exact_curves", "max_trochoid_curvature", "ExactWork", "exact_work"]

ROOT_TOL_RAD = 1e-13
#: the joint Newton stops after a step smaller than this (the next error would be ~its square)
NEWTON_STOP_RAD = 1e-9
#: |dg/dδ| (mm/rad) below which a pin has no first-order approach (e.g. a pin tangent to a tip at
#: zero clearance: g grows both ways, so it is not a contact)
SLOPE_TOL = 1e-9
#: bound on the pin-centre-to-trochoid distance |d| ≈ |r − rg| used in the curvature bound, mm
LARGE_OFFSET_MM = 0.5
#: input steps up to this size start each foot from the previous angle's (~2°)
WARM_START_MAX_STEP_RAD = 0.035


#: per-pin scratch of the exact solver: clearance g, dg/dδ and foot φ at δ = 0
ExactWork = namedtuple("ExactWork", ["g0", "dg0", "phi0"])


def exact_work(npins: int) -> ExactWork:
    return ExactWork(np.empty(npins), np.empty(npins), np.empty(npins))


@njit
def _contact_newton(prof, px, py, r, pose, side, t, phi, theta):
    """Joint Newton on the contact equations (the TCA position/normal equations, Eq. 2.23–2.24,
    with the pin parameter β eliminated): c(δ) = T(φ) + (r − rg)·n_out(φ), unknowns t = |δ| and φ.

    Returns (t, φ, converged).
    """
    Rg, eg, nc = prof.Rg, prof.eg, prof.nc
    D = r - prof.rg
    for _ in range(12):
        cx, cy = pin_in_disk_frame(px, py, pose.ocx, pose.ocy, pose.out0 + side * t - theta)
        tx, ty, dx, dy, ddx, ddy = trochoid(phi, Rg, eg, nc)
        L = math.hypot(dx, dy)
        nx, ny = -dy / L, dx / L
        tdot = (dx * ddx + dy * ddy) / (L * L)
        dnx = -ddy / L - nx * tdot
        dny = ddx / L - ny * tdot
        fx = cx - tx - D * nx
        fy = cy - ty - D * ny
        a11, a21 = -side * cy, side * cx  # dF/dt
        a12, a22 = -dx - D * dnx, -dy - D * dny  # dF/dφ
        det = a11 * a22 - a12 * a21
        if det == 0.0:
            return t, phi, False
        dt = (-fx * a22 + fy * a12) / det
        dphi = (-a11 * fy + a21 * fx) / det
        t += dt
        phi += dphi
        # quadratic convergence: after a step below NEWTON_STOP_RAD the error is ~1e-18 rad
        if abs(dt) < NEWTON_STOP_RAD and abs(dphi) < nc * NEWTON_STOP_RAD * 10.0:
            return t, phi, True
    return t, phi, False


@njit
def _pin_root(prof, px, py, r, pose, side, t_est, hi, phi_guess):
    """|δ| of the first contact of one pin turning the disk in direction ``side`` (±1).

    Bracketed Newton on g(side·t) from ``t_est``; ``hi`` is a known touching |δ| (or inf).
    Returns t, inf when there is no root within a quarter turn.
    """
    lo = 0.0
    t = min(t_est, 0.5 * hi) if hi < math.inf else t_est
    phi = phi_guess
    follow = follows_foot(prof)
    for _ in range(80):
        g, phi, _, dg = clearance(prof, px, py, r, pose.ocx, pose.ocy, pose.out0 + side * t, phi)
        if g > 0.0:
            lo = t
        else:
            hi = t
        slope = side * dg  # dg/dt
        t_new = t - g / slope if slope < 0.0 else math.inf
        if not (lo < t_new < hi):
            if hi == math.inf:
                t_new = 2.0 * t + 1e-6
                if t_new > 0.5:
                    return math.inf
            else:
                t_new = 0.5 * (lo + hi)
        if follow:  # the facing point moves by −nc·Δδ: start the next foot there
            phi -= prof.nc * side * (t_new - t)
        if abs(t_new - t) < ROOT_TOL_RAD:
            return t_new
        t = t_new
    return t


@njit(inline="always")
def _clearances_at_rest(prof, ring, pose, phi1, work, warm):
    """Fill each pin's clearance g, dg/dδ and foot φ at δ = 0 (feet from ``phi0`` when ``warm``); min g."""
    g0, dg0, phi0 = work.g0, work.dg0, work.phi0
    gmin = math.inf
    for j in range(ring.x.shape[0]):
        guess = phi0[j] if warm else nominal_contact_parameter(ring.x[j], ring.y[j], phi1, ring.nc)
        g, phi, _, dg = clearance(prof, ring.x[j], ring.y[j], ring.r[j], pose.ocx, pose.ocy, pose.out0, guess)
        g0[j], dg0[j], phi0[j] = g, dg, phi
        gmin = min(gmin, g)
    return gmin


@njit
def _pin_first_root(prof, px, py, r, pose, side, t_est, phi0):
    """|δ| of a pin's first contact from its linear estimate ``t_est``: the joint Newton where the
    profile has one (the bracketed 1-D search when it fails, lands behind δ = 0 or leaves the tooth),
    else the 1-D search from the facing point."""
    nc = prof.nc
    if not uses_contact_newton(prof):
        return _pin_root(prof, px, py, r, pose, side, t_est, math.inf, phi0 - nc * side * t_est)
    k = tooth_of(phi0, nc)
    phi_start = phi0 - nc * side * t_est  # the facing point moves by −nc·δ
    t, phi_c, ok = _contact_newton(prof, px, py, r, pose, side, t_est, phi_start, prof.teeth[k])
    if not ok or t < -ROOT_TOL_RAD or (prof.has_pitch and tooth_of(phi_c, nc) != k):
        t = _pin_root(prof, px, py, r, pose, side, t_est, math.inf, phi0)
    return t


@njit(inline="always")
def _first_root(prof, ring, pose, side, work):
    """Step (1): the root of the pin whose linear root estimate is the smallest. Returns (|δ| or inf,
    pin index or −1)."""
    g0, dg0, phi0 = work.g0, work.dg0, work.phi0
    npins = ring.x.shape[0]
    limit = math.inf
    for j in range(npins):
        slope = side * dg0[j]
        if slope < -SLOPE_TOL:
            limit = min(limit, max(g0[j], 0.0) / -slope)
    t_best = math.inf
    j_best = -1
    for j in range(npins):
        slope = side * dg0[j]
        if slope >= -SLOPE_TOL:  # no first-order approach: left to the bound-and-verify pass
            continue
        t_est = max(g0[j], 0.0) / -slope
        if t_est > limit:
            continue
        t = _pin_first_root(prof, ring.x[j], ring.y[j], ring.r[j], pose, side, t_est, phi0[j])
        if t < t_best:
            t_best, j_best = t, j
    return t_best, j_best


@njit(inline="always")
def _verify_others(prof, ring, pose, side, work, t_best, j_best):
    """Step (2): any other pin that could touch before ``t_best`` by g(t) >= g0 + v·t − ½·M·t² is
    checked at t_best and, if touching there, its earlier root is bracketed. Returns (|δ|, pin)."""
    g0, dg0, phi0 = work.g0, work.dg0, work.phi0
    kappa, nc = prof.kappa, prof.nc
    for j in range(ring.x.shape[0]):
        if j == j_best:
            continue
        px, py, r = ring.x[j], ring.y[j], ring.r[j]
        v = side * dg0[j]
        radius = math.hypot(px - pose.ocx, py - pose.ocy)
        M = radius + radius * radius * kappa / max(1.0 - kappa * LARGE_OFFSET_MM, 0.1)
        t_lower = (v + math.sqrt(v * v + 2.0 * M * max(g0[j], 0.0))) / M
        if t_lower >= t_best:
            continue
        if t_best < math.inf:
            g_at, _, _, _ = clearance(prof, px, py, r, pose.ocx, pose.ocy, pose.out0 + side * t_best,
                                      phi0[j] - nc * side * t_best)
            if g_at >= 0.0:
                continue
        t = _pin_root(prof, px, py, r, pose, side, max(t_lower, 1e-9), t_best, phi0[j])
        if t < t_best:
            t_best, j_best = t, j
    return t_best, j_best


@njit
def exact_angle(prof, ring, ea, phi1, work, warm):
    """Lag, lead (rad), their contact pins (1-based) and the min clearance at one input angle.

    ``prof``: the disk's profile (its ``kappa`` the curvature bound); ``ea`` its eccentricity (mm);
    ``work`` an :data:`ExactWork`; with ``warm`` the feet in ``work.phi0`` (of the previous input angle,
    already shifted) start the foot iterations. Interfering angles give NaN angles and pins 0.
    """
    pose = Pose(ea * math.cos(phi1), ea * math.sin(phi1), phi1 / ring.nc)
    gmin = _clearances_at_rest(prof, ring, pose, phi1, work, warm)
    if gmin < -INTERFERENCE_TOL_MM:
        return math.nan, math.nan, 0, 0, gmin
    lag = math.nan
    lead = math.nan
    pin_lag = 0
    pin_lead = 0
    for side in (-1.0, 1.0):
        t_best, j_best = _first_root(prof, ring, pose, side, work)
        t_best, j_best = _verify_others(prof, ring, pose, side, work, t_best, j_best)
        if t_best == math.inf:
            j_best = -1
            t_best = math.nan
        if side < 0.0:
            lag, pin_lag = -t_best, j_best + 1
        else:
            lead, pin_lead = t_best, j_best + 1
    return lag, lead, pin_lag, pin_lead, gmin


@njit
def exact_curves(prof, ring, ea, input_rad, out):
    """Fill ``out`` (a :data:`engine.records.DiskCurves` of (m,) arrays): lag/lead (rad), contact pins
    and min clearance (mm) at every input angle."""
    npins = ring.x.shape[0]
    work = ExactWork(np.empty(npins), np.empty(npins), np.empty(npins))
    phi0 = work.phi0
    for i in range(input_rad.shape[0]):
        # warm start: each foot moves by −Δφ1 between input angles (exact with no error)
        warm = i > 0 and abs(input_rad[i] - input_rad[i - 1]) < WARM_START_MAX_STEP_RAD
        if warm:
            for j in range(npins):
                phi0[j] -= input_rad[i] - input_rad[i - 1]
        a, b, pa, pb, c = exact_angle(prof, ring, ea, input_rad[i], work, warm)
        out.lag[i], out.lead[i], out.pin_lag[i], out.pin_lead[i], out.clearance[i] = a, b, pa, pb, c
