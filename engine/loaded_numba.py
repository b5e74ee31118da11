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
from .assembly_numba import BINDING, FREE, HOLE_INTERFERING, assembly_angle, hole_interval, new_angle_work
from .contact_numba import clearance, disk_profile, prepare, profile_curvature
from .exact_numba import LARGE_OFFSET_MM
from .profile_numba import nominal_contact_parameter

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
#: scratch of one angle: the feet per disk per pin, forces, p0, half-widths at the last evaluation,
#: the kinematic solver's work, each pin's last evaluated disk coordinate and clearance (the skip
#: bound of :func:`disk_torque`) and the count of clearance evaluations
LoadedWork = namedtuple("LoadedWork", ["feet", "force", "p0", "half_width", "angle", "x_ref", "g_ref", "count"])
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


@njit
def johnson_force(law, w, R, R1, R2):
    """Force (N) and stiffness dF/dw (N/mm) of a line contact at approach ``w`` (mm, > 0).

    Johnson eq. 4.45: w = P·[c1·(2 ln(4R1/a) − 1) + c2·(2 ln(4R2/a) − 1)], a² = 4PR/(πE*), P = F/L;
    with q = ln P it is w = e^q·(B − s·q), s = c1 + c2, solved by Newton on q.
    """
    c1, c2, es = law.c_pin, law.c_disk, law.e_star_MPa
    s = c1 + c2
    B = c1 * (2.0 * math.log(4.0 * R1) - 1.0) + c2 * (2.0 * math.log(4.0 * R2) - 1.0) - s * math.log(
        4.0 * R / (math.pi * es))
    lw = math.log(w)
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
    return P * L, L / max(dw_dP, 1e-300)


@njit
def contact_force(law, w, R, R1, R2):
    """(F N, dF/dw N/mm) of the contact law at approach ``w`` mm; (0, 0) for w ≤ 0."""
    if w <= 0.0:
        return 0.0, 0.0
    if law.kind == PALMGREN:
        L = law.face_width_mm
        F = (w * L ** 0.8 / PALMGREN_C) ** (1.0 / 0.9)
        return F, F / (0.9 * w)
    return johnson_force(law, w, R, R1, R2)


@njit
def hertz(law, F, R):
    """Hertz line contact of force F (N) on the relative radius R (mm): (p0 MPa, half-width mm)."""
    if F <= 0.0:
        return 0.0, 0.0
    P = F / law.face_width_mm
    return math.sqrt(P * law.e_star_MPa / (math.pi * R)), math.sqrt(4.0 * P * R / (math.pi * law.e_star_MPa))


@njit
def disk_torque(reducer, d, phi1, x, law, work, record):
    """Torque τ_d (N·mm) of disk ``d`` at its own coordinate x (rad) and dτ_d/dx; with ``record`` each
    pin's force, p0 and half-width go into ``work`` (row d)."""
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
            if record:
                work.force[d, j], work.p0[d, j], work.half_width[d, j] = 0.0, 0.0, 0.0
            continue
        work.count[0] += 1
        g, phi, _, dg = clearance(prof, ring.x[j], ring.y[j], r, ocx, ocy, out0 + x, feet[j])
        feet[j] = phi
        work.x_ref[d, j], work.g_ref[d, j] = x, g
        F, k, p0, a = 0.0, 0.0, 0.0, 0.0
        if g < 0.0:
            kappa = profile_curvature(prof, phi)
            inv_R = 1.0 / r + kappa
            R = 1.0 / inv_R if inv_R > 0.0 else cap
            R2 = min(1.0 / abs(kappa), cap) if kappa != 0.0 else cap
            F, k = contact_force(law, -g, R, min(r, cap), R2)
            if record:
                p0, a = hertz(law, F, R)
            tau += F * dg
            dtau -= k * dg * dg
        if record:
            work.force[d, j], work.p0[d, j], work.half_width[d, j] = F, p0, a
    return tau, dtau


@njit
def _disk_at(reducer, d, phi1, y, upper):
    """Disk ``d``'s own coordinate when the output is at y (rad): the ideal output's y − shift, or with
    output pins the solution of y = x + shift + u(x) (u = u− of the hole interval, u+ with ``upper``);
    NaN when its holes cannot hold the pins."""
    disks, output = reducer.disks, reducer.output
    shift = disks.output_shift[d]
    if not output.has_output:
        return y - shift
    phi_d = phi1 + disks.crank_offset[d]
    theta = phi1 / reducer.ring.nc
    xo = y
    for _ in range(8):
        a = phi_d + theta + xo
        vx, vy = disks.ea[d] * math.cos(a), disks.ea[d] * math.sin(a)
        lo, hi, ok = hole_interval(output.wx, output.wy, output.w_len, output.w_arg, output.wr, output.hx[d],
                                   output.hy[d], output.hr[d], vx, vy)
        if not ok:
            return math.nan
        xn = y - (hi if upper else lo)
        if abs(xn - xo) < 1e-16:
            xo = xn
            break
        xo = xn
    return xo - shift


