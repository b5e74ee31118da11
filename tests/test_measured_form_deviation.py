"""Form deviation against failures (queries/form_deviation.sql, pipelines/jobs/form_deviation.py) on the
bundled SYNTHETIC traced lot: the query equals a direct registration of the traces, the report shows
the section only for runs with measured profiles, and `cyclo sensitivity --form-deviation` prints it."""
import json
import math
from pathlib import Path

import numpy as np
import polars as pl
import pytest
from typer.testing import CliRunner

from browser import browser, render
from engine import Design, Modification
from engine.registration import register
from pipelines.cli import app
from pipelines.jobs.form_deviation import form_deviation
from pipelines.jobs.ingest.traces import load_traces
from pipelines.lake import Lake

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection"
DESIGN, MOD = Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1), Modification(0.02, 0.03)


def _cli(*args, code=0):
    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == code, result.output
    return result


@pytest.fixture(scope="module")
def lakes(tmp_path_factory):
    """(lake, evaluate run) of the csv lot with the traces, and of the csv lot alone."""
    out = {}
    for name, files in (("traced", [EXAMPLE / "csv", EXAMPLE / "traced" / "traces.csv"]), ("plain", [EXAMPLE / "csv"])):
        root = tmp_path_factory.mktemp(name)
        ingest = json.loads(_cli("ingest", *files, "-c", EXAMPLE / "csv" / "cyclo.toml", "--lake", root,
                                 "--json").stdout)
        evaluated = json.loads(_cli("evaluate", ingest["run_id"], "--lake", root, "--step-deg", "10", "--maxima",
                                    "grid", "--json").stdout)
        out[name] = (Lake(root), evaluated["run_id"], root)
    return out


def test_query_equals_a_direct_registration_of_the_traces(lakes):
    lake, run, _ = lakes["traced"]
    got = form_deviation(lake, run)
    frame, _ = load_traces([EXAMPLE / "traced" / "traces.csv"], DESIGN, MOD)
    assert sorted(got["disk_serial"]) == sorted(frame["disk_serial"].unique())
    results = lake.read("results", run)
    disks = lake.read("assemblies", lake.read("results", run)["sample_run_id"][0]).filter(pl.col("part_kind") == "disk")
    for row in got.iter_rows(named=True):
        rows = frame.filter(pl.col("disk_serial") == row["disk_serial"])
        teeth = [rows.filter(pl.col("tooth") == k).select("x_mm", "y_mm").to_numpy() for k in range(1, 11)]
        fit = register(teeth, DESIGN, MOD)
        assert row["max_form_pv_um"] == pytest.approx(fit.form_pv_um.max(), abs=1e-9)
        assert row["max_form_rms_um"] == pytest.approx(fit.form_rms_um.max(), abs=1e-9)
        assert row["worst_tooth"] == int(np.argmax(fit.form_pv_um)) + 1
        assert row["registered_D_A_um"] == pytest.approx(fit.D_A_mm * 1e3, abs=1e-9)
        assert row["registered_Fp_um"] == pytest.approx(fit.Fp_mm * 1e3, abs=1e-9)
        assert row["centre_offset_um"] == pytest.approx(math.hypot(*fit.centre_mm) * 1e3, abs=1e-9)
        index = disks.filter(pl.col("part_serial") == row["disk_serial"])["sample_index"][0]
        r = results.filter(pl.col("sample_index") == index).row(0, named=True)
        assert row["serial"] == r["serial"] and row["sample_index"] == index
        assert row["max_ke_arcsec"] == r["max_ke_arcsec"] and row["max_backlash_arcsec"] == r["max_backlash_arcsec"]
        assert row["ke_margin_arcsec"] == pytest.approx(r["ke_limit_arcsec"] - r["max_ke_arcsec"])
        assert row["backlash_margin_arcsec"] == pytest.approx(r["backlash_limit_arcsec"] - r["max_backlash_arcsec"])
        assert row["is_failure"] == (r["is_ke_failure"] or r["is_backlash_failure"])
    # worst form first; the generator's planted waviness (PLANTED) is what the view puts on top
    assert got["max_form_pv_um"].to_list() == sorted(got["max_form_pv_um"], reverse=True)
    assert set(got["disk_serial"][:2]) == {"D-A04", "D-A08"} and got["max_form_pv_um"][2] < 2.0


def test_report_has_the_section_only_for_runs_with_measured_profiles(lakes, tmp_path):
    pages = {}
    for name, (_, run, root) in lakes.items():
        summary = json.loads(_cli("report", run, "--lake", root, "--out", tmp_path / name, "--json").stdout)
        pages[name] = (Path(summary["html"]).read_text(), Path(summary["html"]).parent)
    page, folder = pages["traced"]
    assert 'id="form-deviation"' in page and "Worst disks by form deviation" in page
    assert "D-A08" in page and (folder / "form_deviation.png").is_file()
    page, folder = pages["plain"]
    assert 'id="form-deviation"' not in page and not (folder / "form_deviation.png").exists()
    if browser() is not None:  # the page renders: no error, every image (the scatter too) decodes
        seen = render(pages["traced"][1] / "report.html")
        assert not seen["errors"] and not seen["missing"], seen
        assert seen["images"] and all(i["ok"] for i in seen["images"]), seen["images"]


def test_sensitivity_prints_the_view_and_refuses_a_run_without_traces(lakes):
    lake, run, root = lakes["traced"]
    summary = json.loads(_cli("sensitivity", "--form-deviation", run, "--lake", root, "--json").stdout)
    rows = summary["form_deviation"]["reducers"]
    assert [r["disk_serial"] for r in rows] == form_deviation(lake, run)["disk_serial"].to_list()
    assert summary["form_deviation"]["correlations"]["r_max_ke_arcsec_max_form_pv_um"] > 0.5
    text = _cli("sensitivity", "--form-deviation", run, "--lake", root).stdout
    assert "worst form first" in text and "D-A04" in text
    _, plain_run, plain_root = lakes["plain"]
    result = _cli("sensitivity", "--form-deviation", plain_run, "--lake", plain_root, code=2)
    assert "--form-deviation" in result.output and "measured trace" in result.output
    result = _cli("sensitivity", "--form-deviation", "no-such-run", "--lake", root, code=2)
    assert "--form-deviation" in result.output and "no-such-run" in result.output
