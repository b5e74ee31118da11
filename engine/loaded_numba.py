"""Kernels of the quasi-static, frictionless loaded analysis (docs/loaded.md), every reducer kind.

Input (crank) locked at φ1, torque T on the output (N·mm inside the kernels; T > 0 presses the disks
onto their lag side). One unknown per angle: the output's rotation y (rad, output coordinates, as the
kinematic lag and lead). Disk d sits at its own coordinate x_d (engine/assembly_numba.py): with the
ideal output x_d = y − output_shift[d]; with output pins (rigid, with their hole clearance) the disk
floats between x⁺_d and x⁻_d, the solutions of y = x + shift + u±(x) (u± the hole interval,
:func:`engine.assembly_numba.hole_interval`), and transmits max(τ_d(x⁻), 0) + min(τ_d(x⁺), 0).

Pin i of disk d has the exact signed clearance c_i(x) and dc_i/dδ from the one primitive
(:func:`engine.contact_numba.clearance`); it touches when c_i < 0 with approach w_i = −c_i and carries
F_i = F(w_i) along the normal (Johnson's line contact, eq. 4.45, or Palmgren). The disk's torque is
τ_d(x) = Σ F_i·dc_i/dδ (N·mm; = −dU/dx, U the contacts' elastic energy, so it decreases with x), and the
equilibrium is Σ_d τ_d = T: a bracketed Newton on y with the tangent −Σ k_i·(dc_i/dδ)² (k = dF/dw).
Preload (pins overlapping at the theoretical position) and binding disks are the same equation at
T = 0; a free reducer at T = 0 has no unique rotation (the free play [lag, lead]): NaN there.
"""
import math
from collections import namedtuple

import numpy as np

from .accelerate import njit
from .assembly_numba import BINDING, FREE, HOLE_INTERFERING, combine_angle, hole_interval, new_angle_work
from .contact_numba import clearance, disk_profile, prepare, profile_curvature, reducer_at
from .exact_numba import LARGE_OFFSET_MM, WARM_START_MAX_STEP_RAD, ExactWork, exact_angle

#: contact laws (:data:`ContactLaw` ``kind``)
JOHNSON, PALMGREN = 0, 1
#: Palmgren's line contact: approach (mm) = PALMGREN_C·Q^0.9 / L^0.8 (Q N, L mm)
PALMGREN_C = 3.84e-5
#: the contact law: ``kind``, face width L (mm), (1 − ν²)/(π·E) of the pin and the disk (mm²/N), the
#: contact modulus E* (MPa) and the cap on the log radii of Johnson's approach (mm, Rp)
ContactLaw = namedtuple("ContactLaw", ["kind", "face_width_mm", "c_pin", "c_disk", "e_star_MPa", "log_radius_cap_mm"])
#: per-angle results (m angles, L torque levels, N disks, np pins): rotation (rad), torque residual
#: (N·mm), per-pin force (N), Hertz pressure p0 (MPa) and half-width (mm); the kinematic lag, lead
#: (rad) and state (engine.assembly_numba) at the angle; ``ok`` False where the level was not solved
LoadedCurves = namedtuple("LoadedCurves", ["rotation", "residual", "force", "p0", "half_width", "lag", "lead",
                                           "state", "ok"])
#: scratch of one reducer: the feet per disk per pin, forces, p0, half-widths at the last evaluation,
#: the kinematic combination's work, each pin's last evaluated disk coordinate and clearance (the skip
#: bound of :func:`disk_torque`), the counts (pin clearances, torque evaluations), each pin's last
#: ln P (Johnson's start), each disk's last hole offsets u−, u+, the exact solver's per-disk clearances,
#: arms and feet at rest, each level's deflection at the two previous and this input angle and the
#: previous angle's T = 0 equilibrium (the warm starts)
LoadedWork = namedtuple("LoadedWork", ["feet", "force", "p0", "half_width", "angle", "x_ref", "g_ref", "count",
                                       "log_p", "u_last", "g0", "dg0", "phi0", "s_prev2", "s_prev", "s_cur", "y_eq"])
