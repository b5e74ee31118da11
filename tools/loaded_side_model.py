"""Experiment (issue 20, speed): each side's torque levels solved on a per-pin model of the exact clearance,
each level certified by ONE exact evaluation. Not used by cyclo; a measurement kept so that it can be re-run.

Per input angle of a free reducer with the ideal output (other states and output pins: the engine's path):
the kinematic solve's clearances, arms and feet at rest give each pin a quadratic Taylor model (the second
derivative from the disk's curvature, as engine/loaded_numba.disk_torque); the side's largest level solved
on it predicts a point B; one exact clearance per candidate pin at B gives a quintic Hermite model of c(x)
(value, dc/dδ, d²c/dδ² at rest and at B) and a cubic Hermite of the foot φ(x) (its rate from the foot
condition), so Johnson's radii follow the foot; each level is solved on the model (the solver's power-law
steps), then evaluated exactly once: accepted when |residual| ≤ tol·|T|, else the engine's
``solve_rotation`` continues from there.

Measured (docs/loaded.md, "Speed"): the model is within ~1e-13 mm of the exact clearance over the loaded
range (``diag``), one exact evaluation certifies 95 % of the levels at tol 1e-8 and about half at the
engine's 1e-10 (near the primitive's own precision, FOOT_TOL; with the foot interpolated linearly instead,
Johnson's radii were off and almost none certified), the clearances per solve drop from 12.4 to 7.9 and the
exact torque evaluations per solve from 3.56 to 1.05 — and the CPU time does not drop (61.8 → 67.2 ms for the
nominal 361-angle sweep, 7.65 → 7.11 ms per class 1 set 1 reducer at 37 angles): the per-pin contact law and
curvature, evaluated ~6 times per level on the model, cost what the clearances saved.

Run: ``.venv/bin/python tools/loaded_side_model.py [tol]`` (old and new in one run, CPU time).
"""
import math
from collections import namedtuple
import numpy as np
from engine.accelerate import njit
from engine.loaded_numba import (contact_force, output_torque, solve_rotation, _step, _kinematic, new_loaded_work,
                                 sweep_summary, PROBE_RAD, FIRST_STEP_RAD, MAX_ROTATION_RAD, SKIP_MARGIN_MM,
                                 ABS_TOL_NMM, LoadedCurves)
from engine.loaded_numba import loaded_angle as old_loaded_angle
from engine.assembly_numba import FREE
from engine.records import PARAMETRIC
from engine.profile_numba import tooth_of, pin_in_disk_frame, trochoid
from engine.contact_numba import clearance, disk_profile, prepare, profile_curvature, reducer_at
from engine.exact_numba import LARGE_OFFSET_MM, WARM_START_MAX_STEP_RAD

SideModel = namedtuple("SideModel", ["coef", "foot_a", "foot_rate", "cand", "log_p", "count", "foot_c"])


def new_side_model(disks, npins):
    return SideModel(np.zeros((disks, npins, 6)), np.zeros((disks, npins)), np.zeros((disks, npins)),
                     np.zeros((disks, npins), np.bool_), np.full((disks, npins), math.nan), np.zeros(8, np.int64), np.zeros((disks, npins, 2)))

new_side_model = njit(new_side_model)


@njit
def _second_derivative(prof, radius, g, dg, r, phi):
    kappa = profile_curvature(prof, phi)
    t2 = max(radius * radius - dg * dg, 0.0)
    return t2 * kappa / (1.0 + kappa * (g + r)) - math.sqrt(t2)


