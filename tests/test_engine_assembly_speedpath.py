"""The vectorised hole path of the assembly kernels gives the bits of the per-call path it replaces.

``reference_combine`` is the combination as it was (each disk's hole interval by three calls of
:func:`engine.assembly_numba.hole_interval` at the theoretical position and at the disk's lag and lead
ends); the kernels (``assembly_curves``, ``assembly_angle``, the batch and refined kernels through them)
must give the same lag, lead, hole intervals, contact disks and states bit for bit, on random 2- and
3-disk assemblies with output pins: nominal, tight, zero-clearance, interfering and binding ones.
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine.accelerate import njit
from engine.assembly import OutputDesign
from engine.assembly_batch import build_assemblies
from engine.analysis import curves as reducer_curves
from engine.assembly_numba import (BINDING, BINDING_TOL_RAD, FREE, HOLE_INTERFERING, INTERFERING, _eccentric_at,
                                   angle_work, assembly_angle, hole_interval)
from engine.contact_numba import prepare
from engine.records import assembly_batch, one
from tests.assembly_random import DESIGN, MODIFICATION


@njit
def reference_combine(disk_lag, disk_lead, phi1, nc, ea, crank_offset, output_shift, has_output, wx, wy, w_len,
                      w_arg, wr, hx, hy, hr, hole_lo, hole_hi):
    """The combination of one angle with three :func:`hole_interval` calls per disk (the previous kernel)."""
    theta = phi1 / nc
    lo, hi = -math.inf, math.inf
    d_lo, d_hi = 0, 0
    st = FREE
    for d in range(disk_lag.shape[0]):
        hole_lo[d] = math.nan
        hole_hi[d] = math.nan
        a = disk_lag[d]
        b = disk_lead[d]
        if math.isnan(a) or math.isnan(b):
            st = INTERFERING
            continue
        a += output_shift[d]
        b += output_shift[d]
        if has_output:
            phi_d = phi1 + crank_offset[d]
            vx, vy = _eccentric_at(ea[d], phi_d, theta + output_shift[d])
            u_lo, u_hi, ok = hole_interval(wx, wy, w_len, w_arg, wr, hx[d], hy[d], hr[d], vx, vy)
            hole_lo[d], hole_hi[d] = u_lo, u_hi
            if not ok:
                if st == FREE:
                    st = HOLE_INTERFERING
                continue
            vx, vy = _eccentric_at(ea[d], phi_d, theta + a)
            ua, _, ok_a = hole_interval(wx, wy, w_len, w_arg, wr, hx[d], hy[d], hr[d], vx, vy)
            vx, vy = _eccentric_at(ea[d], phi_d, theta + b)
            _, ub, ok_b = hole_interval(wx, wy, w_len, w_arg, wr, hx[d], hy[d], hr[d], vx, vy)
            a += ua if ok_a else u_lo
            b += ub if ok_b else u_hi
        if a > lo:
            lo, d_lo = a, d + 1
        if b < hi:
            hi, d_hi = b, d + 1
    return lo, hi, d_lo, d_hi, st


@njit
def reference_columns(disk_lag, disk_lead, input_rad, nc, ea, crank_offset, output_shift, has_output, wx, wy, wr,
                      hx, hy, hr, hole_lo, hole_hi, lag, lead, disk_at_lag, disk_at_lead, state):
    """The output curves from given disk curves by :func:`reference_combine` (``assembly_curves``' second loop)."""
    w_len, w_arg = np.empty(wx.shape[0]), np.empty(wx.shape[0])
    for k in range(wx.shape[0]):
        w_len[k], w_arg[k] = math.hypot(wx[k], wy[k]), math.atan2(wy[k], wx[k])
    h_lo, h_hi = np.empty(disk_lag.shape[0]), np.empty(disk_lag.shape[0])
    for i in range(input_rad.shape[0]):
        lo, hi, d_lo, d_hi, st = reference_combine(np.ascontiguousarray(disk_lag[:, i]),
                                                   np.ascontiguousarray(disk_lead[:, i]), input_rad[i], nc, ea,
                                                   crank_offset, output_shift, has_output, wx, wy, w_len, w_arg, wr,
                                                   hx, hy, hr, h_lo, h_hi)
        hole_lo[:, i], hole_hi[:, i] = h_lo, h_hi
        if st != FREE:
            lag[i], lead[i] = math.nan, math.nan
            disk_at_lag[i], disk_at_lead[i] = 0, 0
        else:
            lag[i], lead[i] = lo, hi
            disk_at_lag[i], disk_at_lead[i] = d_lo, d_hi
            if lo > hi + BINDING_TOL_RAD:
                st = BINDING
        state[i] = st


def random_output_assemblies(seed, n, disks, clearance_mm, scale, phase_zone_rad=0.004):
    """n assemblies of the thesis design, 8 output pins on 18 mm with ``clearance_mm`` above e, every
    error uniform in class-1-like zones × ``scale`` (larger scales interfere), the eccentric phases in
    ``phase_zone_rad`` (0.1 rad binds)."""
    rng = np.random.default_rng(seed)
    u = lambda tz, shape: rng.uniform(-scale * tz / 2, scale * tz / 2, shape)
    npins, nw = DESIGN.np, 8
    errors = dict(A_Rrp=u(0.005, (n, npins)), A_Rp=u(0.003, (n, npins)), Re=np.abs(u(0.003, (n, npins))),
                  Re_theta=rng.uniform(0, 2 * np.pi, (n, npins)), D_A=u(0.012, (n, disks)), Fp=u(0.016, (n, disks)),
                  A_A=u(0.004, (n, disks)), crank_phase_error_rad=rng.uniform(-phase_zone_rad / 2, phase_zone_rad / 2, (n, disks)),
                  A_Rw=u(0.004, (n, nw)), A_Tw=u(0.004, (n, nw)), A_rw=u(0.004, (n, nw)),
                  A_Rh=u(0.004, (n, disks, nw)), A_Th=u(0.004, (n, disks, nw)), A_rh=u(0.004, (n, disks, nw)))
    output = OutputDesign(nw, 18.0, 3.0, 3.0 + DESIGN.e + clearance_mm)
    return build_assemblies(DESIGN, MODIFICATION, disks, output, errors, n=n)


def zero_error_assembly(disks, clearance_mm):
    """One assembly without error: with zero clearance every pin touches its hole (single-point intervals)."""
    output = OutputDesign(8, 18.0, 3.0, 3.0 + DESIGN.e + clearance_mm)
    return build_assemblies(DESIGN, MODIFICATION, disks, output, {}, n=1)


def curves(g, i, rad, tpdpm=False):
    """(disk arrays, output arrays) of assembly ``i`` by ``assembly_curves``."""
    dc, oc = reducer_curves(one(assembly_batch(g, slice(i, i + 1))), rad, "tpdpm" if tpdpm else "exact")
    return (*dc, oc.hole_lo, oc.hole_hi), tuple(oc[:5])


def assert_same_bits(x, y):
    x, y = np.asarray(x), np.asarray(y)
    assert x.shape == y.shape
    assert np.array_equal(x.view(np.int64) if x.dtype == float else x, y.view(np.int64) if y.dtype == float else y)


def check_assembly(g, i, rad):
    """``assembly_curves`` and ``assembly_angle`` of assembly ``i`` against the reference combination;
    returns the states met."""
    (pin_x, pin_y, pin_r, Rg, rg, eg, ea, teeth, nc, co, osh, has_output, wx, wy, wr, hx, hy, hr) = g.kernel_args(i)
    d, o = curves(g, i, rad)
    m = rad.shape[0]
    ref = (np.empty(m), np.empty(m), np.empty(m, np.int64), np.empty(m, np.int64), np.empty(m, np.int64))
    h_lo, h_hi = np.empty_like(d[5]), np.empty_like(d[6])
    reference_columns(d[0], d[1], rad, nc, ea, co, osh, has_output, wx, wy, wr, hx, hy, hr, h_lo, h_hi, *ref)
    for x, y in zip(o + (d[5], d[6]), ref + (h_lo, h_hi)):
        assert_same_bits(x, y)
    # the single-angle kernel (refined maxima) at a few angles off the grid
    N = g.disks
    reducer = one(assembly_batch(g, slice(i, i + 1)))
    prepare(reducer)
    work = angle_work(pin_x.shape[0], N)
    w_len, w_arg = reducer.output.w_len, reducer.output.w_arg
    for phi1 in rad[::17] + 0.0037:
        lag, lead, st_, _ = assembly_angle(reducer, phi1, False, work)
        a_lag, a_lead, h1, h2 = work.disk_lag, work.disk_lead, work.hole_lo, work.hole_hi
        r1, r2 = np.empty(N), np.empty(N)
        lo, hi, _, _, st_ref = reference_combine(a_lag, a_lead, phi1, nc, ea, co, osh, has_output, wx, wy, w_len, w_arg,
                                                 wr, hx, hy, hr, r1, r2)
        if st_ref == FREE and lo > hi + BINDING_TOL_RAD:
            st_ref = BINDING
        assert st_ == st_ref
        assert_same_bits([h1, h2], [r1, r2])
        if st_ref in (FREE, BINDING):
            assert_same_bits([lag, lead], [lo, hi])
    return set(np.unique(o[4]).tolist())


GRID = np.deg2rad(np.arange(0.0, 361.0, 2.0))
#: (clearance mm, error scale, eccentric phase zone rad): nominal, tight, zero clearance, interfering
#: holes, interfering pin ring, binding
CASES = [(0.01, 1.0, 0.004), (0.003, 1.0, 0.004), (0.0, 1.0, 0.004), (0.0005, 3.0, 0.004), (0.01, 6.0, 0.004),
         (0.003, 1.0, 0.1)]


@pytest.mark.parametrize("disks", [2, 3])
@pytest.mark.parametrize("clearance_mm,scale,phase", CASES)
def test_kernels_match_the_per_call_hole_path(disks, clearance_mm, scale, phase):
    g = random_output_assemblies(1000 * disks + int(1e4 * clearance_mm) + int(scale), 6, disks, clearance_mm, scale,
                                 phase)
    seen = set()
    for i in range(g.n):
        seen |= check_assembly(g, i, GRID)
    assert seen  # some angles were evaluated


def test_random_batches_meet_every_state():
    """The cases above do reach interference, hole interference and binding (so the bits are checked there)."""
    seen = set()
    for disks, (clearance_mm, scale, phase) in ((2, CASES[3]), (3, CASES[4]), (2, CASES[2]), (3, CASES[5])):
        g = random_output_assemblies(1000 * disks + int(1e4 * clearance_mm) + int(scale), 6, disks, clearance_mm, scale,
                                     phase)
        for i in range(g.n):
            seen |= check_assembly(g, i, GRID)
    assert {FREE, INTERFERING, HOLE_INTERFERING, BINDING} <= seen


@pytest.mark.parametrize("disks", [2, 3])
def test_zero_clearance_without_error_matches(disks):
    """Every pin tangent to its hole: the tolerance pass and single-point intervals, bit for bit."""
    check_assembly(zero_error_assembly(disks, 0.0), 0, GRID)


@given(st.integers(0, 2**32 - 1), st.sampled_from([2, 3]), st.sampled_from([0.0, 0.0002, 0.002, 0.01]),
       st.sampled_from([0.5, 1.0, 2.0, 4.0]))
@settings(max_examples=25, deadline=None)
def test_kernels_match_on_random_assemblies(seed, disks, clearance_mm, scale):
    g = random_output_assemblies(seed, 1, disks, clearance_mm, scale)
    check_assembly(g, 0, GRID)
