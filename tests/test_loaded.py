"""The loaded analysis (engine/loaded.py, engine/loaded_numba.py, docs/loaded.md).

Against an independent implementation of the same model (tests/loaded_naive.py: numpy + brentq, never
the kernels): rotations within 0.001″, forces and p0 within 1e-4 relative, the same loaded pins, for a
free, a preloaded and a binding reducer and both contact laws; the properties of the issue; the case
file's ``loaded`` block; ``cyclo analyze --json``.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from engine.assembly import assembly_from_errors
from engine.casefile import CaseFileError, parse_case
from engine.geometry import Design, Modification, geometry_from_errors
from engine.loaded import RAD_TO_ARCMIN, LoadedSpec, analyze_loaded, loaded_spec, solve_levels
from engine.records import RAD_TO_ARCSEC, assembly_batch, one, single_disk_batch
from tests.loaded_naive import Disk, Model, model_of_geometry

DESIGN = Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1)
SPEC = loaded_spec({"rated_torque_Nm": 50, "face_width_mm": 10})


def _single(mod, **errors):
    g = geometry_from_errors(DESIGN, Modification(*mod), **errors)
    return g, one(single_disk_batch(g, slice(0, 1)))


def _compare(red, model, deg, levels, spec=SPEC):
    c = solve_levels(red, np.deg2rad([deg]), levels, spec, 30.0)
    for k, T in enumerate(levels):
        assert c.ok[0, k]
        y = model.rotation(np.deg2rad(deg), T * 1000.0)
        assert abs(c.rotation[0, k] - y) * RAD_TO_ARCSEC < 1e-3
        F, p0 = model.forces(np.deg2rad(deg), y)
        Fk, pk = c.force[0, k], c.p0[0, k]
        assert np.max(np.abs(Fk - F)) <= 1e-4 * F.max()
        assert np.max(np.abs(pk - p0)) <= 1e-4 * p0.max()
        big = np.abs(F - 0.0) > 1e-6 * F.max()  # ties at the threshold aside
        assert np.array_equal((Fk > 0) & big, (F > 0) & big)
        assert abs(c.residual[0, k]) <= 1e-6 * abs(T * 1000.0) + 1e-9 * 50000.0  # T = 0: 1e-9 of T_r
    return c


def test_loaded__matches_the_independent_model_free_reducer_with_pin_errors():
    rng = np.random.default_rng(3)
    g, red = _single((0.01, 0.03), A_Rrp=rng.uniform(-3e-3, 3e-3, 11), A_Rp=rng.uniform(-3e-3, 3e-3, 11))
    c = _compare(red, model_of_geometry(g, cap=30.0), 7.3, [1.5, 50.0, -25.0])
    assert c.state[0] == 0  # free: θ(0) is the free play, not a point


def test_loaded__matches_the_independent_model_preloaded():
    g, red = _single((0.0, -0.002))
    c = _compare(red, model_of_geometry(g, cap=30.0), 11.0, [0.0, 1.5, -50.0])
    assert c.force[0, 0].max() > 0  # preload at T = 0


def test_loaded__matches_the_independent_model_palmgren():
    spec = loaded_spec({"rated_torque_Nm": 50, "face_width_mm": 10, "contact_law": "palmgren"})
    g, red = _single((0.0, 0.005))
    _compare(red, model_of_geometry(g, cap=30.0, law="palmgren"), 3.0, [25.0], spec)


def test_loaded__matches_the_independent_model_binding_disks():
    a = assembly_from_errors(DESIGN, Modification(0.0, 0.001), disks=2,
                             disk_errors=[{}, {"crank_phase_error_rad": 0.01}])
    red = one(assembly_batch(a, slice(0, 1)))
    disks = [Disk(a.profile_Rg_mm[0, d], a.profile_rg_mm[0, d], a.profile_eg_mm[0, d], 10, a.crank_eccentricity_mm[0, d],
                  a.crank_offset_rad[0, d], a.output_shift_rad[0, d]) for d in range(2)]
    model = Model(a.pin_x_mm[0], a.pin_y_mm[0], a.pin_radius_mm[0], disks, 10.0, cap=30.0)
    c = _compare(red, model, 5.0, [0.0, 50.0])
    assert c.state[0] == 3  # binding: the disks preload each other at T = 0
    assert c.force[0, 0, 0].max() > 0 and c.force[0, 0, 1].max() > 0


@settings(max_examples=25, deadline=None)
@given(deg=st.floats(0.0, 36.0), dRrp=st.floats(-0.002, 0.03),
       torques=st.lists(st.floats(-60.0, 60.0), min_size=2, max_size=6))
def test_loaded__rotation_is_monotone_in_torque_and_balances_it(deg, dRrp, torques):
    _, red = _single((0.0, dRrp))
    T = np.sort(np.array([t for t in torques if abs(t) > 1e-3] + [0.5, -0.5]))
    c = solve_levels(red, np.deg2rad([deg]), T, SPEC, 30.0)
    assert c.ok.all()
    assert np.all(np.diff(c.rotation[0]) <= 1e-10)  # equal torques: equal to 2e-5″ (the balance's tolerance)
    assert np.all(np.abs(c.residual[0]) <= 1e-6 * np.abs(T * 1000.0))


@settings(max_examples=10, deadline=None)
@given(deg=st.floats(0.0, 36.0), dRrp=st.floats(0.001, 0.03))
def test_loaded__lost_motion_decreases_to_the_backlash_as_the_test_torque_vanishes(deg, dRrp):
    _, red = _single((0.0, dRrp))
    x = np.array([1e-7, 1e-4, 1e-3, 0.01, 0.03, 0.1, 0.3])
    T = 50.0 * np.concatenate([x, -x])
    c = solve_levels(red, np.deg2rad([deg]), T, SPEC, 30.0)
    lm = (c.rotation[0, x.size:] - c.rotation[0, :x.size]) * RAD_TO_ARCSEC
    backlash = (c.lead[0] - c.lag[0]) * RAD_TO_ARCSEC
    assert np.all(np.diff(lm) >= 0)
    assert 0 <= lm[0] - backlash < 1e-3


def test_loaded__two_identical_disks_carry_half_the_torque_each():
    design = Design(nc=11, Rp=30.0, Rrp=3.0, e=1.1)  # np = 12, a multiple of N = 2
    mod = Modification(0.0, 0.01)
    g = geometry_from_errors(design, mod)
    one_disk = one(single_disk_batch(g, slice(0, 1)))
    two = one(assembly_batch(assembly_from_errors(design, mod, disks=2), slice(0, 1)))
    T = np.array([2.0, 30.0, -30.0])
    for deg in (0.0, 13.0):
        c1 = solve_levels(one_disk, np.deg2rad([deg]), T / 2, SPEC, 30.0)
        c2 = solve_levels(two, np.deg2rad([deg]), T, SPEC, 30.0)
        assert np.allclose(c1.rotation, c2.rotation, rtol=0, atol=1e-3 / RAD_TO_ARCSEC)


def test_loaded__a_nominal_disk_is_mirror_symmetric():
    _, red = _single((0.01, 0.03))
    T = np.array([1.5, 50.0])
    for deg in (5.0, 13.7):
        a = solve_levels(red, np.deg2rad([deg]), T, SPEC, 30.0)
        b = solve_levels(red, np.deg2rad([-deg]), -T, SPEC, 30.0)
        assert np.allclose(a.rotation, -b.rotation, rtol=0, atol=1e-3 / RAD_TO_ARCSEC)


@settings(max_examples=10, deadline=None)
@given(deg=st.floats(0.0, 36.0), scale=st.floats(1.0, 3.0))
def test_loaded__stiffer_or_wider_contacts_never_add_lost_motion(deg, scale):
    _, red = _single((0.0, 0.01))
    base = analyze_loaded(red, [deg], SPEC, 30.0, refine=False)
    for spec in (loaded_spec({"rated_torque_Nm": 50, "face_width_mm": 10 * scale}),
                 loaded_spec({"rated_torque_Nm": 50, "face_width_mm": 10, "pin": {"E_MPa": 206000 * scale},
                              "disk": {"E_MPa": 206000 * scale}})):
        other = analyze_loaded(red, [deg], spec, 30.0, refine=False)
        assert other.lost_motion_arcmin[0] <= base.lost_motion_arcmin[0] + 1e-9


def test_loaded__zero_clearance_load_distribution_is_the_classic_one():
    """About half the pins carry load; F_max within a few % of 4T/(K1·zc·rp); arms r_c′·sin φ_i."""
    _, red = _single((0.0, 0.0))
    c = solve_levels(red, np.deg2rad([0.0]), [50.0], SPEC, 30.0)
    F = c.force[0, 0, 0]
    K1 = 1.1 * 11 / 30.0
    classic = 4 * 50000.0 / (K1 * 10 * 30.0)
    assert 4 <= (F > 0).sum() <= 6
    assert abs(F.max() / classic - 1) < 0.05


def test_loaded__summary_of_a_sweep():
    _, red = _single((0.01, 0.03))
    a = analyze_loaded(red, np.arange(0.0, 37.0, 2.0), SPEC, 30.0)
    s = a.summary()
    assert s["max_lost_motion_arcmin"] >= s["grid_max_lost_motion_arcmin"] > s["min_lost_motion_arcmin"] > 0
    assert s["min_rigidity_Nm_per_arcmin"] > 0 and s["max_hertz_pressure_MPa"] > 0
    assert not s["is_preloaded"] and s["preload_N"] == 0.0 and s["n_unsolved_angles"] == 0
    assert s["max_torque_residual_rel"] <= 1e-6
    assert np.all(a.lost_motion_arcmin * 60 > (a.curves.lead - a.curves.lag) * RAD_TO_ARCSEC)


CASE = {"design": {"nc": 10, "Rp": 30.0, "Rrp": 3.0, "e": 1.1}, "modification": {"dRp": 0.01, "dRrp": 0.03},
        "input": {"start_deg": 0, "stop_deg": 6, "step_deg": 3}}


@pytest.mark.parametrize("block, field", [
    ({"face_width_mm": 10}, "loaded.rated_torque_Nm"),
    ({"rated_torque_Nm": 50}, "loaded.face_width_mm"),
    ({"rated_torque_Nm": 0, "face_width_mm": 10}, "loaded.rated_torque_Nm"),
    ({"rated_torque_Nm": 50, "face_width_mm": -1}, "loaded.face_width_mm"),
    ({"rated_torque_Nm": 50, "face_width_mm": 10, "test_torque_fraction": 0.5}, "loaded.test_torque_fraction"),
    ({"rated_torque_Nm": 50, "face_width_mm": 10, "test_torque_fraction": 0}, "loaded.test_torque_fraction"),
    ({"rated_torque_Nm": 50, "face_width_mm": 10, "pin": {"E_MPa": 0}}, "loaded.pin.E_MPa"),
    ({"rated_torque_Nm": 50, "face_width_mm": 10, "disk": {"nu": 0.5}}, "loaded.disk.nu"),
    ({"rated_torque_Nm": 50, "face_width_mm": 10, "disk": {"nu": 0}}, "loaded.disk.nu"),
    ({"rated_torque_Nm": 50, "face_width_mm": 10, "disk": {"G": 1}}, "loaded.disk.G"),
    ({"rated_torque_Nm": 50, "face_width_mm": 10, "contact_law": "hertz"}, "loaded.contact_law"),
    ({"rated_torque_Nm": "50", "face_width_mm": 10}, "loaded.rated_torque_Nm"),
    ({"rated_torque_Nm": 50, "face_width_mm": 10, "friction": 0.1}, "loaded.friction"),
    ({"rated_torque_Nm": 50, "face_width_mm": 10, "allowable_hertz_MPa": -5}, "loaded.allowable_hertz_MPa"),
    ([1, 2], "loaded"),
])
def test_case_loaded_block__refuses_bad_values_naming_the_field(block, field):
    with pytest.raises(CaseFileError) as exc:
        parse_case({**CASE, "loaded": block}, "bad.json")
    assert exc.value.field == field
    assert str(exc.value).startswith(f"bad.json: {field}: ")


def test_case_loaded_block__defaults():
    c = parse_case({**CASE, "loaded": {"rated_torque_Nm": 50, "face_width_mm": 10}}, "ok.json")
    assert c.loaded == LoadedSpec(rated_torque_Nm=50.0, face_width_mm=10.0)
    assert parse_case(CASE, "ok.json").loaded is None


def test_analyze_json__has_the_loaded_object(tmp_path):
    from typer.testing import CliRunner

    from pipelines.cli import app

    path = tmp_path / "c.json"
    path.write_text(json.dumps({**CASE, "loaded": {"rated_torque_Nm": 50, "face_width_mm": 10}}))
    plain = tmp_path / "p.json"
    plain.write_text(json.dumps(CASE))
    r = CliRunner().invoke(app, ["analyze", "--case", str(path), "--json"])
    assert r.exit_code == 0, r.output
    rec = json.loads(r.stdout)
    loaded = rec.pop("loaded")
    assert set(loaded) == {"settings", "per_angle", "summary", "hysteresis"}
    per = loaded["per_angle"]
    assert per["input_deg"] == [0.0, 3.0, 6.0]
    assert len(per["pin_forces_N"]) == 3 and len(per["pin_forces_N"][0]) == 1 and len(per["pin_forces_N"][0][0]) == 11
    for key in ("lost_motion_arcmin", "rigidity_Nm_per_arcmin", "max_contact_force_N", "max_hertz_pressure_MPa",
                "n_loaded_pins"):
        assert len(per[key]) == 3
    for key in ("max_lost_motion_arcmin", "min_rigidity_Nm_per_arcmin", "max_hertz_pressure_MPa",
                "max_contact_force_N", "min_loaded_pins", "loaded_te_p2p_arcsec", "is_preloaded", "preload_N"):
        assert key in loaded["summary"]
    h = loaded["hysteresis"]
    assert len(h["torque_Nm"]) == len(h["rotation_arcsec"]) and h["torque_Nm"][0] == -50.0
    assert np.all(np.diff(h["rotation_arcsec"]) <= 0)
    # the rest of the record is today's
    r0 = CliRunner().invoke(app, ["analyze", "--case", str(plain), "--json"])
    base = json.loads(r0.stdout)
    assert {k: v for k, v in rec.items() if k != "case"} == {k: v for k, v in base.items() if k != "case"}


def test_analyze__bad_loaded_block_exits_2_with_one_line(tmp_path):
    from typer.testing import CliRunner

    from pipelines.cli import app

    path = tmp_path / "bad.json"
    path.write_text(json.dumps({**CASE, "loaded": {"rated_torque_Nm": 50, "face_width_mm": 0}}))
    r = CliRunner().invoke(app, ["analyze", "--case", str(path)])
    assert r.exit_code == 2
    assert r.output.strip().splitlines() == [f"error: {path}: loaded.face_width_mm: must be > 0, got 0"]


def test_loaded__a_trace_of_the_parametric_profile_gives_the_parametric_result():
    """The traced profile through the same kernel (its own spline curvature in the Hertz contact)."""
    from engine.measured_profile import measured_profile, synthetic_trace
    from engine.records import traces_of

    mod = Modification(0.0, 0.01)
    g = geometry_from_errors(DESIGN, mod)
    traces, rows = traces_of([measured_profile(synthetic_trace(DESIGN, mod, points_per_tooth=200), DESIGN, mod)], 10)
    traced = one(single_disk_batch(g, slice(0, 1), rows[0], traces))
    parametric = one(single_disk_batch(g, slice(0, 1)))
    deg = [0.0, 7.0, 19.0]
    a = analyze_loaded(traced, deg, SPEC, 30.0, refine=False)
    b = analyze_loaded(parametric, deg, SPEC, 30.0, refine=False)
    assert np.allclose(a.lost_motion_arcmin, b.lost_motion_arcmin, rtol=0, atol=0.05 / 60)
    assert np.allclose(a.rigidity_Nm_per_arcmin, b.rigidity_Nm_per_arcmin, rtol=1e-3)
    assert np.allclose(a.max_hertz_pressure_MPa, b.max_hertz_pressure_MPa, rtol=1e-3)
    assert np.array_equal(a.n_loaded_pins(), b.n_loaded_pins())


def test_loaded__output_pins_lost_motion_tends_to_the_kinematic_backlash():
    """Two disks in the output-pin holes: at a vanishing test torque LM is the kinematic backlash."""
    from pathlib import Path

    from engine.casefile import load_case

    c = load_case(Path(__file__).resolve().parents[1] / "data/examples/loaded/two_disk_output_pins_loaded.json")
    red = c.reducer()
    deg = np.array([0.0, 101.0, 226.0])
    small = solve_levels(red, np.deg2rad(deg), [5e-6, -5e-6], c.loaded, 30.0)
    kin = c.analyze(deg)
    lm = (small.rotation[:, 1] - small.rotation[:, 0]) * RAD_TO_ARCSEC
    assert np.all(lm >= kin.backlash_arcsec - 1e-6)
    assert np.all(lm - kin.backlash_arcsec < 1e-3)
    full = analyze_loaded(red, deg, c.loaded, 30.0, refine=False)
    assert np.all(full.lost_motion_arcmin * 60 > kin.backlash_arcsec)
    assert full.is_solved_at.all()


_json_values = st.recursive(st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=True)
                            | st.text(max_size=5), lambda kids: st.lists(kids, max_size=3)
                            | st.dictionaries(st.sampled_from(["E_MPa", "nu", "x"]), kids, max_size=3), max_leaves=6)


@settings(max_examples=300, deadline=None)
@given(block=st.dictionaries(st.sampled_from(["rated_torque_Nm", "face_width_mm", "test_torque_fraction",
                                              "contact_law", "pin", "disk", "allowable_hertz_MPa", "other"]),
                             _json_values, max_size=6))
def test_loaded_spec__any_block_is_a_spec_or_one_error_naming_a_loaded_field(block):
    from engine.loaded import LoadedSpecError

    try:
        spec = loaded_spec(block)
    except LoadedSpecError as exc:
        assert exc.field.startswith("loaded")
        return
    assert spec.rated_torque_Nm > 0 and spec.face_width_mm > 0 and 0 < spec.test_torque_fraction < 0.5
    assert 0 < spec.pin.nu < 0.5 and spec.disk.E_MPa > 0