@njit
def model_torque(reducer, law, m, y):
    """Σ_d Σ_i F(−p_i(x_d))·p_i'(x_d) and its derivative on the pins' polynomial models (x_d = y − shift_d)."""
    ring, disks = reducer.ring, reducer.disks
    cap = law.log_radius_cap_mm
    tau, dtau = 0.0, 0.0
    m.count[0] += 1
    for d in range(disks.Rg.shape[0]):
        prof = disk_profile(reducer, d)
        t = y - disks.output_shift[d]
        for j in range(ring.x.shape[0]):
            if not m.cand[d, j]:
                continue
            c = m.coef[d, j]
            g = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))))
            if g >= 0.0:
                continue
            dg = c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5])))
            ddg = 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5]))
            r = ring.r[j]
            fc = m.foot_c[d, j]
            kappa = profile_curvature(prof, m.foot_a[d, j] + t * (m.foot_rate[d, j] + t * (fc[0] + t * fc[1])))
            inv_R = 1.0 / r + kappa
            R = 1.0 / inv_R if inv_R > 0.0 else cap
            R2 = min(1.0 / abs(kappa), cap) if kappa != 0.0 else cap
            F, k, q = contact_force(law, -g, R, min(r, cap), R2, m.log_p[d, j])
            m.log_p[d, j] = q
            tau += F * dg
            dtau += F * ddg - k * dg * dg
    return tau, dtau


@njit
def model_solve(reducer, law, m, T, y0, y_zero, rel_tol, t0, dt0, known):
    """y with model τ(y) = T: the bracketed power-law / Newton steps of solve_rotation on the model (NaN: none)."""
    tol = max(rel_tol * abs(T), 1e-13)
    if not known:
        t0, dt0 = model_torque(reducer, law, m, y0)
        if abs(t0 - T) <= tol:
            return y0
    lo, hi = -math.inf, math.inf
    if t0 > T:
        lo = y0
    else:
        hi = y0
    y = _step(y0, t0, dt0, T, y_zero, lo, hi)
    if not (lo < y < hi):
        y = y0 + PROBE_RAD if t0 > T else y0 - PROBE_RAD
    for _ in range(200):
        t, dt = model_torque(reducer, law, m, y)
        if abs(t - T) <= tol:
            return y
        if t > T:
            lo = y
        else:
            hi = y
        if hi - lo < 1e-17:
            return y
        yn = _step(y, t, dt, T, y_zero, lo, hi)
        if not (lo < yn < hi):
            if lo > -math.inf and hi < math.inf:
                yn = 0.5 * (lo + hi)
            else:
                span = max(2.0 * abs(y - y0), FIRST_STEP_RAD)
                if span > 2.0 * MAX_ROTATION_RAD:
                    return math.nan
                yn = y0 + span if t > T else y0 - span
        y = yn
    return y


@njit
def _quad_min(c0, c1, c2, x0, x1):
    """min of c0 + c1 t + c2 t² over t between x0 and x1."""
    lo, hi = min(x0, x1), max(x0, x1)
    v = min(c0 + c1 * x0 + c2 * x0 * x0, c0 + c1 * x1 + c2 * x1 * x1)
    if c2 > 0.0:
        tv = -c1 / (2.0 * c2)
        if lo < tv < hi:
            v = min(v, c0 + c1 * tv + c2 * tv * tv)
    return v


@njit
def _taylor(reducer, phi1, x_end, work, m):
    """Each pin's quadratic Taylor model at rest (x_d = 0: the kinematic solve's clearances, arms, feet);
    candidates: pins whose model comes within TAYLOR_MARGIN_MM of contact on [x_end, 0]."""
    ring, disks = reducer.ring, reducer.disks
    nc = ring.nc
    any_c = False
    for d in range(disks.Rg.shape[0]):
        prof = disk_profile(reducer, d)
        phi_d = phi1 + disks.crank_offset[d]
        ocx, ocy = disks.ea[d] * math.cos(phi_d), disks.ea[d] * math.sin(phi_d)
        xe = x_end - disks.output_shift[d]
        for j in range(ring.x.shape[0]):
            m.cand[d, j] = False
            g0, dg0 = work.g0[d, j], work.dg0[d, j]
            radius = math.hypot(ring.x[j] - ocx, ring.y[j] - ocy)
            ddg0 = _second_derivative(prof, radius, g0, dg0, ring.r[j], work.phi0[d, j])
            if _quad_min(g0, dg0, 0.5 * ddg0, 0.0, xe) > 5e-3:
                continue
            c = m.coef[d, j]
            c[0], c[1], c[2], c[3], c[4], c[5] = g0, dg0, 0.5 * ddg0, 0.0, 0.0, 0.0
            m.foot_a[d, j], m.foot_rate[d, j] = work.phi0[d, j], -nc
            m.foot_c[d, j, 0], m.foot_c[d, j, 1] = 0.0, 0.0
            m.log_p[d, j] = math.nan
            m.cand[d, j] = True
            any_c = True
    return any_c


