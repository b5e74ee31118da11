"""The bundled two-disk inspection lots (data/examples/inspection/two_disk*): what the script writes, and
ingest + evaluate through the CLI like a Monte Carlo assembly run (docs/assemblies.md)."""
from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from engine.analysis import input_grid_deg
from engine.assembly import OutputDesign
from engine.assembly_batch import build_assemblies, evaluate_assemblies
from engine.geometry import Design, Modification
from pipelines.cli import app
from pipelines.lake import Lake

EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection"
sys.path.insert(0, str(EXAMPLES))
import make_assembly_example as ex  # noqa: E402

runner = CliRunner()


def cli(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_bundled_lots_are_what_the_script_writes(tmp_path):
    subprocess.run([sys.executable, str(EXAMPLES / "make_assembly_example.py"), "--out", str(tmp_path)], check=True,
                   capture_output=True)
    for lot in ("two_disk", "two_disk_aqdef"):
        names = sorted(p.name for p in (EXAMPLES / lot).iterdir())
        assert names == sorted(p.name for p in (tmp_path / lot).iterdir())
        for name in names:
            assert (tmp_path / lot / name).read_bytes() == (EXAMPLES / lot / name).read_bytes(), name
        assert "SYNTHETIC" in (EXAMPLES / lot / "assemblies.csv").read_text().splitlines()[0]


def test_two_disk_lot_ingests_and_evaluates_like_its_planted_assemblies(tmp_path):
    d, lake_root = EXAMPLES / "two_disk", tmp_path / "lake"
    result = cli("ingest", d, "-c", d / "cyclo.toml", "--lake", lake_root, "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["reducers"] == 20 and summary["parts"] == {"rings": 20, "pins": 220, "disks": 40, "cranks": 20,
                                                              "flanges": 20}
    lake = Lake(lake_root)
    samples = lake.read("samples", summary["run_id"]).sort("sample_index")
    assert samples["disks"].to_list() == [2] * 20
    assert [len(v) for v in samples["output_pin_x_mm"]] == [8] * 20
    assert [[len(h) for h in v] for v in samples["hole_radius_mm"]] == [[8, 8]] * 20
    parts = lake.read("assemblies", summary["run_id"])
    disks = parts.filter(parts["part_kind"] == "disk")
    assert disks.height == 40 and sorted(set(disks["position"].to_list())) == [1, 2]
    assert parts.filter(parts["part_kind"] == "flange").height == 20
    again = cli("ingest", d, "-c", d / "cyclo.toml", "--lake", lake_root, "--json")
    assert json.loads(again.stdout)["status"] == "already_ingested"

    evaluated = cli("evaluate", summary["run_id"], "--lake", lake_root, "--json")
    assert evaluated.exit_code == 0, evaluated.output
    run = json.loads(evaluated.stdout)["run_id"]
    results = lake.read("results", run).sort("sample_index")
    assert results.height == 20 and set(results["maxima_method"]) == {"refined"}
    assert results["serial"].to_list() == [f"G-T{k + 1:03d}" for k in range(20)]
    # the planted assemblies, evaluated directly: the files' 0.1 µm rounding moves the maxima by up to about 3″
    # (max KE of this design moves by up to ~47″/µm of some errors); written to 1e-8 mm they agree to 1e-3″
    err = ex.draw_errors(ex.SEED, 20)
    output = OutputDesign(ex.NW, ex.RW, ex.RW_PIN, ex.RH)
    planted = build_assemblies(Design(ex.NC, ex.RP, ex.RRP, ex.E), Modification(ex.DRP, ex.DRRP), ex.DISKS, output, err)
    direct = evaluate_assemblies(planted, input_grid_deg(0, 360, 1.0), "exact", refine=True)
    for key in ("max_ke_arcsec", "max_backlash_arcsec"):
        np.testing.assert_allclose(results[key].to_numpy(), direct[key], rtol=0, atol=5.0)
    limits = tomllib.loads((d / "cyclo.toml").read_text())["limits"]
    ke_limit, bl_limit = limits["ke_arcsec"], limits["backlash_arcsec"]
    np.testing.assert_array_equal(results["is_ke_failure"].to_numpy(), results["max_ke_arcsec"].to_numpy() > ke_limit)
    np.testing.assert_array_equal(results["is_backlash_failure"].to_numpy(),
                                  results["max_backlash_arcsec"].to_numpy() > bl_limit)
    assert not results["is_binding"].any() and not results["is_interfering"].any()
    assert 0 < results["is_backlash_failure"].sum() < 20  # the example's limit fails a few reducers


def test_aqdef_two_disk_lot_ingests(tmp_path):
    d = EXAMPLES / "two_disk_aqdef"
    result = cli("ingest", d, "-c", d / "cyclo.toml", "--lake", tmp_path / "lake", "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["reducers"] == 5 and summary["parts"]["flanges"] == 5 and summary["parts"]["disks"] == 10
    assert summary["ignored_characteristics"] == []