#: the probe step where the starting point has no contact stiffness (rad, ~2″)
PROBE_RAD = 1e-5
#: first bracket step (rad, ~0.2″) and the widest rotation searched (rad, ~6°)
FIRST_STEP_RAD = 1e-6
MAX_ROTATION_RAD = 0.1
#: a pin is skipped while its clearance is bounded above this (mm)
SKIP_MARGIN_MM = 1e-6
#: the torque residual's floor (N·mm), the T = 0 equilibrium's tolerance
ABS_TOL_NMM = 1e-9
#: the bracket is converged below this width (rad)
ROTATION_TOL_RAD = 1e-15


@njit(inline="always")
def johnson_force(law, w, R, R1, R2, q_guess):
    """Force (N) and stiffness dF/dw (N/mm) of a line contact at approach ``w`` (mm, > 0), and ln P.

    Johnson eq. 4.45: w = P·[c1·(2 ln(4R1/a) − 1) + c2·(2 ln(4R2/a) − 1)], a² = 4PR/(πE*), P = F/L;
    with q = ln P it is w = e^q·(B − s·q), s = c1 + c2, solved by Newton on q from ``q_guess`` (the
    pin's last ln P; NaN: a first-order start).
    """
    c1, c2, es = law.c_pin, law.c_disk, law.e_star_MPa
    s = c1 + c2
    B = c1 * (2.0 * math.log(4.0 * R1) - 1.0) + c2 * (2.0 * math.log(4.0 * R2) - 1.0) - s * math.log(
        4.0 * R / (math.pi * es))
    lw = math.log(w)
    if q_guess == q_guess and B - s * q_guess > s:
        q = q_guess
    else:
        q = lw - math.log(max(B - s * (lw - math.log(B)), s))
    for _ in range(50):
        m = B - s * q
        if m <= s:  # beyond the law's range (a half-width near 4R/e): clamp to its edge
            q = (B - 2.0 * s) / s
            m = B - s * q
        h = q + math.log(m) - lw
        dq = h / (1.0 - s / m)
        q -= dq
        if abs(dq) < 1e-14:
            break
    P = math.exp(q)
    dw_dP = B - s * q - s
    L = law.face_width_mm
    return P * L, L / max(dw_dP, 1e-300), q


@njit(inline="always")
def contact_force(law, w, R, R1, R2, q_guess):
    """(F N, dF/dw N/mm, ln P or NaN) of the contact law at approach ``w`` mm; (0, 0, NaN) for w ≤ 0."""
    if w <= 0.0:
        return 0.0, 0.0, math.nan
    if law.kind == PALMGREN:
        L = law.face_width_mm
        F = (w * L ** 0.8 / PALMGREN_C) ** (1.0 / 0.9)
        return F, F / (0.9 * w), math.nan
    return johnson_force(law, w, R, R1, R2, q_guess)


@njit(inline="always")
def hertz(law, F, R):
    """Hertz line contact of force F (N) on the relative radius R (mm): (p0 MPa, half-width mm)."""
    if F <= 0.0:
        return 0.0, 0.0
    P = F / law.face_width_mm
    return math.sqrt(P * law.e_star_MPa / (math.pi * R)), math.sqrt(4.0 * P * R / (math.pi * law.e_star_MPa))