@njit
def output_torque(reducer, phi1, y, law, work, record):
    """Σ_d of each disk's transmitted torque (N·mm) at output rotation y (rad), and its y-derivative
    (each disk's dτ_d/dx; du/dx neglected: a tangent, not the residual). NaN when a disk's holes
    cannot hold their pins."""
    total, dtotal = 0.0, 0.0
    has_output = reducer.output.has_output
    for d in range(reducer.disks.Rg.shape[0]):
        x_lo = _disk_at(reducer, d, phi1, y, False)  # x⁻: the disk pushed to its lag side of the holes
        if math.isnan(x_lo):
            return math.nan, math.nan
        t, dt = disk_torque(reducer, d, phi1, x_lo, law, work, record)
        if not has_output:
            total += t
            dtotal += dt
            continue
        if t > 0.0:
            total += t
            dtotal += dt
            continue
        x_hi = _disk_at(reducer, d, phi1, y, True)
        if math.isnan(x_hi):
            return math.nan, math.nan
        t, dt = disk_torque(reducer, d, phi1, x_hi, law, work, record)
        if t < 0.0:
            total += t
            dtotal += dt
        elif record:  # floating in its holes: no load
            for j in range(work.force.shape[1]):
                work.force[d, j], work.p0[d, j], work.half_width[d, j] = 0.0, 0.0, 0.0
    return total, dtotal


@njit
def solve_rotation(reducer, phi1, T, y0, law, tol, work, t0, dt0, known):
    """The output rotation y (rad) with Σ τ_d(y) = T (N·mm) to |residual| ≤ tol·|T| (≥ ABS_TOL_NMM), from ``y0``: a bracket grown from y0 by
    doubling steps, then Newton steps kept inside it (bisection otherwise); with ``known`` the torque
    ``t0`` and tangent ``dt0`` at y0 are given. Returns (y, residual N·mm, tangent at y, ok); ``work`` holds each pin's force, p0 and half-width at y."""
    tol = max(tol * abs(T), ABS_TOL_NMM)  # relative to T; absolute at T = 0 (preload)
    if not known:  # else ``t0, dt0``: τ and its tangent at y0 (a previous level's solution, or 0 at a contact)
        t0, dt0 = output_torque(reducer, phi1, y0, law, work, False)
    if math.isnan(t0):
        return math.nan, math.nan, 0.0, False
    up = t0 > T  # τ decreases with y: the root lies above y0
    if dt0 < 0.0:
        h = abs(t0 - T) / -dt0
    else:  # no contact stiffness at y0 (a contact just closing): a probe, and τ ~ h^1.1 beyond it
        tp, _ = output_torque(reducer, phi1, y0 + PROBE_RAD if up else y0 - PROBE_RAD, law, work, False)
        dtp = abs(tp - t0)
        h = PROBE_RAD * (abs(T - t0) / dtp) ** (1.0 / 1.1) if dtp > 0.0 else FIRST_STEP_RAD
    h = min(max(h, FIRST_STEP_RAD), MAX_ROTATION_RAD)
    a, ta = y0, t0
    b, tb = y0, t0
    found = False
    while h <= 2.0 * MAX_ROTATION_RAD:
        b = y0 + h if up else y0 - h
        tb, _ = output_torque(reducer, phi1, b, law, work, False)
        if math.isnan(tb):
            return math.nan, math.nan, 0.0, False
        if (tb <= T) if up else (tb >= T):
            found = True
            break
        a, ta = b, tb
        h *= 2.0
    if not found:
        return math.nan, math.nan, 0.0, False
    lo, hi = (a, b) if up else (b, a)  # τ(lo) > T ≥ τ(hi)
    y = b
    t, dt = tb, 0.0
    y = lo + (hi - lo) * (ta - T) / (ta - tb) if ta != tb else 0.5 * (lo + hi)
    for _ in range(200):
        t, dt = output_torque(reducer, phi1, y, law, work, False)
        if math.isnan(t):
            return math.nan, math.nan, 0.0, False
        if abs(t - T) <= tol:
            break
        if t > T:
            lo = y
        else:
            hi = y
        if hi - lo < ROTATION_TOL_RAD:
            break
        yn = y - (t - T) / dt if dt < 0.0 else math.nan
        if not (lo < yn < hi):
            yn = 0.5 * (lo + hi)
        y = yn
    t, dt = output_torque(reducer, phi1, y, law, work, True)
    return y, t - T, dt, True