@njit
def _foot_rate(prof, px, py, ocx, ocy, angle, phi):
    """dφ/dδ of a pin's foot on the pin-centre trochoid (the implicit function of (c − T)·T′ = 0); NaN traced."""
    if prof.kind != PARAMETRIC:
        return math.nan
    k = tooth_of(phi, prof.nc)
    cx, cy = pin_in_disk_frame(px, py, ocx, ocy, angle - prof.teeth[k])
    tx, ty, dx, dy, ddx, ddy = trochoid(phi, prof.Rg, prof.eg, prof.nc)
    f_phi = -(dx * dx + dy * dy) + (cx - tx) * ddx + (cy - ty) * ddy
    f_x = -cy * dx + cx * dy
    return -f_x / f_phi


@njit
def _hermite(reducer, phi1, y_b, work, m):
    """Each candidate pin's quintic Hermite model of its exact clearance between rest (x = 0) and x_b = y_b − shift_d
    (value, dc/dδ, d²c/dδ² at both ends: one exact clearance per pin at x_b); pins the bound proves free at
    x_b are dropped. The evaluations seed the loaded work's feet and skip bound."""
    ring, disks = reducer.ring, reducer.disks
    for d in range(disks.Rg.shape[0]):
        prof = disk_profile(reducer, d)
        phi_d = phi1 + disks.crank_offset[d]
        ea = disks.ea[d]
        ocx, ocy, out0 = ea * math.cos(phi_d), ea * math.sin(phi_d), phi_d / ring.nc
        h = y_b - disks.output_shift[d]
        kappa_max = prof.kappa
        for j in range(ring.x.shape[0]):
            if not m.cand[d, j]:
                continue
            c = m.coef[d, j]
            if h == 0.0 or _quad_min(c[0], c[1], c[2], 0.0, 1.2 * h) > 1e-3:
                m.cand[d, j] = False
                continue
            radius = math.hypot(ring.x[j] - ocx, ring.y[j] - ocy)
            work.count[0] += 1
            m.count[1] += 1
            r = ring.r[j]
            gb, phib, _, dgb = clearance(prof, ring.x[j], ring.y[j], r, ocx, ocy, out0 + h, work.phi0[d, j] - ring.nc * h)
            ddgb = _second_derivative(prof, radius, gb, dgb, r, phib)
            work.feet[d, j], work.x_ref[d, j], work.g_ref[d, j] = phib, h, gb
            fa, f1a, f2a = c[0], c[1], 2.0 * c[2]
            R0 = gb - (fa + f1a * h + 0.5 * f2a * h * h)
            R1 = (dgb - (f1a + f2a * h)) * h
            R2 = (ddgb - f2a) * h * h
            w = 0.5 * (R2 - 6.0 * R1 + 12.0 * R0)
            v = R1 - 3.0 * R0 - 2.0 * w
            u = R0 - v - w
            c[3], c[4], c[5] = u / h ** 3, v / h ** 4, w / h ** 5
            # the foot: cubic Hermite of φ(x) from its rates at both ends (parametric), else the chord
            pa = work.phi0[d, j]
            ra = _foot_rate(prof, ring.x[j], ring.y[j], ocx, ocy, out0, pa)
            rb = _foot_rate(prof, ring.x[j], ring.y[j], ocx, ocy, out0 + h, phib)
            chord = (phib - pa) / h
            if ra == ra and rb == rb:
                m.foot_rate[d, j] = ra
                m.foot_c[d, j, 0] = (3.0 * chord - 2.0 * ra - rb) / h
                m.foot_c[d, j, 1] = (ra + rb - 2.0 * chord) / (h * h)
            else:
                m.foot_rate[d, j] = chord
                m.foot_c[d, j, 0], m.foot_c[d, j, 1] = 0.0, 0.0


