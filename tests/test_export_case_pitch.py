"""export-case of a disk with measured per-tooth pitch (issue 22.8): written as its per-tooth pitch
(errors.tooth_pitch_deviation_mm), read back by analyze to the same geometry and the same maxima."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from engine.casefile import CaseFileError, parse_case
from pipelines.cli import app
from pipelines.lake import Lake

from fault_lot import make_fault_lot

runner = CliRunner()


def cli(*args, code=0):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == code, r.output
    return r


@pytest.fixture(scope="module")
def lake(tmp_path_factory):
    root = tmp_path_factory.mktemp("pitch")
    make_fault_lot(root / "lot")
    lake = root / "lake"
    cli("ingest", root / "lot", "-c", root / "lot" / "cyclo.toml", "--lake", lake, "--run-id", "lot")
    cli("evaluate", "lot", "--lake", lake, "--step-deg", "10", "--maxima", "grid", "--run-id", "ev")
    return lake


def test_every_reducer_of_the_lot_exports_and_per_tooth_pitch_is_kept(lake, tmp_path):
    serials = Lake(lake).read("samples", "lot", columns=["serial"])["serial"].to_list()
    with_pitch = []
    for serial in serials:  # before: 5 of the 20 refused (their per-tooth pitch is not Fp's Eq. 3.2)
        out = tmp_path / f"{serial}.json"
        cli("export-case", serial, "--lake", lake, "-o", out)
        if "tooth_pitch_deviation_mm" in json.loads(out.read_text())["errors"]:
            with_pitch.append(serial)
    assert len(with_pitch) >= 1
    serial = with_pitch[0]
    case = json.loads((tmp_path / f"{serial}.json").read_text())
    arc = np.array(case["errors"]["tooth_pitch_deviation_mm"])
    assert case["errors"]["Fp"] == 0.0 and len(arc) == 10 and np.abs(arc).max() > 0
    samples = Lake(lake).read("samples", "lot")
    stored = samples.filter(samples["serial"] == serial)
    rebuilt = parse_case(case).geometry
    assert np.max(np.abs(rebuilt.tooth_angle_rad[0] - np.asarray(stored["disk_tooth_angle_rad"][0][0]))) < 1e-12
    analysed = json.loads(cli("analyze", "--case", tmp_path / f"{serial}.json", "--step-deg", "10",
                              "--maxima", "grid", "--json").stdout.splitlines()[0])
    results = Lake(lake).read("results", "ev")
    result = results.filter(results["serial"] == serial).row(0, named=True)
    assert analysed["max_ke_arcsec"] == pytest.approx(result["max_ke_arcsec"], abs=1e-6)
    assert analysed["max_backlash_arcsec"] == pytest.approx(result["max_backlash_arcsec"], abs=1e-6)


def test_a_bad_per_tooth_pitch_names_its_field():
    base = {"design": {"nc": 10, "Rp": 30.0, "Rrp": 3.0, "e": 1.1}, "modification": {"dRp": 0.02, "dRrp": 0.03}}
    for errors, words in (({"tooth_pitch_deviation_mm": [0.0] * 9}, "list of 10 numbers"),
                          ({"tooth_pitch_deviation_mm": [0.0] * 10, "Fp": 0.01}, "not both"),
                          ({"tooth_pitch_deviation_mm": [5.0] + [0.0] * 9}, "no pitch deviation")):
        with pytest.raises(CaseFileError, match=words) as info:
            parse_case({**base, "errors": errors})
        assert "errors.tooth_pitch_deviation_mm" in str(info.value)


TWO_DISK = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection" / "two_disk"
TEETH = [0.0, -0.0016, -0.0043, -0.0020, -0.0033, -0.0032, -0.0041, -0.0002, 0.0002, -0.0019]


def test_a_two_disk_reducer_with_per_tooth_pitch_exports_and_analyses_as_evaluated(tmp_path):
    """Before: "an assembly's case file has no per-tooth pitch yet" (exit 2). Disk 2 of G-T001 measured tooth by
    tooth (disk_teeth.csv): its errors.disk entry carries the pitch as measured, Fp 0, and analyze of the case
    gives the assembly and the maxima the lake's evaluation gave."""
    import shutil

    lot = tmp_path / "lot"
    shutil.copytree(TWO_DISK, lot)
    (lot / "disk_teeth.csv").write_text("disk_serial,tooth,cumulative_pitch_deviation_mm\n"
                                        + "".join(f"D-T02,{k + 1},{v:.4f}\n" for k, v in enumerate(TEETH)))
    disks = (lot / "disks.csv").read_text().splitlines()
    (lot / "disks.csv").write_text("\n".join(",".join(line.split(",")[:2]) + "," if line.startswith("D-T02,") else line
                                             for line in disks) + "\n")  # Fp empty: the teeth hold the pitch
    lake = tmp_path / "lake"
    cli("ingest", lot, "-c", lot / "cyclo.toml", "--lake", lake, "--run-id", "td")
    cli("evaluate", "td", "--lake", lake, "--step-deg", "10", "--maxima", "grid", "--run-id", "tdev")
    out = tmp_path / "G-T001.json"
    cli("export-case", "G-T001", "--lake", lake, "-o", out)
    case = json.loads(out.read_text())
    disk1, disk2 = case["errors"]["disk"]
    assert "tooth_pitch_deviation_mm" not in disk1 and "tooth_pitch_deviation_mm" not in case["errors"]
    assert disk2["Fp"] == 0.0 and disk2["tooth_pitch_deviation_mm"] == pytest.approx(TEETH, abs=1e-12)
    from pipelines.views.reducer_story import reducer_assembly

    stored = reducer_assembly(Lake(lake), "td", 0)
    rebuilt = parse_case(case).assembly
    assert np.max(np.abs(rebuilt.tooth_angle_rad - stored.tooth_angle_rad)) < 1e-12
    assert np.max(np.abs(rebuilt.tooth_angle_rad[0, 1] * 27.0 - np.array(TEETH))) < 1e-12  # Rp − Rrp = 27 mm
    analysed = json.loads(cli("analyze", "--case", out, "--step-deg", "10", "--maxima", "grid",
                              "--json").stdout.splitlines()[0])
    results = Lake(lake).read("results", "tdev")
    result = results.filter(results["serial"] == "G-T001").row(0, named=True)
    assert analysed["max_ke_arcsec"] == pytest.approx(result["max_ke_arcsec"], abs=1e-6)
    assert analysed["max_backlash_arcsec"] == pytest.approx(result["max_backlash_arcsec"], abs=1e-6)


def test_an_assembly_disk_pitch_is_checked_per_disk_and_named():
    case = json.loads((Path(__file__).resolve().parents[1] / "data" / "examples" / "cases"
                       / "two_disk_output_pins.json").read_text())
    disk = case["errors"]["disk"][1]
    for entry, words in (({"tooth_pitch_deviation_mm": [0.0] * 9, "Fp": 0.0}, "list of 10 numbers"),
                         ({"tooth_pitch_deviation_mm": [0.0] * 10}, "not both"),  # its Fp -0.005 beside it
                         ({"tooth_pitch_deviation_mm": [5.0] + [0.0] * 9, "Fp": 0.0}, "no pitch deviation")):
        bad = json.loads(json.dumps(case))
        bad["errors"]["disk"][1] = {**disk, **entry}
        with pytest.raises(CaseFileError, match=words) as info:
            parse_case(bad)
        assert "errors.disk[2].tooth_pitch_deviation_mm" in str(info.value)
    top = json.loads(json.dumps(case))
    top["errors"]["tooth_pitch_deviation_mm"] = [0.0] * 10
    with pytest.raises(CaseFileError, match="errors.disk entry"):
        parse_case(top)
