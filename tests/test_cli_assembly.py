"""Case files of assemblies (design.disks, errors.disk, output) and `cyclo analyze` on them."""
import copy
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from engine.analysis import analyze
from engine.assembly import analyze_assembly
from engine.casefile import CaseFileError, load_case, parse_case
from pipelines.cli import app

runner = CliRunner()
EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "examples" / "cases" / "two_disk_output_pins.json"
SINGLE = EXAMPLE.parent / "appendix1_set1.json"


def raw_example():
    return json.loads(EXAMPLE.read_text())


def test_example_json_keeps_todays_keys_and_adds_the_assembly(tmp_path):
    result = runner.invoke(app, ["analyze", "--case", str(EXAMPLE), "--json", "--step-deg", "5"])
    assert result.exit_code == 0, result.output
    o = json.loads(result.stdout)
    for key in ("case", "solver", "max_ke_arcsec", "max_backlash_arcsec", "interference", "min_clearance_mm",
                "input_deg", "ke_arcsec", "lag_arcsec", "lead_arcsec", "backlash_arcsec", "contact_pin_lag",
                "contact_pin_lead", "disks", "is_binding", "contact_disk_lag", "contact_disk_lead", "disk_curves",
                "n_binding_angles", "max_binding_overlap_arcsec", "n_hole_interfering_angles"):
        assert key in o, key
    assert o["disks"] == 2 and len(o["disk_curves"]) == 2 and o["is_binding"] is False
    assert set(o["contact_disk_lag"]) <= {1, 2} and len(o["contact_disk_lag"]) == len(o["input_deg"]) == 73
    play = o["disk_curves"][0]["hole_play_arcsec"]
    assert len(play) == 73 and all(50 < p < 400 for p in play)  # 10 µm clearance on an 18 mm pin circle
    bl = np.array(o["backlash_arcsec"])
    assert o["max_backlash_arcsec"] == pytest.approx(bl.max())


def test_single_disk_case_output_unchanged_by_the_assembly_code(tmp_path):
    """A case without disks/output is analysed by the single-disk path; written as a one-disk assembly
    (errors.disk) it gives the same curves bit for bit."""
    c = load_case(SINGLE)
    assert c.assembly is None
    raw = json.loads(SINGLE.read_text())
    raw["errors"]["disk"] = [{k: raw["errors"].pop(k) for k in ("D_A", "Fp", "A_A")}]
    a = parse_case(raw, "one.json")
    one, asm = analyze(c.geometry, np.arange(0.0, 361.0)), analyze_assembly(a.assembly, np.arange(0.0, 361.0))
    assert np.array_equal(one.lag_arcsec, asm.lag_arcsec) and np.array_equal(one.lead_arcsec, asm.lead_arcsec)


def test_two_disks_beat_one_on_the_example():
    two = load_case(EXAMPLE)
    raw = raw_example()
    raw["design"]["disks"] = 1
    raw["errors"]["disk"] = raw["errors"]["disk"][:1]
    for k in ("A_Rh", "A_Th", "A_rh"):
        raw["output"]["errors"][k] = raw["output"]["errors"][k][:1]
    one = parse_case(raw, "one.json")
    grid = np.arange(0.0, 361.0, 2.0)
    a2, a1 = analyze_assembly(two.assembly, grid), analyze_assembly(one.assembly, grid)
    assert a2.max_backlash_arcsec < a1.max_backlash_arcsec and a2.max_ke_arcsec < a1.max_ke_arcsec


def _mutate(path, value):
    raw = raw_example()
    *parents, last = path
    node = raw
    for p in parents:
        node = node[p]
    if value is KeyError:
        del node[last]
    else:
        node[last] = value
    return raw


@pytest.mark.parametrize("path, value, field", [
    (("design", "disks"), 0, "design.disks"),
    (("design", "disks"), 2.5, "design.disks"),
    (("design", "disks"), 3, "errors.disk"),
    (("errors", "disk"), [{"D_A": 0.001}], "errors.disk"),
    (("errors", "disk", 1, "Fq"), 0.001, "errors.disk[2].Fq"),
    (("errors", "disk", 1, "A_A"), "x", "errors.disk[2].A_A"),
    (("errors", "D_A"), 0.001, "errors.D_A"),
    (("output", "nw"), 0, "output.nw"),
    (("output", "rh"), 3.5, "output.rh"),
    (("output", "Rw"), KeyError, "output.Rw"),
    (("output", "spin"), 1, "output.spin"),
    (("output", "errors", "A_Rw"), [0.0] * 7, "output.errors.A_Rw"),
    (("output", "errors", "A_rh"), [[0.0] * 8], "output.errors.A_rh"),
    (("output", "errors", "A_Th"), [[0.0] * 8, [0.0] * 9], "output.errors.A_Th[2]"),
    (("output", "errors", "A_xx"), [0.0] * 8, "output.errors.A_xx"),
])
def test_bad_assembly_fields_are_named(path, value, field):
    with pytest.raises(CaseFileError) as exc:
        parse_case(_mutate(path, value), "bad.json")
    assert exc.value.field == field, str(exc.value)


def test_bad_assembly_case_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(_mutate(("output", "rh"), 3.5)))
    result = runner.invoke(app, ["analyze", "--case", str(bad)])
    assert result.exit_code == 2 and "output.rh" in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_readable_summary_names_disks_binding_and_hole_play():
    result = runner.invoke(app, ["analyze", "--case", str(EXAMPLE), "--step-deg", "10"])
    assert result.exit_code == 0, result.output
    assert "disks               : 2" in result.stdout and "binding             : no" in result.stdout
    assert "hole play" in result.stdout
