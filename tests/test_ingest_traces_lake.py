"""Trace files beside the inspection files: stored, registered, and the traced reducers evaluated on them."""
import json
import shutil
from pathlib import Path

import numpy as np
import polars as pl
from typer.testing import CliRunner

from engine import Design, Modification
from engine.geometry import tooth_angles
from engine.measured_profile import synthetic_trace
from pipelines.cli import app
from pipelines.lake import Lake
from pipelines.lake.layout import with_one_disk_columns
from pipelines.jobs.ingest.traces import write_trace_csv

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection" / "csv"
DESIGN, MOD = Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1), Modification(0.02, 0.03)


def _cli(*args):
    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def _lot(tmp_path, traced: bool) -> Path:
    d = tmp_path / ("traced" if traced else "plain")
    shutil.copytree(EXAMPLE, d)
    if traced:
        # D-A01 keeps its disks row; D-A02 is measured by its trace alone
        write_trace_csv(d / "traces.csv", {
            "D-A01": synthetic_trace(DESIGN, MOD, D_A=0.0032, Fp=-0.0019, points_per_tooth=200),
            "D-A02": synthetic_trace(DESIGN, MOD, D_A=0.0010, Fp=0.0007, points_per_tooth=200),
        }, unit="um")
        disks = d / "disks.csv"
        disks.write_text("".join(ln for ln in disks.read_text().splitlines(True) if not ln.startswith("D-A02,")))
    return d


def test_traced_disks_are_stored_registered_and_evaluated_on_their_trace(tmp_path):
    plain, traced = _lot(tmp_path, False), _lot(tmp_path, True)
    runs = {}
    for name, d in (("plain", plain), ("traced", traced)):
        lake = tmp_path / f"lake-{name}"
        ingest = _cli("ingest", d, "-c", d / "cyclo.toml", "--lake", lake, "--json")
        evaluated = _cli("evaluate", ingest["run_id"], "--lake", lake, "--step-deg", "10", "--maxima", "grid", "--json")
        runs[name] = (Lake(lake), ingest["run_id"], evaluated["run_id"])
    lake, ingest_run, eval_run = runs["traced"]
    traces = lake.read("disk_traces", ingest_run)
    assert sorted(traces["disk_serial"].unique()) == ["D-A01", "D-A02"] and traces.height == 2 * 10 * 200
    samples = with_one_disk_columns(lake.read("samples", ingest_run).sort("sample_index"))
    disks = lake.read("assemblies", ingest_run).filter(pl.col("part_kind") == "disk").sort("sample_index")
    row = disks["part_serial"].to_list().index("D-A02")
    # the trace-only disk's D_A and pitch are its registration's
    assert abs(samples["profile_generating_eccentricity_mm"][row] - (1.1 + 0.0010)) < 1e-6
    np.testing.assert_allclose(samples["tooth_angle_rad"][row].to_numpy(),
                               tooth_angles(10, 0.0007, 30.0, 3.0)[0], atol=1e-7 / 27.0)
    models = lake.read("result_profiles", eval_run).sort("sample_index")
    measured = set(models.filter(pl.col("profile_model") == "measured")["sample_index"])
    assert measured == {int(disks["sample_index"][i]) for i, s in enumerate(disks["part_serial"]) if s in ("D-A01", "D-A02")}
    assert models.height == samples.height
    got = lake.read("results", eval_run).sort("sample_index")
    plain_lake, _, plain_eval = runs["plain"]
    ref = plain_lake.read("results", plain_eval).sort("sample_index")
    for column in ("max_ke_arcsec", "max_backlash_arcsec"):
        np.testing.assert_allclose(got[column].to_numpy(), ref[column].to_numpy(), rtol=0, atol=0.05)


def test_results_say_how_each_maximum_was_obtained(tmp_path):
    """Refined maxima by default, on measured traces too; --maxima grid gives grid maxima to every row."""
    lake, d = tmp_path / "lake", _lot(tmp_path, True)
    ingest = _cli("ingest", d, "-c", d / "cyclo.toml", "--lake", lake, "--json")
    by_method = {}
    for maxima in ("refined", "grid"):
        evaluated = _cli("evaluate", ingest["run_id"], "--lake", lake, "--step-deg", "10", "--maxima", maxima,
                         "--json")
        got = Lake(lake).read("results", evaluated["run_id"]).sort("sample_index")
        models = Lake(lake).read("result_profiles", evaluated["run_id"]).sort("sample_index")
        measured = models["profile_model"].to_numpy() == "measured"
        assert measured.any() and not measured.all()
        assert set(got["maxima_method"]) == {"refined" if maxima == "refined" else "grid 10°"}
        by_method[maxima] = (got, measured)
    (refined, measured), (grid, _) = by_method["refined"], by_method["grid"]
    # a supremum over every input angle is at least the maximum over the 10° grid, on the traces too
    for column in ("max_ke_arcsec", "max_backlash_arcsec"):
        r, g = refined[column].to_numpy()[measured], grid[column].to_numpy()[measured]
        assert (r >= g - 1e-9).all() and (r > g + 0.01).any()