@njit
def _record(out, i, k, y, res, ok, work, n_disks, npins):
    out.rotation[i, k], out.residual[i, k], out.ok[i, k] = y, res, ok
    for d in range(n_disks):
        for j in range(npins):
            if ok:
                out.force[i, k, d, j] = work.force[d, j]
                out.p0[i, k, d, j] = work.p0[d, j]
                out.half_width[i, k, d, j] = work.half_width[d, j]
            else:
                out.force[i, k, d, j], out.p0[i, k, d, j], out.half_width[i, k, d, j] = math.nan, math.nan, math.nan


@njit
def fast_side(reducer, phi1, torques, positive, y_zero, law, tol, work, m, out, i):
    n_disks, npins = reducer.disks.Rg.shape[0], reducer.ring.x.shape[0]
    L = torques.shape[0]
    t_max = 0.0
    for k in range(L):
        T = torques[k]
        if T != 0.0 and (T > 0.0) == positive:
            t_max = max(t_max, abs(T))
    if t_max == 0.0:
        return True
    sign = 1.0 if positive else -1.0
    if not _taylor(reducer, phi1, y_zero - sign * 0.005, work, m):
        return False
    y_b = model_solve(reducer, law, m, sign * t_max, y_zero, y_zero, 1e-4, 0.0, 0.0, True)
    if y_b != y_b:
        return False
    _hermite(reducer, phi1, y_b, work, m)
    done = np.zeros(L, np.bool_)
    y_start, t_start, dt_start = y_zero, 0.0, 0.0
    lead_side = not positive
    for _ in range(L):
        kb, tb = -1, math.inf
        for k in range(L):
            T = torques[k]
            if not done[k] and T != 0.0 and (T > 0.0) == positive and abs(T) < tb:
                kb, tb = k, abs(T)
        if kb < 0:
            break
        done[kb] = True
        T = torques[kb]
        y = model_solve(reducer, law, m, T, y_start, y_zero, 1e-11, t_start, dt_start, True)
        if y != y:
            y = y_start
        t, dt = output_torque(reducer, phi1, y, law, work, lead_side)
        ok = not math.isnan(t)
        res = t - T
        if ok:
            rel = abs(res) / abs(T)
            if rel < 1e-10:
                m.count[4] += 1
            elif rel < 1e-8:
                m.count[5] += 1
            elif rel < 1e-6:
                m.count[6] += 1
            else:
                m.count[7] += 1
        if ok and abs(res) > max(tol * abs(T), ABS_TOL_NMM):
            m.count[2] += 1
            y, res, dt, ok = solve_rotation(reducer, phi1, T, y, t, dt, True, y_zero, math.nan, law, tol, work)
        _record(out, i, kb, y, res, ok, work, n_disks, npins)
        if ok:
            y_start, t_start, dt_start = y, T + res, dt
    return True


@njit
def loaded_angle2(reducer, phi1, torques, law, tol, work, m, out, i, warm, dphi):
    n_disks, npins = reducer.disks.Rg.shape[0], reducer.ring.x.shape[0]
    if not reducer.output.has_output:
        lag, lead, st = _kinematic(reducer, phi1, work, warm, dphi)
        if st == FREE:
            out.lag[i], out.lead[i], out.state[i] = lag, lead, st
            for k in range(torques.shape[0]):
                if torques[k] == 0.0:
                    out.rotation[i, k], out.residual[i, k], out.ok[i, k] = math.nan, 0.0, True
                    for d in range(n_disks):
                        for j in range(npins):
                            out.force[i, k, d, j], out.p0[i, k, d, j], out.half_width[i, k, d, j] = 0.0, 0.0, 0.0
            if fast_side(reducer, phi1, torques, True, lag, law, tol, work, m, out, i) and \
                    fast_side(reducer, phi1, torques, False, lead, law, tol, work, m, out, i):
                return
            m.count[3] += 1
            old_loaded_angle(reducer, phi1, torques, law, tol, work, out, i, False, 0.0)
            return
    old_loaded_angle(reducer, phi1, torques, law, tol, work, out, i, warm, dphi)


