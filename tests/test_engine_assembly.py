"""Assemblies of N phased disks with an ideal or output-pin output: properties and the naive twin."""
import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import naive
from engine.analysis import analyze, input_grid_deg
from engine.assembly import OutputDesign, analyze_assembly, assembly_from_errors
from engine.geometry import Design, GeometryError, Modification, geometry_from_errors

ARCSEC = 180 / np.pi * 3600
GRID = input_grid_deg(0.0, 360.0, 7.5)
SETTINGS = settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
THESIS = Design(10, 30.0, 3.0, 1.1)


@st.composite
def designs(draw, nc=st.integers(6, 20)):
    nc = draw(nc)
    Rp = draw(st.floats(20.0, 60.0))
    d = Design(nc, Rp, draw(st.floats(0.06, 0.1)) * Rp, draw(st.floats(0.025, 0.04)) * Rp)
    try:
        geometry_from_errors(d, Modification(0.0, 0.0)).validate()
    except GeometryError:
        assume(False)
    return d


def modifications(draw):
    dRp = draw(st.floats(-0.01, 0.02))
    return Modification(dRp, dRp + draw(st.floats(0.004, 0.03)))


def pin_errors(draw, np_):
    pin = lambda tz: np.array(draw(st.lists(st.floats(-tz / 2, tz / 2), min_size=np_, max_size=np_)))
    return dict(A_Rrp=pin(0.0025), A_Rp=pin(0.0015), Re=np.abs(pin(0.0015)),
                Re_theta=np.array(draw(st.lists(st.floats(0, 2 * np.pi), min_size=np_, max_size=np_))))


def disk_errors(draw, disks, eccentricity=True):
    return [dict(D_A=draw(st.floats(-0.006, 0.006)), Fp=draw(st.floats(-0.008, 0.008)),
                 A_A=draw(st.floats(-0.002, 0.002)) if eccentricity else 0.0,
                 crank_phase_error_rad=draw(st.floats(-0.002, 0.002))) for _ in range(disks)]


def output_mechanism(draw, design, disks, clearance=None, errors=True):
    nw = draw(st.integers(3, 10))  # 12 holes at Rw = 0.45·Rp overlap each other (OutputDesign.check refuses them)
    Rw = draw(st.floats(0.45, 0.6)) * design.Rp
    rw = draw(st.floats(0.04, 0.08)) * design.Rp
    c = draw(st.floats(0.002, 0.03)) if clearance is None else clearance
    out = OutputDesign(nw, Rw, rw, rw + design.e + c)
    if not errors:
        return out, None
    v = lambda: draw(st.lists(st.floats(-0.002, 0.002), min_size=nw, max_size=nw))
    return out, dict(A_Rw=v(), A_Tw=v(), A_rw=v(), A_Rh=[v() for _ in range(disks)],
                     A_Th=[v() for _ in range(disks)], A_rh=[v() for _ in range(disks)])


def build(design, mod, disks, de, output=None, oe=None, **pins):
    try:
        return assembly_from_errors(design, mod, disks=disks, disk_errors=de, output=output, output_errors=oe,
                                    **pins).validate()
    except GeometryError:
        assume(False)


def test_one_disk_ideal_output_is_the_single_disk_kernel_bit_for_bit():
    errors = dict(A_Rrp=np.linspace(-0.002, 0.002, 11), Re=np.full(11, 0.001), Re_theta=np.linspace(0, 6, 11))
    g = geometry_from_errors(THESIS, Modification(0.01, 0.03), D_A=0.003, Fp=-0.004, A_A=0.001, **errors)
    a = assembly_from_errors(THESIS, Modification(0.01, 0.03), disk_errors=[dict(D_A=0.003, Fp=-0.004, A_A=0.001)],
                             **errors)
    grid = input_grid_deg(0.0, 360.0, 1.0)
    for solver in ("exact", "tpdpm"):
        one, asm = analyze(g, grid, solver), analyze_assembly(a, grid, solver)
        for field in ("lag_arcsec", "lead_arcsec", "contact_pin_lag", "contact_pin_lead", "clearance_mm"):
            assert np.array_equal(getattr(one, field), getattr(asm, field), equal_nan=True), (solver, field)
        assert one.max_ke_arcsec == asm.max_ke_arcsec and one.max_backlash_arcsec == asm.max_backlash_arcsec