@njit(inline="always")
def disk_torque(reducer, d, phi1, x, law, work):
    """Torque τ_d (N·mm) of disk ``d`` at its own coordinate x (rad) and its exact derivative dτ_d/dx;
    each pin's force, p0 and half-width go into ``work`` (row d).

    dτ/dx = Σ −k_i·(dc_i/dδ)² + F_i·d²c_i/dδ², with the distance function's second derivative
    d²c/dδ² = (|c|² − c′²)·κ/(1 + κ·(c + r)) − √(|c|² − c′²) (κ the disk's curvature at the foot,
    |c| the pin centre's distance to the disk centre; the profile is star-shaped about it).
    """
    ring, disks = reducer.ring, reducer.disks
    prof = disk_profile(reducer, d)
    phi_d = phi1 + disks.crank_offset[d]
    ea = disks.ea[d]
    ocx, ocy, out0 = ea * math.cos(phi_d), ea * math.sin(phi_d), phi_d / ring.nc
    cap = law.log_radius_cap_mm
    tau, dtau = 0.0, 0.0
    feet = work.feet[d]
    kappa_max = prof.kappa
    for j in range(ring.x.shape[0]):
        r = ring.r[j]
        # a pin that cannot touch yet: g(x) ≥ g(x_ref) − |c|·|Δx| − ½·M·Δx² (the exact solver's bound)
        dx = abs(x - work.x_ref[d, j])
        radius = math.hypot(ring.x[j] - ocx, ring.y[j] - ocy)
        M = radius + radius * radius * kappa_max / max(1.0 - kappa_max * LARGE_OFFSET_MM, 0.1)
        if work.g_ref[d, j] - radius * dx - 0.5 * M * dx * dx > SKIP_MARGIN_MM:
            work.force[d, j], work.p0[d, j], work.half_width[d, j] = 0.0, 0.0, 0.0
            continue
        work.count[0] += 1
        g, phi, _, dg = clearance(prof, ring.x[j], ring.y[j], r, ocx, ocy, out0 + x, feet[j])
        feet[j] = phi
        work.x_ref[d, j], work.g_ref[d, j] = x, g
        F, p0, a = 0.0, 0.0, 0.0
        if g < 0.0:
            kappa = profile_curvature(prof, phi)
            inv_R = 1.0 / r + kappa
            R = 1.0 / inv_R if inv_R > 0.0 else cap
            R2 = min(1.0 / abs(kappa), cap) if kappa != 0.0 else cap
            F, k, q = contact_force(law, -g, R, min(r, cap), R2, work.log_p[d, j])
            work.log_p[d, j] = q
            p0, a = hertz(law, F, R)
            t2 = max(radius * radius - dg * dg, 0.0)
            ddg = t2 * kappa / (1.0 + kappa * (g + r)) - math.sqrt(t2)
            tau += F * dg
            dtau += F * ddg - k * dg * dg
        work.force[d, j], work.p0[d, j], work.half_width[d, j] = F, p0, a
    return tau, dtau


@njit(inline="always")
def _disk_at(reducer, d, phi1, y, upper, work):
    """Disk ``d``'s own coordinate when the output is at y (rad): the ideal output's y − shift, or with
    output pins the solution of y = x + shift + u(x) (u = u− of the hole interval, u+ with ``upper``;
    the fixed point from the disk's last u, |du/dx| ~ 1e-4); NaN when its holes cannot hold the pins."""
    disks, output = reducer.disks, reducer.output
    shift = disks.output_shift[d]
    if not output.has_output:
        return y - shift
    phi_d = phi1 + disks.crank_offset[d]
    theta = phi1 / reducer.ring.nc
    side = 1 if upper else 0
    u_last = work.u_last[d, side]
    xo = y - u_last if u_last == u_last else y
    for _ in range(12):
        a = phi_d + theta + xo
        vx, vy = disks.ea[d] * math.cos(a), disks.ea[d] * math.sin(a)
        lo, hi, ok = hole_interval(output.wx, output.wy, output.w_len, output.w_arg, output.wr, output.hx[d],
                                   output.hy[d], output.hr[d], vx, vy)
        if not ok:
            return math.nan
        u = hi if upper else lo
        work.u_last[d, side] = u
        xn = y - u
        if abs(xn - xo) < 1e-16:
            xo = xn
            break
        xo = xn
    return xo - shift


@njit(inline="always")
def _zero_row(work, d):
    for j in range(work.force.shape[1]):
        work.force[d, j], work.p0[d, j], work.half_width[d, j] = 0.0, 0.0, 0.0


