"""cyclo optimize / verify / nightly with an [assembly] config, through the real CLI."""
from __future__ import annotations

import json

from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake

runner = CliRunner()
CONFIG = """
[modification]
dRp = 0.01
dRrp = 0.03
[limits]
ke_arcsec = 250.0
backlash_arcsec = 1400.0
[sampling]
seed = 5
step_deg = 30.0
maxima = "grid"
[assembly]
disks = 2
nw = 8
Rw = 18.0
rw = 3.0
rh = 4.11
[optimize]
evaluations = 28
max_failure_rate = 0.05
[optimize_bounds]
A_Rw = [0.002, 0.006]
A_Tw = [0.002, 0.006]
A_rw = [0.002, 0.006]
A_Rh = [0.002, 0.006]
A_Th = [0.002, 0.006]
A_rh = [0.002, 0.006]
[verify]
maxima = "grid"
step_deg = 30.0
"""


def cyclo(*args, code=0):
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code == code, (result.stdout, result.stderr)
    return result


def test_optimize_then_verify_an_assembly__recorded_with_its_zones_and_grid_maxima(tmp_path):
    config, lake = tmp_path / "asm.toml", tmp_path / "lake"
    config.write_text(CONFIG)
    s = json.loads(cyclo("optimize", "--config", config, "--lake", lake, "--json").stdout)
    assert s["assembly"]["disks"] == 2 and s["assembly"]["zone_units"]["crank_phase_error_rad"] == "rad"
    assert s["maxima_method"] == "grid 30°" and s["samples"] == 59
    r = s["recommendation"]
    assert r["verdict"] == "PASS" and len(r["tolerance_zones_mm"]) == 13
    row = Lake(lake).read("optimize_results", s["run_id"]).row(0, named=True)
    assert row["recommended_zones"] == list(r["tolerance_zones_mm"].values())
    assert row["tz_A_Rrp_mm"] == r["tolerance_zones_mm"]["A_Rrp"] and row["maxima_method"] == "grid 30°"
    evaluations = Lake(lake).read("optimize_evaluations", s["run_id"])
    assert evaluations.height == 28 and len(evaluations["design_vector"][0]) == 13
    assert "optimum identical" in cyclo("optimize", "--replay", s["run_id"], "--lake", lake).stdout
    result = runner.invoke(app, ["verify", s["run_id"], "--lake", str(lake), "--json"])
    assert result.exit_code in (0, 3), result.stderr  # a new stream: PASS or FAIL, never an error
    v = json.loads(result.stdout)
    assert v["verification"]["method"] == "grid 30°" and v["plan"]["n"] == 681  # Pc 0.05: the plan's n (β over 3 attempts)
    assert v["samples"] == 681 or v["verification"]["is_curtailed"]
    assert (v["verdict"] == "PASS") == (result.exit_code == 0)
    assert Lake(lake).read("optimize_verifications", v["run_id"]).row(0, named=True)["verdict"] == v["verdict"]


def test_verify_an_assembly__refuses_subset_simulation_and_verifies_on_refined_maxima(tmp_path):
    config, lake = tmp_path / "asm.toml", tmp_path / "lake"
    config.write_text(CONFIG.replace("evaluations = 28", "evaluations = 1"))
    s = json.loads(runner.invoke(app, ["optimize", "--config", str(config), "--lake", str(lake), "--json"]).stdout)
    assert "[assembly]" in cyclo("verify", s["run_id"], "--lake", lake, "--method", "subset", code=2).stderr
    result = runner.invoke(app, ["verify", s["run_id"], "--lake", str(lake), "--maxima", "refined", "--seed", "7",
                                 "--json"])
    assert result.exit_code in (0, 3), result.stderr
    v = json.loads(result.stdout)
    assert v["verification"]["method"] == "refined" and v["plan"]["n"] == 681
    grid = json.loads(runner.invoke(app, ["verify", s["run_id"], "--lake", str(lake), "--maxima", "grid",
                                          "--seed", "7", "--json"]).stdout)
    # the same fresh assemblies (curtailment can stop the two at different chunks): a supremum is never
    # below its grid sample
    if v["samples"] == grid["samples"]:
        assert v["verification"]["worst_ke_arcsec"] >= grid["verification"]["worst_ke_arcsec"] - 1e-9


def test_nightly_with_an_assembly__ingests_and_evaluates_its_two_disk_lot_then_optimises(tmp_path):
    from pathlib import Path

    lot = Path(__file__).resolve().parents[1] / "data/examples/inspection/two_disk"
    config, lake = tmp_path / "asm.toml", tmp_path / "lake"
    config.write_text(CONFIG.replace("dRp = 0.01", "dRp = 0.02")
                      + f'[nightly]\ninspection = ["{lot}"]\nreport_dir = "{tmp_path / "reports"}"\n')
    s = json.loads(cyclo("nightly", "--config", config, "--lake", lake, "--json").stdout)
    stages = [(r["stage"], r["status"]) for r in s["stages"]]
    assert stages[:3] == [("ingest", "ran"), ("evaluate", "ran"), ("reliability", "ran")]
    assert ("optimize", "ran") in stages and ("report", "ran") in stages
    ingest = next(r for r in s["stages"] if r["stage"] == "ingest")["output_run_id"]
    samples = Lake(lake).read("samples", ingest)
    assert samples.height == 20 and all(len(v) == 2 for v in samples["disk_crank_eccentricity_mm"])


def test_nightly_with_an_assembly__runs_without_inspection_lots(tmp_path):
    config, lake = tmp_path / "asm.toml", tmp_path / "lake"
    config.write_text(CONFIG + f'[nightly]\ninspection = []\nreport_dir = "{tmp_path / "reports"}"\n')
    s = json.loads(cyclo("nightly", "--config", config, "--lake", lake, "--json").stdout)
    assert [(r["stage"], r["status"]) for r in s["stages"]] == [("optimize", "ran"), ("verify", "ran"),
                                                                ("report", "ran")]