@pytest.mark.parametrize("disks, grid_max, fine_max", [(1, 777.44, 777.45), (2, 756.90, 756.90), (3, 753.05, 753.06)])
def test_design_section_8_example(disks, grid_max, fine_max):
    """DESIGN.md §8: nominal thesis design, dRp = 0, dRrp = 0.02: max backlash by number of disks
    (1° grid 0–360°, and 0.01° for the continuous maximum); min backlash 750.07″ whatever N."""
    a = assembly_from_errors(THESIS, Modification(0.0, 0.02), disks=disks)
    coarse = analyze_assembly(a, input_grid_deg(0.0, 360.0, 1.0))
    fine = analyze_assembly(a, input_grid_deg(0.0, 360.0, 0.01))
    assert round(coarse.max_backlash_arcsec, 2) == grid_max
    assert round(fine.max_backlash_arcsec, 2) == fine_max
    assert round(float(np.nanmin(fine.backlash_arcsec)), 2) == 750.07


@SETTINGS
@given(st.data(), st.sampled_from([2, 3, 4]))
def test_identical_disks_with_no_error_equal_one_disk(data, disks):
    """With np a multiple of N, disk d's eccentric 2π(d−1)/N is a whole number of mesh periods 2π/np
    ahead: N identical error-free disks on an ideal output give one disk's curves."""
    nc = data.draw(st.sampled_from([k * disks - 1 for k in range(3, 8) if k * disks - 1 >= 6]))
    design = data.draw(designs(st.just(nc)))
    mod = modifications(data.draw)
    one = analyze(geometry_from_errors(design, mod), GRID)
    many = analyze_assembly(build(design, mod, disks, None), GRID)
    assert np.allclose(one.lag_arcsec, many.lag_arcsec, atol=1e-6, rtol=0)
    assert np.allclose(one.lead_arcsec, many.lead_arcsec, atol=1e-6, rtol=0)
    assert not many.is_binding


@SETTINGS
@given(st.data(), st.sampled_from([2, 3]))
def test_ideal_output_is_the_tightest_disk(data, disks):
    """Every angle: output lag = max of the disks' (shifted) lags, lead = min; backlash ≤ each disk's."""
    design = data.draw(designs())
    mod = modifications(data.draw)
    a = build(design, mod, disks, disk_errors(data.draw, disks), **pin_errors(data.draw, design.np))
    r = analyze_assembly(a, GRID)
    shift = a.output_shift_rad[0][:, None] * ARCSEC
    free = ~np.isnan(r.lag_arcsec)
    assert np.allclose(r.lag_arcsec[free], (r.disk_lag_arcsec + shift).max(axis=0)[free], atol=1e-9, rtol=0)
    assert np.allclose(r.lead_arcsec[free], (r.disk_lead_arcsec + shift).min(axis=0)[free], atol=1e-9, rtol=0)
    disk_bl = r.disk_lead_arcsec - r.disk_lag_arcsec
    assert (r.backlash_arcsec[free] <= disk_bl[:, free].min(axis=0) + 1e-9).all()


def permuted(a, order):
    """The same assembly with its disks listed in ``order`` (errors, phases and holes move together)."""
    per_disk = ("profile_Rg_mm", "profile_rg_mm", "profile_eg_mm", "crank_eccentricity_mm", "tooth_angle_rad",
                "crank_offset_rad", "output_shift_rad", "hole_x_mm", "hole_y_mm", "hole_radius_mm")
    return dataclasses.replace(a, **{f: np.ascontiguousarray(getattr(a, f)[:, order]) for f in per_disk
                                     if getattr(a, f) is not None})


@SETTINGS
@given(st.data(), st.sampled_from([2, 3]))
def test_swapping_disks_gives_the_same_output(data, disks):
    design = data.draw(designs())
    out, oe = output_mechanism(data.draw, design, disks)
    a = build(design, modifications(data.draw), disks, disk_errors(data.draw, disks), out, oe,
              **pin_errors(data.draw, design.np))
    order = np.array(data.draw(st.permutations(range(disks))))
    r, s = analyze_assembly(a, GRID), analyze_assembly(permuted(a, order), GRID)
    assert np.array_equal(r.lag_arcsec, s.lag_arcsec, equal_nan=True)
    assert np.array_equal(r.lead_arcsec, s.lead_arcsec, equal_nan=True)
    assert np.array_equal(r.state, s.state)
    moved = r.contact_disk_lag > 0
    assert (order[s.contact_disk_lag[moved] - 1] + 1 == r.contact_disk_lag[moved]).all()


