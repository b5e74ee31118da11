"""A two-disk assembly lot with trace files: ingested, and each traced disk evaluated on its trace."""
import csv
import json
import shutil
from pathlib import Path

import numpy as np
import polars as pl
from typer.testing import CliRunner

from engine import Design, Modification
from engine.measured_profile import synthetic_trace
from pipelines.cli import app
from pipelines.ingest.traces import write_trace_csv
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


def test_an_assembly_lot_with_traces_is_evaluated_on_them(tmp_path):
    runs = {}
    for name in ("plain", "traced"):
        d, lake = _lot(tmp_path, name == "traced"), tmp_path / f"lake-{name}"
        ingest = _cli("ingest", d, "-c", d / "cyclo.toml", "--lake", lake, "--json")
        evaluated = _cli("evaluate", ingest["run_id"], "--lake", lake, "--step-deg", "1", "--stop-deg", "90",
                         "--json")
        runs[name] = (Lake(lake), ingest["run_id"], evaluated["run_id"])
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
