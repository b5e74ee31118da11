"""cyclo export (issue 22.6): the lot workbook, the Pareto of out-of-zone features, AQDEF predictions."""
from __future__ import annotations

import csv
import json
import re
import zipfile
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fault_lot import PITCH_REDUCER, make_fault_lot
from pipelines.cli import app
from pipelines.jobs.ingest.aqdef import read_aqdef
from pipelines.lake import Lake

runner = CliRunner()


def cli(*args, code=0):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == code, r.output
    return r


@pytest.fixture(scope="module")
def lot(tmp_path_factory):
    root = tmp_path_factory.mktemp("export")
    causes = make_fault_lot(root / "lot")
    lake = root / "lake"
    ingest = json.loads(cli("ingest", root / "lot", "-c", root / "lot" / "cyclo.toml", "--lake", lake,
                            "--lot", "C-1", "--json").stdout)["run_id"]
    cli("evaluate", ingest, "--lake", lake, "--run-id", "ev", "--step-deg", "2", "--maxima", "grid")
    return lake, causes


def _sheet_strings(path: Path) -> tuple[list[str], str]:
    with zipfile.ZipFile(path) as z:
        names = re.findall(r'<sheet name="([^"]+)"', z.read("xl/workbook.xml").decode())
        strings = z.read("xl/sharedStrings.xml").decode()
    return names, strings


def test_workbook_has_the_four_sheets_with_the_causes(lot, tmp_path):
    lake, causes = lot
    out = json.loads(cli("export", "ev", "--lake", lake, "--xlsx", tmp_path / "lot.xlsx", "--json").stdout)
    names, strings = _sheet_strings(Path(out["xlsx"]))
    assert names == ["Summary", "Failing", "Out of zone", "Pareto"]
    assert causes[PITCH_REDUCER] in strings and "cause_feature" in strings and "C-1" in strings
    assert not list(tmp_path.glob(".*tmp"))  # written atomically


def test_pareto_counts_the_out_of_zone_features_most_frequent_first(lot, tmp_path):
    lake, _ = lot
    cli("export", "ev", "--lake", lake, "--pareto", tmp_path / "p.csv")
    rows = list(csv.DictReader((tmp_path / "p.csv").open()))
    counts = [int(r["n_outside"]) for r in rows]
    assert rows and counts == sorted(counts, reverse=True)
    assert float(rows[-1]["cumulative_pct"]) == pytest.approx(100.0)
    assert "disk cumulative pitch Fp" in {r["feature"] for r in rows}  # the planted 80 µm Fp disk
    assert all(int(r["n_in_failing"]) <= int(r["n_outside"]) for r in rows)


def test_aqdef_predictions_read_back_with_the_ingest_reader(lot, tmp_path):
    lake, _ = lot
    cli("export", "ev", "--lake", lake, "--aqdef", tmp_path / "pred.dfq")
    parsed = read_aqdef([("pred.dfq", (tmp_path / "pred.dfq").read_bytes())])
    assert list(parsed.problems) == []
    assert parsed.characteristics[1].text("K2002") == "max kinematic error"
    assert parsed.characteristics[2].text("K2111") == "500"
    results = Lake(lake).read("results", "ev").sort("sample_index")
    assert len(parsed.records) == results.height
    first = parsed.records[0]
    assert first.get("K0014", 1).text == results["serial"][0]
    assert float(first.get("K0001", 2).text) == pytest.approx(results["max_backlash_arcsec"][0], abs=1e-4)


@pytest.mark.parametrize("args, message", [
    ((), "at least one of"),
    (("--xlsx", "/nonexistent-dir/x.xlsx"), "does not exist"),
])
def test_bad_export_requests_exit_2_naming_the_problem(lot, args, message):
    lake, _ = lot
    r = cli("export", "ev", "--lake", lake, *args, code=2)
    assert message in r.output and "Traceback" not in r.output


def test_export_of_a_run_that_is_not_an_evaluation_is_refused(lot):
    lake, _ = lot
    ingest = Lake(lake).runs().filter(__import__("polars").col("kind") == "ingest")["run_id"][0]
    r = cli("export", ingest, "--lake", lake, "--pareto", "/tmp/never.csv", code=2)
    assert "not an evaluate run" in r.output
