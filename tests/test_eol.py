"""End-of-line test results: read with checks, stored, compared with the predictions of the same serials."""
import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.jobs.eol import read_eol_csv
from pipelines.jobs.ingest.problems import IngestError
from pipelines.lake import Lake

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection" / "csv"


def _cli(*args, code=0):
    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == code, result.output
    return result


def test_predicted_vs_measured_bias_and_spread(tmp_path):
    lot = tmp_path / "lot"
    shutil.copytree(EXAMPLE, lot)
    lake = tmp_path / "lake"
    ingest = json.loads(_cli("ingest", lot, "-c", lot / "cyclo.toml", "--lake", lake, "--json").stdout)["run_id"]
    evaluated = json.loads(_cli("evaluate", ingest, "--lake", lake, "--step-deg", "30", "--json").stdout)["run_id"]
    results = Lake(lake).read("results", evaluated).sort("serial")
    lines = ["reducer_serial,max_ke_arcmin,max_backlash_arcsec,test_rig,tested_at"]
    for i, (serial, ke, bl) in enumerate(zip(results["serial"], results["max_ke_arcsec"], results["max_backlash_arcsec"])):
        # the rig reads 3″ more KE and ±1″ of backlash noise
        lines.append(f"{serial},{(ke + 3.0) / 60.0:.8f},{bl + (1.0 if i % 2 else -1.0):.6f},rig-2,2026-12-01T10:00:00Z")
    eol = tmp_path / "eol.csv"
    eol.write_text("\n".join(lines) + "\n")
    page = tmp_path / "pvm.html"
    summary = json.loads(_cli("eol", eol, "--lake", lake, "--report", page, "--json").stdout)
    assert summary["n_compared"] == results.height == summary["reducers"]
    # issue 22.6: the keys of ingest's and evaluate's --json (status, run_id), all documented in -h
    assert set(summary) == {"status", "run_id", "reducers", "n_compared", "max_ke_bias_arcsec",
                            "max_ke_spread_arcsec", "max_backlash_bias_arcsec", "max_backlash_spread_arcsec", "report"}
    assert summary["status"] == "stored" and summary["run_id"].startswith("eol-")
    help_text = " ".join(_cli("eol", "--help").stdout.split())
    assert all(key in help_text for key in summary)
    assert summary["max_ke_bias_arcsec"] == pytest.approx(3.0, abs=1e-5)
    assert summary["max_ke_spread_arcsec"] == pytest.approx(0.0, abs=1e-5)
    assert summary["max_backlash_bias_arcsec"] == pytest.approx(0.0, abs=0.11)
    assert summary["max_backlash_spread_arcsec"] == pytest.approx(1.0, abs=0.05)
    text = page.read_text()
    assert "data:image/png;base64," in text and "G-A001" in text
    # issue 22.8: readable headings (no raw column names), statistics as a table (no raw JSON), the source runs,
    # the limits, a table that scrolls rather than being cut off
    assert "predicted_max_ke_arcsec" not in text and "KE measured − pred." not in text
    assert "KE meas. − pred. ″" in text and "<th>reducer</th>" in text
    assert "max_ke_bias_arcsec" not in text and "max KE: bias (mean measured − predicted)" in text
    assert f"<th>predictions: results run</th><td>{evaluated}</td>" in text
    assert "limits (of the predictions)</th><td>KE 150″, backlash 500″" in text
    assert '<div style="overflow-x: auto"><table>' in text


@pytest.mark.parametrize("body, words", [
    ("reducer_serial,max_ke_mm,max_backlash_arcsec,test_rig,tested_at\nG-1,1,2,r,2026-01-01", "length unit"),
    ("reducer_serial,max_ke_arcsec,max_backlash_arcsec,test_rig,tested_at\nG-1,NaN,2,r,2026-01-01", "not a measured value"),
    ("reducer_serial,max_ke_arcsec,max_backlash_arcsec,test_rig,tested_at\nG-1,1,2,r,2026-01-01\nG-1,1,2,r,2026-01-02",
     "tested twice"),
    ("reducer_serial,max_ke_arcsec,max_backlash_arcsec,test_rig,tested_at\nG-1,1,2,r,yesterday", "date and time"),
    ("reducer_serial,max_ke_arcsec,test_rig,tested_at\nG-1,1,r,2026-01-01", "missing column max_backlash_<unit>"),
])
def test_malformed_eol_files_name_file_line_and_field(tmp_path, body, words):
    path = tmp_path / "eol.csv"
    path.write_text(body + "\n")
    with pytest.raises(IngestError, match=words) as info:
        read_eol_csv([path])
    assert "eol.csv" in str(info.value)