@njit
def loaded_angle(reducer, phi1, torques, law, tol, work, out, i):
    """Every torque level at one input angle φ1 into row ``i`` of ``out`` (:data:`LoadedCurves`).

    ``reducer`` prepared; ``torques`` (L,) N·mm, any order, 0 allowed. Levels of one sign start from
    the last solved level of that sign, the first from the kinematic lag (T > 0) or lead (T < 0) when
    the reducer is free there, else from the T = 0 equilibrium (preload, binding).
    """
    n_disks, npins = reducer.disks.Rg.shape[0], reducer.ring.x.shape[0]
    for d in range(n_disks):
        phi_d = phi1 + reducer.disks.crank_offset[d]
        for j in range(npins):
            work.feet[d, j] = nominal_contact_parameter(reducer.ring.x[j], reducer.ring.y[j], phi_d, reducer.ring.nc)
            work.g_ref[d, j] = -math.inf
    lag, lead, st, _ = assembly_angle(reducer, phi1, False, work.angle)
    out.lag[i], out.lead[i], out.state[i] = lag, lead, st
    free = st == FREE
    y_pos, y_neg = lag, lead
    # τ and its tangent at each side's start: 0 at a free reducer's contact (Johnson: no stiffness yet)
    t_pos, dt_pos, t_neg, dt_neg = 0.0, 0.0, 0.0, 0.0
    known_pos, known_neg = free, free
    if not free:
        y_mid = 0.0
        if st == BINDING:
            y_mid = 0.5 * (lag + lead)
        if st == HOLE_INTERFERING:
            y_mid = math.nan
        y_pos, y_neg = y_mid, y_mid
        if y_mid == y_mid:
            y0, r0, d0, ok0 = solve_rotation(reducer, phi1, 0.0, y_mid, law, tol, work, 0.0, 0.0, False)
            if ok0:
                y_pos, y_neg = y0, y0
                t_pos, dt_pos, t_neg, dt_neg = r0, d0, r0, d0
                known_pos, known_neg = True, True
    for k in range(torques.shape[0]):
        T = torques[k]
        fields_nan = False
        if T == 0.0 and free:
            out.rotation[i, k], out.residual[i, k], out.ok[i, k] = math.nan, 0.0, True
            for d in range(n_disks):
                for j in range(npins):
                    out.force[i, k, d, j], out.p0[i, k, d, j], out.half_width[i, k, d, j] = 0.0, 0.0, 0.0
            continue
        start = y_pos if T >= 0.0 else y_neg
        if start != start:
            fields_nan = True
            y, res, ok = math.nan, math.nan, False
        else:
            if T >= 0.0:
                y, res, dt, ok = solve_rotation(reducer, phi1, T, start, law, tol, work, t_pos, dt_pos, known_pos)
            else:
                y, res, dt, ok = solve_rotation(reducer, phi1, T, start, law, tol, work, t_neg, dt_neg, known_neg)
            fields_nan = not ok
        out.rotation[i, k], out.residual[i, k], out.ok[i, k] = y, res, ok
        if ok:
            if T > 0.0:
                y_pos, t_pos, dt_pos, known_pos = y, T + res, dt, True
            elif T < 0.0:
                y_neg, t_neg, dt_neg, known_neg = y, T + res, dt, True
        for d in range(n_disks):
            for j in range(npins):
                if fields_nan:
                    out.force[i, k, d, j], out.p0[i, k, d, j], out.half_width[i, k, d, j] = math.nan, math.nan, math.nan
                else:
                    out.force[i, k, d, j] = work.force[d, j]
                    out.p0[i, k, d, j] = work.p0[d, j]
                    out.half_width[i, k, d, j] = work.half_width[d, j]


@njit
def new_loaded_work(disks, npins):
    return LoadedWork(np.empty((disks, npins)), np.zeros((disks, npins)), np.zeros((disks, npins)),
                      np.zeros((disks, npins)), new_angle_work(npins, disks), np.zeros((disks, npins)),
                      np.full((disks, npins), -math.inf), np.zeros(1, np.int64))


@njit
def loaded_curves(reducer, input_rad, torques, law, tol, out):
    """:func:`loaded_angle` at every input angle (rad) of one reducer (prepared here); returns the
    number of pin clearances evaluated."""
    prepare(reducer)
    work = new_loaded_work(reducer.disks.Rg.shape[0], reducer.ring.x.shape[0])
    for i in range(input_rad.shape[0]):
        loaded_angle(reducer, input_rad[i], torques, law, tol, work, out, i)
    return work.count[0]