@SETTINGS
@given(st.data(), st.sampled_from([1, 2, 3]), st.floats(1e-4, 0.02))
def test_widening_a_hole_never_reduces_backlash(data, disks, widen_mm):
    design = data.draw(designs())
    out, oe = output_mechanism(data.draw, design, disks)
    args = (design, modifications(data.draw), disks, disk_errors(data.draw, disks))
    pins = pin_errors(data.draw, design.np)
    a = build(*args, out, oe, **pins)
    d, m = data.draw(st.integers(0, disks - 1)), data.draw(st.integers(0, out.nw - 1))
    wider = a.hole_radius_mm.copy()
    wider[0, d, m] += widen_mm
    b = dataclasses.replace(a, hole_radius_mm=wider)
    r, s = analyze_assembly(a, GRID), analyze_assembly(b, GRID)
    assert (s.state[r.state == 0] == 0).all()  # a free angle stays free
    both = (r.state == 0) & (s.state == 0)
    assume(both.any())
    assert (s.backlash_arcsec[both] >= r.backlash_arcsec[both] - 1e-9).all()
    assert (s.lag_arcsec[both] <= r.lag_arcsec[both] + 1e-9).all() and (s.lead_arcsec[both] >= r.lead_arcsec[both] - 1e-9).all()


@SETTINGS
@given(st.data(), st.sampled_from([1, 2, 3]))
def test_output_pins_with_zero_clearance_and_no_error_are_the_ideal_output(data, disks):
    """rh − rw = e, no output or eccentricity error: every pin touches its hole and turns with the disk."""
    design = data.draw(designs())
    mod = modifications(data.draw)
    de = disk_errors(data.draw, disks, eccentricity=False)
    pins = pin_errors(data.draw, design.np)
    out, _ = output_mechanism(data.draw, design, disks, clearance=0.0, errors=False)
    ideal = analyze_assembly(build(design, mod, disks, de, **pins), GRID)
    mech = analyze_assembly(build(design, mod, disks, de, out, **pins), GRID)
    assert np.array_equal(ideal.state, mech.state)
    assert np.allclose(ideal.lag_arcsec, mech.lag_arcsec, atol=1e-3, rtol=0, equal_nan=True)
    assert np.allclose(ideal.lead_arcsec, mech.lead_arcsec, atol=1e-3, rtol=0, equal_nan=True)
    play = mech.hole_play_arcsec[~np.isnan(mech.hole_play_arcsec)]
    assert (play < 1e-3).all()


@given(st.data(), st.sampled_from([2, 3]), st.floats(0.0, 360.0))
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
def test_kernels_match_naive_twin_with_output_pins(data, disks, phi1_deg):
    """Exact and TPDPM against tests/naive.py (dense-polygon disks, fixed-frame scan of the holes over
    the disk's interval) on random 2- and 3-disk reducers with an output-pin mechanism."""
    design = data.draw(designs())
    out, oe = output_mechanism(data.draw, design, disks)
    a = build(design, modifications(data.draw), disks, disk_errors(data.draw, disks), out, oe,
              **pin_errors(data.draw, design.np))
    phi1 = np.deg2rad(phi1_deg)
    for d in range(disks):
        clear = naive.pin_clearances(a.disk(d), phi1 + a.crank_offset_rad[0, d])
        assume(clear.min() > 1e-5)  # away from the interference boundary
    lag, lead = naive.assembly_lag_lead(a, phi1)
    assume(np.isfinite(lag) and lead - lag > 1e-7)  # free, not binding nor at its edge
    exact, tpdpm = analyze_assembly(a, [phi1_deg], "exact"), analyze_assembly(a, [phi1_deg], "tpdpm")
    assert abs(exact.lag_arcsec[0] - lag * ARCSEC) < 0.01 and abs(exact.lead_arcsec[0] - lead * ARCSEC) < 0.01
    assert abs(tpdpm.lag_arcsec[0] - lag * ARCSEC) < 0.15 and abs(tpdpm.lead_arcsec[0] - lead * ARCSEC) < 0.15