@njit
def loaded_curves2(reducer, input_rad, torques, law, tol, out, m):
    prepare(reducer)
    work = new_loaded_work(reducer.disks.Rg.shape[0], reducer.ring.x.shape[0], torques.shape[0])
    for i in range(input_rad.shape[0]):
        dphi = input_rad[i] - input_rad[i - 1] if i > 0 else 0.0
        warm = i > 0 and abs(dphi) < WARM_START_MAX_STEP_RAD
        loaded_angle2(reducer, input_rad[i], torques, law, tol, work, m, out, i, warm, dphi)
    return work.count


@njit
def loaded_batch_summary2(batch, first, input_rad, torques, law, tol, rated_Nm, rad_to_arcmin, curves, rows, m):
    for r in range(rows.shape[0]):
        loaded_curves2(reducer_at(batch, first + r), input_rad, torques, law, tol, curves, m)
        sweep_summary(curves, rated_Nm, rad_to_arcmin, rows[r])


@njit
def diag(reducer, phi1, torques, law, tol, positive, xs, res):
    prepare(reducer)
    n_disks, npins = reducer.disks.Rg.shape[0], reducer.ring.x.shape[0]
    work = new_loaded_work(n_disks, npins, torques.shape[0])
    m = new_side_model(n_disks, npins)
    lag, lead, st = _kinematic(reducer, phi1, work, False, 0.0)
    yz = lag if positive else lead
    _taylor(reducer, phi1, yz - (1 if positive else -1) * 0.005, work, m)
    tm = torques[3] if positive else torques[6]
    y_b = model_solve(reducer, law, m, tm, yz, yz, 1e-4, 0.0, 0.0, True)
    taylor_coef = m.coef.copy()
    _hermite(reducer, phi1, y_b, work, m)
    ring = reducer.ring
    prof = disk_profile(reducer, 0)
    ocx, ocy = reducer.disks.ea[0] * math.cos(phi1), reducer.disks.ea[0] * math.sin(phi1)
    for j in range(npins):
        for q in range(xs.shape[0]):
            t = xs[q] * y_b
            c = m.coef[0, j]
            gm = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))))
            c = taylor_coef[0, j]
            gt = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))))
            g, phi, _, dg = clearance(prof, ring.x[j], ring.y[j], ring.r[j], ocx, ocy, phi1 / ring.nc + t, work.phi0[0, j] - ring.nc * t)
            res[j, q, 0], res[j, q, 1], res[j, q, 2], res[j, q, 3] = g, gm, gt, m.cand[0, j]
    return lag, lead, y_b