@njit(inline="always")
def output_torque(reducer, phi1, y, law, work, lead_side):
    """Σ_d of each disk's transmitted torque (N·mm) at output rotation y (rad), and its y-derivative
    (each disk's dτ_d/dx; du/dx ~ 1e-4 neglected: a tangent, not the residual); each pin's force, p0
    and half-width in ``work``. NaN when a disk's holes cannot hold their pins. With output pins a
    disk pushes on its holes from the lag side (τ(x⁻) > 0) or the lead side (τ(x⁺) < 0), or floats;
    ``lead_side`` (T < 0) tries the lead side first (the same result: the sides exclude each other)."""
    work.count[1] += 1
    total, dtotal = 0.0, 0.0
    has_output = reducer.output.has_output
    for d in range(reducer.disks.Rg.shape[0]):
        if not has_output:
            t, dt = disk_torque(reducer, d, phi1, _disk_at(reducer, d, phi1, y, False, work), law, work)
            total += t
            dtotal += dt
            continue
        first = lead_side
        for side in range(2):
            upper = first if side == 0 else not first
            x = _disk_at(reducer, d, phi1, y, upper, work)
            if math.isnan(x):
                return math.nan, math.nan
            t, dt = disk_torque(reducer, d, phi1, x, law, work)
            if (t < 0.0) if upper else (t > 0.0):
                total += t
                dtotal += dt
                break
            if side == 1:  # floating in its holes: no load
                _zero_row(work, d)
    return total, dtotal


@njit
def solve_rotation(reducer, phi1, T, y0, t0, dt0, known, y_zero, guess, law, tol, work):
    """The output rotation y (rad) with Σ τ_d(y) = T (N·mm) to |residual| ≤ tol·|T| (≥ ABS_TOL_NMM).

    ``y0``: a start whose torque ``t0`` and tangent ``dt0`` are given with ``known`` (a previous level's
    solution, or 0 at a contact just closing), else evaluated; ``guess`` (NaN: none) the first point
    tried (a prediction from the previous input angle). τ decreases with y; every evaluation narrows a
    bracket [lo, hi] (τ(lo) > T ≥ τ(hi)); each step is Newton's on ln|τ| against ln|y − y_zero| when
    ``y_zero`` (the side's unloaded rotation, τ = 0 there) is given, a power law matching τ and its
    tangent (quadratic, and exact for τ ∝ s^p), else Newton's on τ; bisection where a step leaves the
    bracket, a doubling search while one side is open. Returns (y, residual N·mm, tangent at y, ok);
    ``work`` holds each pin's force, p0 and half-width at y (the last point evaluated).
    """
    tol = max(tol * abs(T), ABS_TOL_NMM)  # relative to T; absolute at T = 0 (preload)
    lead_side = T < 0.0
    if not known:
        t0, dt0 = output_torque(reducer, phi1, y0, law, work, lead_side)
        if math.isnan(t0):
            return math.nan, math.nan, 0.0, False
        if abs(t0 - T) <= tol:
            return y0, t0 - T, dt0, True
    lo, hi = -math.inf, math.inf
    if t0 > T:
        lo = y0
    else:
        hi = y0
    # the first point: the guess, else a step from y0
    y = guess if (guess == guess and lo < guess < hi) else _step(y0, t0, dt0, T, y_zero, lo, hi)
    if y != y:  # no tangent at y0 (a contact just closing): a probe
        y = y0 + PROBE_RAD if t0 > T else y0 - PROBE_RAD
    t, dt = t0, dt0
    for _ in range(200):
        t, dt = output_torque(reducer, phi1, y, law, work, lead_side)
        if math.isnan(t):
            return math.nan, math.nan, 0.0, False
        if abs(t - T) <= tol:
            return y, t - T, dt, True
        if t > T:
            lo = y
        else:
            hi = y
        if hi - lo < ROTATION_TOL_RAD:
            return y, t - T, dt, True
        yn = _step(y, t, dt, T, y_zero, lo, hi)
        if not (lo < yn < hi):
            if lo > -math.inf and hi < math.inf:
                yn = 0.5 * (lo + hi)
            else:  # one side open and no usable step: double the distance from y0
                span = max(2.0 * abs(y - y0), FIRST_STEP_RAD)
                if span > 2.0 * MAX_ROTATION_RAD:
                    return math.nan, math.nan, 0.0, False
                yn = y0 + span if t > T else y0 - span
        y = yn
    t, dt = output_torque(reducer, phi1, y, law, work, lead_side)
    return y, t - T, dt, not math.isnan(t)


