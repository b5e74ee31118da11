"""A two-disk assembly lot with trace files: ingested, and each traced disk evaluated on its trace."""
import csv
import json
import shutil
from pathlib import Path

import numpy as np
import polars as pl
import pytest
from typer.testing import CliRunner

from engine import Design, Modification
from engine.measured_profile import synthetic_trace
from pipelines.cli import app
from pipelines.jobs.ingest.traces import write_trace_csv
from pipelines.lake import Lake

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection" / "two_disk"
DESIGN, MOD = Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1), Modification(0.02, 0.03)
#: disks given a trace of their own parametric profile: both disks of G-T001, disk 2 of G-T002
TRACED = ("D-T01", "D-T02", "D-T04")


def _cli(*args):
    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def _disk_rows(path: Path) -> dict:
    lines = [ln for ln in path.read_text().splitlines() if not ln.startswith("#")]
    return {r["disk_serial"]: r for r in csv.DictReader(lines)}


def _lot(tmp_path, traced: bool) -> Path:
    d = tmp_path / ("traced" if traced else "plain")
    shutil.copytree(EXAMPLE, d)
    if traced:
        rows = _disk_rows(d / "disks.csv")
        write_trace_csv(d / "traces.csv", {
            s: synthetic_trace(DESIGN, MOD, D_A=float(rows[s]["profile_form_deviation_mm"]),
                               Fp=float(rows[s]["cumulative_pitch_deviation_mm"]), points_per_tooth=200)
            for s in TRACED}, unit="um")
    return d


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """(lake, ingest run, refined evaluate run) of the lot without and with traces."""
    tmp_path = tmp_path_factory.mktemp("lots")
    out = {}
    for name in ("plain", "traced"):
        d, lake = _lot(tmp_path, name == "traced"), tmp_path / f"lake-{name}"
        ingest = _cli("ingest", d, "-c", d / "cyclo.toml", "--lake", lake, "--json")
        evaluated = _cli("evaluate", ingest["run_id"], "--lake", lake, "--step-deg", "1", "--stop-deg", "90",
                         "--json")
        out[name] = (Lake(lake), ingest["run_id"], evaluated["run_id"])
    return out


def test_an_assembly_lot_with_traces_is_evaluated_on_them(runs):
    lake, ingest_run, eval_run = runs["traced"]
    traces = lake.read("disk_traces", ingest_run)
    assert sorted(traces["disk_serial"].unique()) == sorted(TRACED)
    disks = lake.read("assemblies", ingest_run).filter(pl.col("part_kind") == "disk")
    traced_samples = set(disks.filter(pl.col("part_serial").is_in(TRACED))["sample_index"])
    assert len(traced_samples) == 2
    models = lake.read("result_profiles", eval_run).sort("sample_index")
    assert set(models.filter(pl.col("profile_model") == "measured")["sample_index"]) == traced_samples
    got = lake.read("results", eval_run).sort("sample_index")
    plain_lake, _, plain_eval = runs["plain"]
    ref = plain_lake.read("results", plain_eval).sort("sample_index")
    assert set(got["maxima_method"]) == {"refined"} and models.height == got.height
    measured = got["sample_index"].is_in(list(traced_samples)).to_numpy()
    for column in ("max_ke_arcsec", "max_backlash_arcsec"):
        a, b = got[column].to_numpy(), ref[column].to_numpy()
        np.testing.assert_array_equal(a[~measured], b[~measured])  # untraced assemblies unchanged
        np.testing.assert_allclose(a[measured], b[measured], rtol=0, atol=0.1)
        assert not np.array_equal(a[measured], b[measured])  # the traced ones were evaluated on the traces
    assert lake.count("disk_form_deviations", eval_run) == len(TRACED) * DESIGN.nc


def test_show_and_export_case_of_a_traced_assembly_use_its_traces(runs, tmp_path):
    lake, ingest_run, _ = runs["traced"]
    root = lake.root
    for serial, model in (("G-T002", "measured"), ("G-T003", "parametric")):
        shown = _cli("show", serial, "--lake", root, "--json")
        assert shown["profile_model"] == model
        recorded, again = shown["results"], shown["recomputed"]
        assert recorded["maxima_method"] == again["maxima_method"] == "refined"
        for key in ("max_ke_arcsec", "max_backlash_arcsec"):
            assert again[key] == pytest.approx(recorded[key], abs=1e-9), (serial, key)
    _cli("evaluate", ingest_run, "--lake", root, "--step-deg", "5", "--stop-deg", "90", "--maxima", "grid", "--json")
    case = tmp_path / "G-T002.json"
    result = CliRunner().invoke(app, ["export-case", "G-T002", "--lake", str(root), "-o", str(case)])
    assert result.exit_code == 0, result.output
    written = json.loads(case.read_text())
    assert written["profiles"][0] is None and len(written["profiles"][1]["teeth"]) == DESIGN.nc
    assert written["errors"]["disk"][1]["D_A"] == written["errors"]["disk"][1]["Fp"] == 0.0
    analysed = _cli("analyze", "--case", case, "--json")
    recorded = _cli("show", "G-T002", "--lake", root, "--json")["results"]
    assert analysed["disk_profile_models"] == ["parametric", "measured"]
    for key in ("max_ke_arcsec", "max_backlash_arcsec"):
        assert analysed[key] == pytest.approx(recorded[key], abs=1e-9), key


def test_a_trace_only_disk_of_an_assembly_gets_its_registration(tmp_path):
    d = _lot(tmp_path, True)
    disks = d / "disks.csv"
    disks.write_text("".join(ln for ln in disks.read_text().splitlines(True) if not ln.startswith("D-T04,")))
    lake = tmp_path / "lake"
    run = _cli("ingest", d, "-c", d / "cyclo.toml", "--lake", lake, "--json")["run_id"]
    samples = Lake(lake).read("samples", run).sort("sample_index")
    row = samples["serial"].to_list().index("G-T002")
    D_A = float(_disk_rows(EXAMPLE / "disks.csv")["D-T04"]["profile_form_deviation_mm"])
    eg = samples["disk_profile_generating_eccentricity_mm"][row].to_list()
    assert abs(eg[1] - (DESIGN.e + D_A)) < 1e-6  # disk 2 of G-T002: D_A from its trace's registration


def test_a_malformed_trace_in_an_assembly_lot_is_refused_and_nothing_written(tmp_path):
    d = _lot(tmp_path, True)
    traces = d / "traces.csv"
    lines = traces.read_text().splitlines(True)
    traces.write_text("".join(ln for ln in lines if not ln.startswith("D-T02,3,")))  # tooth 3 of D-T02 missing
    lake = tmp_path / "lake"
    result = CliRunner().invoke(app, ["ingest", str(d), "-c", str(d / "cyclo.toml"), "--lake", str(lake)])
    assert result.exit_code == 2
    assert "traces.csv" in result.output and "D-T02" in result.output and "tooth 3" in result.output
    assert not lake.exists() or not any(lake.rglob("*.parquet"))