def test_binding_is_its_own_failure_mode_with_the_overlap():
    """Two disks whose eccentric phases disagree by more than their backlash bind: the output has no
    free position; the overlap is the disks' lag minus lead in arcsec."""
    a = assembly_from_errors(THESIS, Modification(0.0, 0.02), disks=2,
                             disk_errors=[{}, {"crank_phase_error_rad": 0.06}])
    r = analyze_assembly(a, GRID)
    assert r.is_binding and not r.interference
    assert np.isnan(r.lag_arcsec[r.is_binding_at]).all()
    shift = a.output_shift_rad[0][:, None] * ARCSEC
    expected = ((r.disk_lag_arcsec + shift).max(axis=0) - (r.disk_lead_arcsec + shift).min(axis=0))[r.is_binding_at]
    assert np.allclose(r.binding_overlap_arcsec[r.is_binding_at], expected) and (expected > 0).all()
    assert r.max_binding_overlap_arcsec == pytest.approx(expected.max())


def test_a_hole_too_small_for_its_pin_is_hole_interference():
    out = OutputDesign(8, 18.0, 3.0, 4.11)
    ok = assembly_from_errors(THESIS, Modification(0.01, 0.03), disks=2, output=out)
    tight = assembly_from_errors(THESIS, Modification(0.01, 0.03), disks=2, output=out,
                                 output_errors={"A_Rh": [[0.02] + [0.0] * 7, [0.0] * 8]})
    assert not analyze_assembly(ok, GRID).interference
    r = analyze_assembly(tight, GRID)
    assert r.interference and r.n_hole_interfering_angles == r.n_interfering_angles > 0


NOJIT_SCRIPT = """
import json, numba
from engine.assembly import analyze_assembly
from engine.casefile import load_case
assert numba.config.DISABLE_JIT
a = load_case({path!r}).assembly
print(json.dumps({{s: [x if x == x else None for x in analyze_assembly(a, [0.0, 30.0, 200.0], s).lag_arcsec.tolist()
                   + analyze_assembly(a, [0.0, 30.0, 200.0], s).lead_arcsec.tolist()] for s in ("exact", "tpdpm")}}))
"""


def test_assembly_kernels_run_as_plain_python():
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "data" / "examples" / "cases" / "two_disk_output_pins.json"
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-c", NOJIT_SCRIPT.format(path=str(path))], env=env, capture_output=True,
                         text=True, check=True)
    plain = json.loads(out.stdout)
    from engine.casefile import load_case

    a = load_case(path).assembly
    for solver in ("exact", "tpdpm"):
        r = analyze_assembly(a, [0.0, 30.0, 200.0], solver)
        np.testing.assert_allclose(plain[solver], r.lag_arcsec.tolist() + r.lead_arcsec.tolist(), atol=1e-9)


@given(st.integers(1, 12), st.floats(10.0, 30.0), st.floats(0.5, 2.0), st.sampled_from([0.0, 0.005, 0.05]),
       st.floats(0.0, 2 * np.pi), st.integers(0, 2**32 - 1))
@settings(max_examples=200, deadline=None)
def test_fast_hole_interval_is_the_arc_intersection(nw, Rw, e, clearance, angle, seed):
    """The tangent-compared fast path and the plain arc intersection give one interval (to rounding)."""
    from engine.assembly_numba import hole_interval, hole_interval_arcs

    rng = np.random.default_rng(seed)
    chi = 2 * np.pi * np.arange(1, nw + 1) / nw
    wx, wy = Rw * np.cos(chi) + rng.normal(0, 0.003, nw), Rw * np.sin(chi) + rng.normal(0, 0.003, nw)
    hx, hy = Rw * np.cos(chi) + rng.normal(0, 0.003, nw), Rw * np.sin(chi) + rng.normal(0, 0.003, nw)
    wr, hr = 3 + rng.normal(0, 0.002, nw), 3 + e + clearance + rng.normal(0, 0.002, nw)
    ea = e + rng.normal(0, 0.002)
    args = (np.hypot(wx, wy), np.arctan2(wy, wx), wr, hx, hy, hr, ea * np.cos(angle), ea * np.sin(angle))
    fast, plain = hole_interval(wx, wy, *args), hole_interval_arcs(*args)
    assert fast[2] == plain[2]
    if fast[2]:
        assert abs(fast[0] - plain[0]) < 1e-13 and abs(fast[1] - plain[1]) < 1e-13