@njit(inline="always")
def _step(y, t, dt, T, y_zero, lo, hi):
    """The next point from (y, τ, dτ/dy): the power-law step about ``y_zero`` where τ and T have one
    sign beyond it, else Newton; NaN without a tangent."""
    if not dt < 0.0:
        return math.nan
    if y_zero == y_zero and t * T > 0.0:
        s = abs(y - y_zero)
        if s > 0.0:
            p = s * -dt / abs(t)
            if 0.5 < p < 20.0:
                sn = s * (T / t) ** (1.0 / p)
                return y_zero + sn if y > y_zero else y_zero - sn
    return y - (t - T) / dt


@njit
def _extrapolate(s2, s1):
    """A deflection at this angle from the two previous angles' (linear; the last one alone when the
    one before is missing or the line turns negative); NaN when the last is missing."""
    if s2 == s2:
        s = 2.0 * s1 - s2
        if s > 0.0:
            return s
    return s1


@njit
def _kinematic(reducer, phi1, work, warm, dphi):
    """The exact kinematic solution at φ1 (lag, lead, state), each disk with its own exact-solver work,
    whose clearances at rest (disk coordinate 0) and feet seed the loaded solver's pins; ``warm``
    moves the previous angle's feet by −Δφ1 (as the kinematic curves do)."""
    ring, disks = reducer.ring, reducer.disks
    n_disks, npins = disks.Rg.shape[0], ring.x.shape[0]
    aw = work.angle
    for d in range(n_disks):
        ex = ExactWork(work.g0[d], work.dg0[d], work.phi0[d])
        if warm:
            for j in range(npins):
                ex.phi0[j] -= dphi
        a, b, _, _, _ = exact_angle(disk_profile(reducer, d), ring, disks.ea[d], phi1 + disks.crank_offset[d], ex, warm)
        aw.disk_lag[d], aw.disk_lead[d] = a, b
        for j in range(npins):
            work.feet[d, j] = ex.phi0[j]
            work.x_ref[d, j], work.g_ref[d, j] = 0.0, ex.g0[j]
            work.log_p[d, j] = math.nan
        work.u_last[d, 0], work.u_last[d, 1] = math.nan, math.nan
    return combine_angle(reducer, phi1, aw.disk_lag, aw.disk_lead, aw.hole_lo, aw.hole_hi)


