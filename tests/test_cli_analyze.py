"""`cyclo analyze` end to end through typer's CliRunner, and case-file parsing."""
import json

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from conftest import REFERENCE
from engine.casefile import CaseFileError, parse_case
from pipelines.cli import app

runner = CliRunner()
CASE = REFERENCE / "cases" / "interf_pin2_partial.json"


def test_json_lines_have_the_documented_keys_and_nulls(tmp_path):
    result = runner.invoke(app, ["analyze", "--case", str(CASE), "--json", "--step-deg", "2"])
    assert result.exit_code == 0, result.output
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    assert len(lines) == 1
    o = lines[0]
    for key in ("case", "solver", "max_ke_arcsec", "max_backlash_arcsec", "interference", "min_clearance_mm",
                "input_deg", "ke_arcsec", "lag_arcsec", "lead_arcsec", "backlash_arcsec",
                "contact_pin_lag", "contact_pin_lead"):
        assert key in o
    assert o["case"] == "interf_pin2_partial" and o["interference"] is True
    assert len(o["input_deg"]) == 181 and o["input_deg"][1] == 2.0
    nulls = [i for i, v in enumerate(o["lag_arcsec"]) if v is None]
    assert nulls and all(o["contact_pin_lag"][i] == 0 for i in nulls)


def test_directory_of_cases_and_plot(tmp_path):
    for name in ("table2-3_set1", "table2-3_set2"):
        (tmp_path / f"{name}.json").write_text((REFERENCE / "cases" / f"{name}.json").read_text())
    png = tmp_path / "curves.png"
    result = runner.invoke(app, ["analyze", "--case", str(tmp_path), "--solver", "tpdpm", "--step-deg", "10",
                                 "--plot", str(png)])
    assert result.exit_code == 0, result.output
    assert "table2-3_set1" in result.stdout and "max backlash" in result.stdout
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_bad_case_file_exits_2_naming_file_and_field(tmp_path):
    raw = json.loads(CASE.read_text())
    raw["errors"]["A_Rrp"] = raw["errors"]["A_Rrp"][:5]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(raw))
    result = runner.invoke(app, ["analyze", "--case", str(bad)])
    assert result.exit_code == 2
    assert "bad.json" in result.stderr and "errors.A_Rrp" in result.stderr
    bad.write_text("{not json")
    result = runner.invoke(app, ["analyze", "--case", str(bad)])
    assert result.exit_code == 2 and "invalid JSON" in result.stderr


def _valid_case():
    return json.loads(CASE.read_text())


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(["design.nc", "design.Rp", "design.np", "modification.dRrp", "errors.D_A",
                        "errors.Re", "input.step_deg", "errors.A_Rp"]),
       st.sampled_from(["text", None, -1.0, float("nan"), [1, 2], 10**9]))
def test_parser_names_the_corrupted_field(field, value):
    raw = _valid_case()
    block, key = field.split(".")
    raw[block][key] = value
    try:
        case = parse_case(raw, "x.json")
    except CaseFileError as exc:
        assert exc.path == "x.json"
        pin_count = {"design.nc", "design.np"}  # a bad nc or np: either may be named
        assert exc.field.startswith(field) or exc.field in ("design", "modification") or \
            (field in pin_count and exc.field in pin_count), (exc.field, field)
        return
    # accepted: only a null (zero error / default) or a finite number may pass, never text, NaN or a list
    assert value is None or (isinstance(value, (int, float)) and np.isfinite(value)), (field, value)
    assert field not in ("design.nc", "design.Rp") or value is not None  # np may be omitted (null)
    assert np.all(np.isfinite(case.geometry.pin_x_mm))


@settings(max_examples=30, deadline=None)
@given(st.floats(-0.005, 0.005), st.floats(0.0, 0.02), st.lists(st.floats(-0.003, 0.003), min_size=11, max_size=11))
def test_parser_round_trips_valid_cases(d_a, fp, a_rrp):
    raw = _valid_case()
    raw["errors"].update({"D_A": d_a, "Fp": fp, "A_Rrp": a_rrp})
    case = parse_case(raw, "ok.json")
    np.testing.assert_allclose(case.geometry.pin_radius_mm[0], 3.0 + np.array(a_rrp))
    assert case.geometry.profile_eg_mm[0] == 1.1 + d_a