def main():
    import sys, time
    from pathlib import Path
    from engine.casefile import load_case
    from engine.loaded import loaded_spec, loaded_summaries, solve_levels, sweep_fractions, contact_law, TORQUE_TOL, RAD_TO_ARCMIN
    from engine.loaded_numba import SUMMARY_COLUMNS
    from engine.records import single_disk_batch, RAD_TO_ARCSEC
    import engine.loaded as EL
    if len(sys.argv) > 2:
        EL.TORQUE_TOL = float(sys.argv[2])
    TOL = float(sys.argv[1]) if len(sys.argv) > 1 else TORQUE_TOL

    def curves(m, L, N, n):
        return LoadedCurves(np.empty((m, L)), np.empty((m, L)), np.empty((m, L, N, n)), np.empty((m, L, N, n)),
                            np.empty((m, L, N, n)), np.empty(m), np.empty(m), np.empty(m, np.int64), np.zeros((m, L), np.bool_))

    def new_levels(red, rad, lv_Nm, spec, Rp):
        T = np.asarray(lv_Nm, float) * 1000.0
        N, n = red.disks.Rg.shape[0], red.ring.x.shape[0]
        out = curves(rad.size, T.size, N, n)
        m = new_side_model(N, n)
        cnt = loaded_curves2(red, rad, T, contact_law(spec, Rp), TOL, out, m)
        return out, cnt, m.count

    CASES = Path(__file__).resolve().parents[1] / "data/examples/loaded"
    grid = np.arange(0.0, 361.0); rad = np.deg2rad(grid)
    for name in ("nominal_loaded", "appendix1_set1_loaded"):
        c = load_case(CASES / f"{name}.json"); red = c.reducer()
        lv = sweep_fractions(c.loaded.test_torque_fraction) * c.loaded.rated_torque_Nm
        a = solve_levels(red, rad, lv, c.loaded, c.design.Rp)
        b, cnt, mc = new_levels(red, rad, lv, c.loaded, c.design.Rp)
        to, tn = 1e9, 1e9
        for _ in range(2):
            t = time.process_time(); solve_levels(red, rad, lv, c.loaded, c.design.Rp); to = min(to, time.process_time() - t)
            t = time.process_time(); new_levels(red, rad, lv, c.loaded, c.design.Rp); tn = min(tn, time.process_time() - t)
        nsolve = grid.size * (lv.size - 1)
        dr = np.nanmax(np.abs(a.rotation - b.rotation)) * RAD_TO_ARCSEC
        fm = np.nanmax(np.abs(a.force - b.force)) / np.nanmax(np.abs(a.force))
        pm = np.nanmax(np.abs(a.p0 - b.p0)) / np.nanmax(np.abs(a.p0))
        rr = np.nanmax(np.abs(b.residual[:, 1:]) / np.abs(lv[1:] * 1000))
        print(f"{name}: old {to*1e3:.1f} new {tn*1e3:.1f} CPU ms ratio {to/tn:.2f}; clear/solve {cnt[0]/nsolve:.1f} evals/solve {cnt[1]/nsolve:.2f}; model evals {mc[0]}, hermite pins {mc[1]}, fallback solves {mc[2]}, fallback angles {mc[3]}; certify <1e-10,<1e-8,<1e-6,more {mc[4:]}; max|drot| {dr:.2e}\" force {fm:.1e} p0 {pm:.1e} maxres {rr:.1e} ok {b.ok.all()} {np.array_equal(a.ok, b.ok)}")

    from pipelines.settings.config import load_config
    from pipelines.model.sampling import sample_geometry
    cfg = load_config(Path(__file__).resolve().parents[1] / "data/examples/thesis-class1-set1.toml")
    design = cfg.design.engine()
    NR = 200
    g = sample_geometry(design, cfg.modification.engine(), cfg.tolerances.engine(), 2016, 0, NR)
    batch = single_disk_batch(g)
    spec = loaded_spec({"rated_torque_Nm": 50, "face_width_mm": 10})
    deg = np.arange(0.0, 361.0, 10.0); rad = np.deg2rad(deg)
    T = sweep_fractions(spec.test_torque_fraction) * spec.rated_torque_Nm * 1000.0
    law = contact_law(spec, design.Rp)
    cv = curves(rad.size, 7, 1, 11)
    rows = np.empty((NR, len(SUMMARY_COLUMNS)))
    m = new_side_model(1, 11)
    loaded_batch_summary2(batch, 0, rad, T, law, TOL, 50.0, RAD_TO_ARCMIN, cv, rows[:1], m)
    loaded_summaries(batch, deg, spec, design.Rp, 0, 1)
    for rep in range(1):
        t = time.process_time(); old = loaded_summaries(batch, deg, spec, design.Rp); to = (time.process_time() - t) / NR
        m = new_side_model(1, 11)
        t = time.process_time(); loaded_batch_summary2(batch, 0, rad, T, law, TOL, 50.0, RAD_TO_ARCMIN, cv, rows, m); tn = (time.process_time() - t) / NR
        print(f"MC 37 angles: old {to*1e3:.2f} new {tn*1e3:.2f} CPU ms/reducer ratio {to/tn:.2f}; model {m.count[0]/NR:.0f} hermite pins {m.count[1]/NR:.0f} fallback solves {m.count[2]} angles {m.count[3]}")
    for c, k in enumerate(SUMMARY_COLUMNS):
        o = old[k].astype(float); n = rows[:, c]
        print(k, np.nanmax(np.abs(o - n)), np.nanmax(np.abs(o - n) / np.maximum(np.abs(o), 1e-300)))


if __name__ == '__main__':
    main()