@njit
def loaded_angle(reducer, phi1, torques, law, tol, work, out, i, warm, dphi):
    """Every torque level at one input angle φ1 into row ``i`` of ``out`` (:data:`LoadedCurves`).

    ``reducer`` prepared; ``torques`` (L,) N·mm, any order, 0 allowed. Levels of one sign start from
    the last solved level of that sign, the first from the kinematic lag (T > 0) or lead (T < 0) when
    the reducer is free there, else from the T = 0 equilibrium (preload, binding). With ``warm`` (the
    previous input angle Δφ1 = ``dphi`` before, solved in ``work``) each level's first point is its
    deflection there from its side's unloaded rotation, scaled by this angle's change of the level it
    starts from; the solution does not depend on it (the same tolerance).
    """
    n_disks, npins = reducer.disks.Rg.shape[0], reducer.ring.x.shape[0]
    lag, lead, st = _kinematic(reducer, phi1, work, warm, dphi)
    out.lag[i], out.lead[i], out.state[i] = lag, lead, st
    free = st == FREE
    s_prev2, s_prev, s_cur = work.s_prev2, work.s_prev, work.s_cur
    if warm:
        s_prev2[:] = s_prev
        s_prev[:] = s_cur
    else:
        s_prev2[:] = math.nan
        s_prev[:] = math.nan
    s_cur[:] = math.nan
    z_pos, z_neg = lag, lead  # each side's unloaded rotation
    # τ and its tangent at each side's start: 0 at a free reducer's contact (Johnson: no stiffness yet)
    t_pos, dt_pos, t_neg, dt_neg = 0.0, 0.0, 0.0, 0.0
    known_pos, known_neg = free, free
    k_pos, k_neg = -1, -1  # the level each side's start was solved at (−1: its unloaded rotation)
    if not free:
        z_pos, z_neg = math.nan, math.nan
        y_mid = 0.0
        if st == BINDING:
            y_mid = 0.5 * (lag + lead)
        if st == HOLE_INTERFERING:
            y_mid = math.nan
        y_pos, y_neg = y_mid, y_mid
        if y_mid == y_mid:
            y_start = work.y_eq[0] if warm and work.y_eq[0] == work.y_eq[0] else y_mid
            y0, r0, d0, ok0 = solve_rotation(reducer, phi1, 0.0, y_start, 0.0, 0.0, False, math.nan, math.nan, law,
                                              tol, work)
            if ok0:
                z_pos, z_neg, y_pos, y_neg = y0, y0, y0, y0
                t_pos, dt_pos, t_neg, dt_neg = r0, d0, r0, d0
                known_pos, known_neg = True, True
        work.y_eq[0] = z_pos
    else:
        y_pos, y_neg = z_pos, z_neg
    for k in range(torques.shape[0]):
        T = torques[k]
        fields_nan = False
        if T == 0.0 and free:
            out.rotation[i, k], out.residual[i, k], out.ok[i, k] = math.nan, 0.0, True
            for d in range(n_disks):
                for j in range(npins):
                    out.force[i, k, d, j], out.p0[i, k, d, j], out.half_width[i, k, d, j] = 0.0, 0.0, 0.0
            continue
        if T == 0.0:  # the T = 0 equilibrium (solved above; the work holds it again after one evaluation)
            if z_pos == z_pos:
                y, res, _, ok = solve_rotation(reducer, phi1, 0.0, z_pos, 0.0, 0.0, False, math.nan, math.nan, law,
                                               tol, work)
            else:
                y, res, ok = math.nan, math.nan, False
            fields_nan = not ok
        else:
            pos = T > 0.0
            start = y_pos if pos else y_neg
            zero = z_pos if pos else z_neg
            kk = k_pos if pos else k_neg
            if start != start:
                fields_nan = True
                y, res, ok = math.nan, math.nan, False
            else:
                guess = math.nan
                if warm and s_prev[k] == s_prev[k]:
                    scale = 1.0
                    if kk >= 0:
                        base = _extrapolate(s_prev2[kk], s_prev[kk])
                        if base > 0.0:
                            scale = s_cur[kk] / base
                    sg = _extrapolate(s_prev2[k], s_prev[k]) * scale
                    guess = zero - sg if pos else zero + sg
                if pos:
                    y, res, dt, ok = solve_rotation(reducer, phi1, T, start, t_pos, dt_pos, known_pos, zero, guess,
                                                    law, tol, work)
                else:
                    y, res, dt, ok = solve_rotation(reducer, phi1, T, start, t_neg, dt_neg, known_neg, zero, guess,
                                                    law, tol, work)
                fields_nan = not ok
                if ok:
                    s_cur[k] = abs(y - zero)
                    if pos:
                        y_pos, t_pos, dt_pos, known_pos, k_pos = y, T + res, dt, True, k
                    else:
                        y_neg, t_neg, dt_neg, known_neg, k_neg = y, T + res, dt, True, k
        out.rotation[i, k], out.residual[i, k], out.ok[i, k] = y, res, ok
        for d in range(n_disks):
            for j in range(npins):
                if fields_nan:
                    out.force[i, k, d, j], out.p0[i, k, d, j], out.half_width[i, k, d, j] = math.nan, math.nan, math.nan
                else:
                    out.force[i, k, d, j] = work.force[d, j]
                    out.p0[i, k, d, j] = work.p0[d, j]
                    out.half_width[i, k, d, j] = work.half_width[d, j]


@njit
def new_loaded_work(disks, npins, levels):
    z = np.zeros((disks, npins))
    return LoadedWork(np.empty((disks, npins)), z.copy(), z.copy(), z.copy(), new_angle_work(npins, disks),
                      z.copy(), np.full((disks, npins), -math.inf), np.zeros(4, np.int64), np.full((disks, npins), math.nan),
                      np.full((disks, 2), math.nan), z.copy(), z.copy(), z.copy(), np.full(levels, math.nan),
                      np.full(levels, math.nan), np.full(levels, math.nan), np.full(1, math.nan))


