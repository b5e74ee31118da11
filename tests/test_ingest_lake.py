"""`cyclo ingest` into a real lake: tables, once-only ingest, and evaluation like Monte Carlo samples."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from engine.analysis import input_grid_deg
from engine.batch import evaluate
from engine.geometry import geometry_from_errors
from pipelines.cli import app
from pipelines.lake import Lake
from pipelines.lake.convert import table_to_geometry
from test_ingest_geometry import assert_same_geometry
from test_ingest_sets import DESIGN, MODIFICATION, known_errors, write_set

runner = CliRunner()
EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection"
N = 3


def cli(*args):
    result = runner.invoke(app, [str(a) for a in args])
    return result


@pytest.fixture
def lot(tmp_path):
    err = known_errors(N, seed=13)
    write_set(tmp_path / "lot", err)
    return tmp_path / "lot", err


def test_ingest_writes_samples_inspections_assemblies_and_designs(tmp_path, lot):
    d, err = lot
    result = cli("ingest", d, "-c", d / "cyclo.toml", "--lake", tmp_path / "lake", "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["status"] == "ingested" and summary["reducers"] == N
    lake = Lake(tmp_path / "lake")
    run_id = summary["run_id"]
    assert lake.runs(kind="ingest")["run_id"].to_list() == [run_id]
    samples = lake.read("samples", run_id)
    assert samples["serial"].to_list() == [f"G-{i:03d}" for i in range(N)]
    assert samples["sample_index"].to_list() == list(range(N))
    assert_same_geometry(table_to_geometry(samples), geometry_from_errors(DESIGN, MODIFICATION, **err), atol=1e-11)
    inspections = lake.read("inspections", run_id)
    per_reducer = 2 * DESIGN.np + DESIGN.np + 2 + 1  # hole x, y; pin diameters; D_A, Fp; eccentricity
    assert inspections.height == N * per_reducer
    pins = inspections.filter(inspections["feature"] == "pin_diameter")
    np.testing.assert_allclose(np.sort(pins["value"].to_numpy()), np.sort(2 * (3.0 + err["A_Rrp"].ravel())), atol=1e-15)
    assert set(pins["nominal"]) == {6.0} and pins["source_sha256"].n_unique() == 1
    assemblies = lake.read("assemblies", run_id)
    assert assemblies.height == N * (DESIGN.np + 3)
    pin_rows = assemblies.filter((assemblies["serial"] == "G-001") & (assemblies["part_kind"] == "pin")).sort("position")
    assert pin_rows["part_serial"].to_list() == [f"P-001-{h:02d}" for h in range(1, 12)]
    designs = lake.read("designs", run_id)
    assert designs["dRp_mm"].to_list() == [0.02] and designs["tz_Fp_mm"].to_list() == [None]
    params = lake.run_info(run_id)["parameters"]
    assert params["input_sha256"] == summary["input_sha256"] and params["config"]["sampling"]["step_deg"] == 30.0
    with lake.connect() as con:
        n_pins, = con.execute("SELECT count(*) FROM inspections WHERE part_kind = $k AND run_id = $r",
                              {"k": "pin", "r": run_id}).fetchone()
    assert n_pins == N * DESIGN.np


def test_same_files_twice_is_a_no_op_naming_the_run(tmp_path, lot):
    d, _ = lot
    lake_root = tmp_path / "lake"
    first = cli("ingest", d, "-c", d / "cyclo.toml", "--lake", lake_root, "--json")
    run_id = json.loads(first.stdout)["run_id"]
    before = sorted(p.relative_to(lake_root) for p in lake_root.rglob("*") if p.is_file())
    again = cli("ingest", d, "-c", d / "cyclo.toml", "--lake", lake_root)
    assert again.exit_code == 0 and f"already ingested as run {run_id}" in again.stdout
    copy = tmp_path / "copy"  # the same contents under other names, given as files in another order
    copy.mkdir()
    for k, p in enumerate(sorted(d.glob("*.csv"))):
        shutil.copy(p, copy / f"export-{k}.csv")
    third = cli("ingest", *sorted(copy.iterdir(), reverse=True), "-c", d / "cyclo.toml", "--lake", lake_root, "--json")
    assert third.exit_code == 0, third.output
    assert json.loads(third.stdout)["status"] == "already_ingested" and json.loads(third.stdout)["run_id"] == run_id
    after = sorted(p.relative_to(lake_root) for p in lake_root.rglob("*") if p.is_file())
    assert after == before and Lake(lake_root).runs().height == 1
    other = cli("ingest", d, "-c", d / "cyclo.toml", "--dRp", "0.015", "--lake", lake_root, "--json")
    assert json.loads(other.stdout)["status"] == "ingested"  # another modification: other samples
    forced = cli("ingest", d, "-c", d / "cyclo.toml", "--lake", lake_root, "--force", "--run-id", "ingest-again", "--json")
    assert json.loads(forced.stdout)["status"] == "ingested" and json.loads(forced.stdout)["run_id"] == "ingest-again"
    assert Lake(lake_root).runs(kind="ingest").height == 3


def test_check_writes_nothing(tmp_path, lot):
    d, _ = lot
    result = cli("ingest", d, "-c", d / "cyclo.toml", "--lake", tmp_path / "lake", "--check")
    assert result.exit_code == 0 and "checked, nothing written: 3 reducers from 5 files" in result.stdout
    assert not (tmp_path / "lake").exists()
    alone = cli("ingest", d / "pins.csv", "-c", d / "cyclo.toml", "--lake", tmp_path / "lake", "--check", "--json")
    assert alone.exit_code == 0, alone.output  # part files can be checked before the assembly table exists
    assert json.loads(alone.stdout)["parts"]["pins"] == N * 11 and json.loads(alone.stdout)["reducers"] == 0
    without = cli("ingest", d / "pins.csv", "-c", d / "cyclo.toml", "--lake", tmp_path / "lake")
    assert without.exit_code == 2 and "no assembly table among these files" in without.output
    assert not (tmp_path / "lake").exists()


def test_ingested_reducers_evaluate_like_monte_carlo_samples(tmp_path, lot):
    d, err = lot
    lake_root = tmp_path / "lake"
    run_id = json.loads(cli("ingest", d, "-c", d / "cyclo.toml", "--lake", lake_root, "--json").stdout)["run_id"]
    result = cli("evaluate", run_id, "--lake", lake_root, "--json", "--maxima", "grid")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    results = Lake(lake_root).read("results", summary["run_id"]).sort("sample_index")
    assert results["serial"].to_list() == [f"G-{i:03d}" for i in range(N)]
    assert results["step_deg"].to_list() == [30.0] * N  # the [sampling] of the ingest config
    direct = evaluate(geometry_from_errors(DESIGN, MODIFICATION, **err), input_grid_deg(0, 360, 30), "exact")
    np.testing.assert_allclose(results["max_ke_arcsec"].to_numpy(), direct["max_ke_arcsec"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(results["max_backlash_arcsec"].to_numpy(), direct["max_backlash_arcsec"], rtol=0, atol=1e-6)


def test_bundled_examples_are_what_the_script_writes_and_ingest(tmp_path):
    subprocess.run([sys.executable, str(EXAMPLES / "make_examples.py"), "--out", str(tmp_path / "gen")], check=True,
                   capture_output=True)
    for lot in ("csv", "aqdef"):
        for p in sorted((EXAMPLES / lot).iterdir()):
            assert (tmp_path / "gen" / lot / p.name).read_bytes() == p.read_bytes(), p
    result = cli("ingest", EXAMPLES / "csv", "-c", EXAMPLES / "csv" / "cyclo.toml", "--lake", tmp_path / "lake",
                 "--plot", tmp_path / "deviations.png", "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["reducers"] == 20  # the script's lot A: 20 reducers and 2 spare pins
    assert list(summary["unassembled_parts"]) == ["pin"] and len(summary["unassembled_parts"]["pin"]) == 2
    assert (tmp_path / "deviations.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "SYNTHETIC" in (EXAMPLES / "csv" / "rings.csv").read_text().splitlines()[0]
