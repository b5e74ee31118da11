"""Kernels on measured profiles: synthetic traces of parametric profiles give the parametric results."""
import json

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from engine import Design, Modification, analyze, geometry_from_errors, input_grid_deg
from engine.casefile import CaseFileError, parse_case
from engine.measured_profile import ProfileError, measured_profile, synthetic_trace
from pipelines.cli import app

DESIGNS = {10: Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1), 14: Design(nc=14, Rp=40.0, Rrp=3.0, e=1.0)}
#: tolerances of the measured kernels against the parametric ones at 400 points per tooth, arcsec
EXACT_TOL_ARCSEC = 0.05
TPDPM_TOL_ARCSEC = 1.0


def _case(design, modification, teeth, A_A=0.0, step_deg=15.0):
    return {
        "design": {"nc": design.nc, "Rp": design.Rp, "Rrp": design.Rrp, "e": design.e},
        "modification": {"dRp": modification.dRp, "dRrp": modification.dRrp},
        "errors": {"A_A": A_A},
        "input": {"start_deg": 0.0, "stop_deg": 360.0, "step_deg": step_deg},
        "profile": {"teeth": [t.tolist() for t in teeth]},
    }


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    nc=st.sampled_from([10, 14]),
    D_A=st.floats(-0.02, 0.02),
    Fp=st.floats(0.0, 0.03),
    dRp=st.floats(-0.01, 0.02),
    dRrp=st.floats(0.01, 0.05),
    A_A=st.floats(-0.003, 0.003),
)
def test_trace_of_a_parametric_profile_gives_its_results(nc, D_A, Fp, dRp, dRrp, A_A):
    design, mod = DESIGNS[nc], Modification(dRp, dRrp)
    parametric = geometry_from_errors(design, mod, D_A=D_A, Fp=Fp, A_A=A_A)
    angles = input_grid_deg(0.0, 360.0, 7.0)
    ref = analyze(parametric, angles, "exact")
    assume(ref.min_clearance_mm > 1e-4)
    case = parse_case(_case(design, mod, synthetic_trace(design, mod, D_A=D_A, Fp=Fp, points_per_tooth=400), A_A))
    got = analyze(case.geometry, angles, "exact", profile=case.profile)
    assert np.abs(got.lag_arcsec - ref.lag_arcsec).max() < EXACT_TOL_ARCSEC
    assert np.abs(got.lead_arcsec - ref.lead_arcsec).max() < EXACT_TOL_ARCSEC
    assert abs(got.max_ke_arcsec - ref.max_ke_arcsec) < EXACT_TOL_ARCSEC
    ref_t = analyze(parametric, angles, "tpdpm")
    got_t = analyze(case.geometry, angles, "tpdpm", profile=case.profile)
    assert np.abs(got_t.lag_arcsec - ref_t.lag_arcsec).max() < TPDPM_TOL_ARCSEC
    assert np.abs(got_t.lead_arcsec - ref_t.lead_arcsec).max() < TPDPM_TOL_ARCSEC
    assert np.abs(got_t.lag_arcsec - ref.lag_arcsec).max() < TPDPM_TOL_ARCSEC + 0.2


def test_a_bump_on_one_tooth_only_shortens_the_lead_where_that_tooth_is_touched():
    design, mod = DESIGNS[10], Modification(0.0, 0.02)
    teeth = synthetic_trace(design, mod, points_per_tooth=200)
    plain = parse_case(_case(design, mod, teeth))
    # 5 µm more material, smoothly, in the middle of tooth 3's flank
    u = np.linspace(0.0, 2.0 * np.pi, 200)
    radial = teeth[2] / np.linalg.norm(teeth[2], axis=1)[:, None]
    bumped = [t.copy() for t in teeth]
    bumped[2] = teeth[2] + 0.005 * np.exp(-((u - 1.5) / 0.3) ** 2)[:, None] * radial
    bump = parse_case(_case(design, mod, bumped))
    angles = input_grid_deg(0.0, 360.0, 2.0)
    a = analyze(plain.geometry, angles, "exact", profile=plain.profile)
    b = analyze(bump.geometry, angles, "exact", profile=bump.profile)
    change = (b.backlash_arcsec - a.backlash_arcsec)
    assert change.max() < 1e-6 and change.min() < -1.0  # only less backlash, and some
    assert (np.abs(change) > 1e-6).mean() < 0.5  # only while that tooth is in contact