@njit
def loaded_curves(reducer, input_rad, torques, law, tol, out):
    """:func:`loaded_angle` at every input angle (rad) of one reducer (prepared here), each angle
    warm-started from the previous one when it is within the kinematic curves' warm-start step; returns
    the counts (pin clearances evaluated, torque evaluations)."""
    prepare(reducer)
    work = new_loaded_work(reducer.disks.Rg.shape[0], reducer.ring.x.shape[0], torques.shape[0])
    for i in range(input_rad.shape[0]):
        dphi = input_rad[i] - input_rad[i - 1] if i > 0 else 0.0
        warm = i > 0 and abs(dphi) < WARM_START_MAX_STEP_RAD
        loaded_angle(reducer, input_rad[i], torques, law, tol, work, out, i, warm, dphi)
    return work.count


#: columns of :func:`loaded_batch_summary`'s rows (the grid values of engine.loaded.LoadedAnalysis.summary)
SUMMARY_COLUMNS = ("max_lost_motion_arcmin", "min_rigidity_Nm_per_arcmin", "max_hertz_pressure_MPa",
                   "max_contact_force_N", "min_loaded_pins", "is_preloaded", "preload_N", "n_unsolved_angles")
#: the datasheet sweep's level indices (engine.loaded.sweep_fractions: 0, +x, +½, +1, −x, −½, −1)
L_ZERO, L_PX, L_PH, L_P1, L_MX, L_MH, L_M1 = 0, 1, 2, 3, 4, 5, 6


@njit
def sweep_summary(curves, rated_Nm, rad_to_arcmin, row):
    """Fill ``row`` (len(SUMMARY_COLUMNS),) from one reducer's datasheet sweep ``curves`` (m angles, the 7
    levels of engine.loaded.sweep_fractions): the grid maxima and minima over the solved angles (NaN,
    −1 pins, when none), the preload over every angle, the count of unsolved angles."""
    m = curves.rotation.shape[0]
    n_disks, npins = curves.force.shape[2], curves.force.shape[3]
    lm, k_min, p_max, f_max = -math.inf, math.inf, -math.inf, -math.inf
    pins_min, preload, unsolved, n_ok = 1 << 30, 0.0, 0, 0
    for i in range(m):
        for d in range(n_disks):
            for j in range(npins):
                f0 = curves.force[i, L_ZERO, d, j]
                if f0 == f0 and f0 > preload:
                    preload = f0
        ok = True
        for k in range(1, curves.rotation.shape[1]):
            ok = ok and curves.ok[i, k]
        if not ok:
            unsolved += 1
            continue
        n_ok += 1
        rot = curves.rotation[i]
        lm = max(lm, (rot[L_MX] - rot[L_PX]) * rad_to_arcmin)
        kp = 0.5 * rated_Nm / (abs(rot[L_P1] - rot[L_PH]) * rad_to_arcmin)
        km = 0.5 * rated_Nm / (abs(rot[L_M1] - rot[L_MH]) * rad_to_arcmin)
        k_min = min(k_min, 0.5 * (kp + km))
        for k in (L_P1, L_M1):
            count = 0
            for d in range(n_disks):
                for j in range(npins):
                    f = curves.force[i, k, d, j]
                    f_max = max(f_max, f)
                    p_max = max(p_max, curves.p0[i, k, d, j])
                    if f > 0.0:
                        count += 1
            pins_min = min(pins_min, count)
    row[0] = lm if n_ok else math.nan
    row[1] = k_min if n_ok else math.nan
    row[2] = p_max if n_ok else math.nan
    row[3] = f_max if n_ok else math.nan
    row[4] = pins_min if n_ok else -1.0
    row[5] = 1.0 if preload > 0.0 else 0.0
    row[6] = preload
    row[7] = unsolved


@njit
def loaded_batch_summary(batch, first, input_rad, torques, law, tol, rated_Nm, rad_to_arcmin, curves, rows):
    """:func:`sweep_summary` of reducers ``first`` .. ``first + len(rows) − 1`` of ``batch`` (a reducer
    batch, engine.records) into ``rows`` (n, len(SUMMARY_COLUMNS)); ``curves`` the scratch of one
    reducer (m angles, 7 levels), reused. The same kernel per reducer as :func:`loaded_curves`."""
    for r in range(rows.shape[0]):
        loaded_curves(reducer_at(batch, first + r), input_rad, torques, law, tol, curves)
        sweep_summary(curves, rated_Nm, rad_to_arcmin, rows[r])
