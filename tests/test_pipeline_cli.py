"""cyclo sample -> evaluate -> query -> report on a tmp lake, through the real CLI."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import polars as pl
import pytest
from typer.testing import CliRunner

from engine.analysis import analyze, input_grid_deg
from pipelines.cli import app
from pipelines.lake import Lake
from pipelines.lake.convert import table_to_geometry

runner = CliRunner()
REPO = Path(__file__).resolve().parents[1]
# A modification small enough that some Monte Carlo reducers interfere; tight limits so some fail.
MIXED = ["--set", "modification.dRp=0.005", "--set", "modification.dRrp=0.01"]


def cyclo(*args, code=0):
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code == code, (result.stdout, result.stderr)
    return result


def cyclo_json(*args):
    return json.loads(cyclo(*args, "--json").stdout)


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    lake = tmp_path_factory.mktemp("lake")
    s = cyclo_json("sample", "--lake", lake, "--samples", 240, "--seed", 11, *MIXED)
    e = cyclo_json("evaluate", s["run_id"], "--lake", lake, "--step-deg", 30, "--ke-limit-arcsec", 60,
                   "--backlash-limit-arcsec", 260, "--batch-rows", 100, "--maxima", "grid")
    return lake, s, e


def test_evaluate__refined_by_default_and_never_below_the_grid(tmp_path):
    lake = tmp_path / "lake"
    s = cyclo_json("sample", "--lake", lake, "--samples", 40, "--seed", 5, *MIXED)
    e = cyclo_json("evaluate", s["run_id"], "--lake", lake, "--step-deg", 30, "--ke-limit-arcsec", 60,
                   "--backlash-limit-arcsec", 260, "--maxima", "grid")
    assert e["maxima_method"] == "grid 30°"
    r = cyclo_json("evaluate", s["run_id"], "--lake", lake, "--ke-limit-arcsec", 60, "--backlash-limit-arcsec", 260)
    assert r["maxima_method"] == "refined"
    L = Lake(lake)
    grid = L.read("results", e["run_id"]).sort("sample_index")
    refined = L.read("results", r["run_id"]).sort("sample_index")
    assert set(refined["maxima_method"]) == {"refined"} and set(grid["maxima_method"]) == {"grid 30°"}
    ok = ~(grid["is_interfering"] | refined["is_interfering"]).to_numpy()
    for col in ("max_ke_arcsec", "max_backlash_arcsec"):
        assert (refined[col].to_numpy()[ok] >= grid[col].to_numpy()[ok] - 1e-9).all()
    assert refined["is_ke_failure"].sum() >= grid["is_ke_failure"].sum()


def test_sample__writes_a_committed_run_with_its_seed_and_config(evaluated):
    lake, s, _ = evaluated
    info = Lake(lake).run_info(s["run_id"])
    assert info["kind"] == "sample" and info["seed"] == 11
    assert info["parameters"]["config"]["modification"] == {"dRp": 0.005, "dRrp": 0.01}
    assert info["parameters"]["config"]["sampling"]["samples"] == 240
    assert info["tables"] == {"designs": 1, "samples": 240}
    assert s["run_id"].startswith("sample-") and len(s["run_id"].split("-")) == 3
    runs = json.loads(cyclo("query", "runs", "--lake", lake, "-p", "kind=sample", "-f", "json").stdout)
    assert [(r["run_id"], r["status"], r["seed"]) for r in runs] == [(s["run_id"], "committed", 11)]
    assert runs[0]["created_at_utc"] <= runs[0]["committed_at_utc"]


def test_evaluate__results_match_single_reducer_analysis_row_by_row(evaluated):
    lake, s, e = evaluated
    L = Lake(lake)
    samples = L.read("samples", s["run_id"])
    results = L.read("results", e["run_id"]).sort("sample_index")
    assert results["sample_index"].to_list() == list(range(240))
    grid = input_grid_deg(0, 360, 30)
    for i in (0, 57, 101, 239):  # crosses the batch boundaries (batch rows = 100)
        a = analyze(table_to_geometry(samples.filter(pl.col("sample_index") == i)), grid, "exact")
        row = results.row(i, named=True)
        assert row["is_interfering"] == a.interference
        assert row["n_interfering_angles"] == a.n_interfering_angles
        if a.max_ke_arcsec is None:
            assert row["max_ke_arcsec"] is None
        else:
            assert row["max_ke_arcsec"] == pytest.approx(a.max_ke_arcsec, abs=1e-9)
            assert row["max_backlash_arcsec"] == pytest.approx(a.max_backlash_arcsec, abs=1e-9)
        assert row["is_ke_failure"] == (a.interference or a.max_ke_arcsec > 60)


def test_evaluate__summary_counts_agree_with_the_table_and_the_mix_is_nontrivial(evaluated):
    lake, _, e = evaluated
    r = Lake(lake).read("results", e["run_id"])
    assert e["n_samples"] == r.height == 240
    assert e["n_interfering"] == r["is_interfering"].sum() > 0
    assert 0 < e["n_ke_failures"] == r["is_ke_failure"].sum() < 240
    assert 0 < e["n_backlash_failures"] == r["is_backlash_failure"].sum() < 240
    assert set(r["solver"].unique()) == {"exact"} and set(r["step_deg"].unique()) == {30.0}


def test_query__reliability_json_csv_and_table_formats(evaluated):
    lake, _, e = evaluated
    rows = json.loads(cyclo("query", "reliability", "--lake", lake, "--param", f"run_id={e['run_id']}",
                            "--format", "json").stdout)
    assert len(rows) == 1 and rows[0]["n_samples"] == 240
    assert rows[0]["n_ke_failures"] == e["n_ke_failures"]
    csv = cyclo("query", "verification", "--lake", lake, "-f", "csv").stdout
    header, line = csv.strip().splitlines()
    assert "n_backlash_failures" in header.split(",") and e["run_id"] in line
    table = cyclo("query", "distribution", "--lake", lake, "-p", "bins=4", "-p", f"run_id={e['run_id']}").stdout
    assert "max_ke_arcsec" in table


def test_query__bad_parameters_and_names_exit_2_naming_them(evaluated):
    lake, _, _ = evaluated
    r = cyclo("query", "distribution", "--lake", lake, "-p", "bins=many", code=2)
    assert "bins" in r.stderr and "integer" in r.stderr
    r = cyclo("query", "reliability", "--lake", lake, "-p", "nope=1", code=2)
    assert "unknown parameter 'nope'" in r.stderr
    r = cyclo("query", "reliablity", "--lake", lake, code=2)
    assert "unknown query" in r.stderr and "reliability" in r.stderr
    r = cyclo("query", "reliability", "--lake", lake, "-p", "run_id", code=2)
    assert "key=value" in r.stderr


def test_report__writes_pngs_and_a_self_contained_html(evaluated, tmp_path):
    lake, s, e = evaluated
    out = cyclo_json("report", s["run_id"], "--lake", lake, "--out", tmp_path)  # a samples run: newest evaluation
    assert out["run_id"] == e["run_id"]
    page = Path(out["html"]).read_text()
    assert page.count("data:image/png;base64,") == 2 and "<script" not in page and "http" not in page
    assert f"<td>{e['n_ke_failures']}</td>" in page
    for path in out["figures"].values():
        assert Path(path).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in Path(out["html"]).parent.iterdir() if p.name.startswith(".")]


def test_bad_input__unknown_run_config_key_and_type_exit_2(tmp_path):
    r = cyclo("evaluate", "sample-nope", "--lake", tmp_path, code=2)
    assert "sample-nope" in r.stderr
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[tolerances]\nA_Rrp = 0.002\nA_Rpp = 0.001\n")
    r = cyclo("sample", "--config", cfg, "--lake", tmp_path, code=2)
    assert "bad.toml" in r.stderr and "[tolerances] A_Rpp" in r.stderr and "unknown key" in r.stderr
    cfg.write_text("[sampling]\nsamples = \"many\"\n")
    r = cyclo("sample", "--config", cfg, "--lake", tmp_path, code=2)
    assert "[sampling] samples" in r.stderr and "integer" in r.stderr
    r = cyclo("sample", "--lake", tmp_path, "--set", "design.Rrp=abc", code=2)
    assert "[design] Rrp" in r.stderr
    assert not (tmp_path / "runs").exists()


def test_sample__common_random_numbers_tolerances_only_scale_the_draws(tmp_path):
    a = cyclo_json("sample", "--lake", tmp_path, "--samples", 50, "--seed", 4, "--set", "tolerances.A_Rrp=0.002",
                   "--set", "tolerances.Fp=0.01")
    b = cyclo_json("sample", "--lake", tmp_path, "--samples", 50, "--seed", 4, "--set", "tolerances.A_Rrp=0.006",
                   "--set", "tolerances.Fp=0.03")
    L = Lake(tmp_path)
    ga, gb = (table_to_geometry(L.read("samples", x["run_id"])) for x in (a, b))
    np.testing.assert_allclose(gb.pin_radius_mm - 3.0, 3.0 * (ga.pin_radius_mm - 3.0), rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(gb.tooth_angle_rad, 3.0 * ga.tooth_angle_rad, rtol=1e-9, atol=1e-18)
    np.testing.assert_array_equal(gb.pin_x_mm, ga.pin_x_mm)  # A_Rp and Re unchanged: same positions
    assert a["run_id"] != b["run_id"]


def _evaluate_then_signal(tmp_path, sig):
    s = cyclo_json("sample", "--lake", tmp_path, "--samples", 3000, "--seed", 2)
    env = {**os.environ, "CYCLO_LAKE": str(tmp_path)}
    cmd = [sys.executable, "-c", "from pipelines.cli import main; main()", "evaluate", s["run_id"], "--json",
           "--batch-rows", "50", "--step-deg", "1", "--run-id", "evaluate-killed"]  # ~1.5 s of writing to catch
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    staged = []
    while time.time() < deadline and not staged:  # wait until results are being written
        staged = [p for p in (tmp_path / "_staging").glob("evaluate-killed.*/results/*.parquet")
                  if p.stat().st_size > 1000]  # past the header: row groups on disk
        time.sleep(0.02)
    assert staged, "evaluate never started writing"
    os.kill(proc.pid, sig)
    _, stderr = proc.communicate(timeout=30)
    L = Lake(tmp_path)
    assert not L.has_run("evaluate-killed")
    assert L.runs()["run_id"].to_list() == [s["run_id"]]
    assert list((tmp_path / "runs").glob("*/results")) == []
    assert L.count("samples", s["run_id"]) == 3000
    return proc.returncode, stderr


def test_sigkill_during_cyclo_evaluate__no_results_run_becomes_visible(tmp_path):
    code, _ = _evaluate_then_signal(tmp_path, signal.SIGKILL)
    assert code == -signal.SIGKILL


def test_ctrl_c_during_cyclo_evaluate__exits_130_and_leaves_no_staging(tmp_path):
    code, stderr = _evaluate_then_signal(tmp_path, signal.SIGINT)
    assert code == 130 and "interrupted" in stderr
    assert list((tmp_path / "_staging").iterdir()) == []


def test_evaluate__a_results_run_is_refused_naming_its_samples_run(evaluated):
    lake, s, e = evaluated
    r = cyclo("evaluate", e["run_id"], "--lake", lake, code=2)
    assert "has no samples to evaluate" in r.stderr and "it is a results run" in r.stderr and s["run_id"] in r.stderr


def test_evaluate__progress_steps_do_not_change_the_results(evaluated, monkeypatch, tmp_path):
    """The progress bar advances every PROGRESS_ROWS reducers inside a batch; files stay identical."""
    import shutil

    import pipelines.jobs.evaluate as ev

    shared, s, e = evaluated
    lake = tmp_path / "lake"  # a copy: the module's lake keeps one evaluation, whatever the test order
    shutil.copytree(shared, lake)
    args = ("evaluate", s["run_id"], "--lake", lake, "--step-deg", 30, "--ke-limit-arcsec", 60,
            "--backlash-limit-arcsec", 260, "--maxima", "grid")
    monkeypatch.setattr(ev, "PROGRESS_ROWS", 7)  # one thread: 240 samples in 35 steps of 7 reducers
    cyclo(*args, "--run-id", "steps-small", "--threads", 1, "--json")
    monkeypatch.setattr(ev, "PROGRESS_ROWS", 10**9)
    cyclo(*args, "--run-id", "steps-one", "--json")
    files = {r: [p.read_bytes() for p in sorted((lake / "runs" / f"run_id={r}" / "results").glob("*.parquet"))]
             for r in ("steps-small", "steps-one")}
    assert files["steps-small"] == files["steps-one"] and files["steps-one"]
    L = Lake(lake)  # the fixture's run streamed batches of 100 rows: other row groups, the same values
    assert L.read("results", "steps-small").drop("run_id").equals(L.read("results", e["run_id"]).drop("run_id"))