def test_cli_analyze_takes_a_trace_case(tmp_path):
    design, mod = DESIGNS[10], Modification(0.01, 0.03)
    path = tmp_path / "trace.json"
    path.write_text(json.dumps(_case(design, mod, synthetic_trace(design, mod, D_A=0.01, points_per_tooth=100))))
    result = CliRunner().invoke(app, ["analyze", "--case", str(path), "--json"])
    assert result.exit_code == 0, result.output
    o = json.loads(result.stdout)
    ref = analyze(geometry_from_errors(design, mod, D_A=0.01), input_grid_deg(0.0, 360.0, 15.0))
    assert o["profile_model"] == "measured"
    assert abs(o["max_ke_arcsec"] - ref.max_ke_arcsec) < 0.05


def _teeth():
    design, mod = DESIGNS[10], Modification(0.01, 0.03)
    return design, mod, synthetic_trace(design, mod, points_per_tooth=60)


@pytest.mark.parametrize("damage, field, words", [
    (lambda t: t[:-1], "profile.teeth", "needs 10 teeth"),
    (lambda t: [t[0][:20]] + t[1:], "profile.teeth[1]", "at least 30"),
    (lambda t: t[:3] + [t[3][::-1]] + t[4:], "profile.teeth[4][2]", "out of order"),
    (lambda t: t[:5] + [np.vstack([t[5][:7], t[5][7] * (1 + 1.0 / np.linalg.norm(t[5][7])), t[5][8:]])] + t[6:],
     "profile.teeth[6][8]", "from the nominal profile"),
    (lambda t: [t[0] * 1000.0] + t[1:], "profile.teeth[1][1]", "from the nominal profile"),
    (lambda t: t[:2] + [np.vstack([t[2][:4], [[np.nan, 1.0]], t[2][5:]])] + t[3:], "profile.teeth[3][5]", "finite"),
])
def test_malformed_profiles_name_tooth_and_point(damage, field, words):
    design, mod, teeth = _teeth()
    with pytest.raises(ProfileError) as info:
        measured_profile(damage(teeth), design, mod)
    assert info.value.field == field and words in info.value.message


def test_case_file_profile_errors_name_the_field():
    design, mod, teeth = _teeth()
    raw = _case(design, mod, teeth)
    raw["errors"]["D_A"] = 0.01
    with pytest.raises(CaseFileError, match="errors.D_A"):
        parse_case(raw)
    raw = _case(design, mod, teeth)
    raw["profile"]["teeth"][2][3] = [1.0, "x"]
    with pytest.raises(CaseFileError, match=r"profile.teeth\[3\]"):
        parse_case(raw)
    raw = _case(design, mod, teeth)
    raw["profile"]["teeth"][2][3] = [1.0, 2.0]
    with pytest.raises(CaseFileError, match=r"profile.teeth\[3\]\[4\]"):
        parse_case(raw)


def test_teeth_with_different_numbers_of_points_and_uneven_spacing():
    design, mod = DESIGNS[10], Modification(0.01, 0.03)
    teeth = synthetic_trace(design, mod, D_A=0.005, Fp=0.01, points_per_tooth=600)
    rng = np.random.default_rng(5)
    # every tooth keeps a random subset of its points (ends kept): 250..600 points, unevenly spaced
    thinned = []
    for t in teeth:
        keep = np.sort(rng.choice(np.arange(1, 599), size=rng.integers(248, 598), replace=False))
        thinned.append(t[np.concatenate([[0], keep, [599]])])
    case = parse_case(_case(design, mod, thinned))
    angles = input_grid_deg(0.0, 360.0, 5.0)
    ref = analyze(geometry_from_errors(design, mod, D_A=0.005, Fp=0.01), angles)
    got = analyze(case.geometry, angles, profile=case.profile)
    assert len({len(t) for t in thinned}) > 1
    assert np.abs(got.lag_arcsec - ref.lag_arcsec).max() < EXACT_TOL_ARCSEC
    assert np.abs(got.lead_arcsec - ref.lead_arcsec).max() < EXACT_TOL_ARCSEC
