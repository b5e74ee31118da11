"""Lots stay apart (issue 22.5): unique lot names, a re-ingest under another name refused, queries that
never merge two lots, and ``cyclo show`` of a serial that several lots hold."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake
from pipelines.lake.queries import run_query

from fault_lot import BIG_PIN_REDUCER, make_fault_lot

runner = CliRunner()
CSV_LOT = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection" / "csv"


def cli(*args, code=0):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == code, r.output
    return r


def _lots(lake: Path) -> dict[str, str]:
    runs = Lake(lake).runs(kind="ingest")
    return {json.loads(p)["lot"]: r for r, p in zip(runs["run_id"], runs["parameters_json"])}


@pytest.fixture(scope="module")
def two_lots(tmp_path_factory):
    """Lot A (folder csv) and the faulty copy, also in a folder called csv, ingested with --force and no --lot."""
    root = tmp_path_factory.mktemp("lots")
    lake = root / "lake"
    cli("ingest", CSV_LOT, "-c", CSV_LOT / "cyclo.toml", "--lake", lake)
    make_fault_lot(root / "c" / "csv")
    second = cli("ingest", root / "c" / "csv", "-c", root / "c" / "csv" / "cyclo.toml", "--lake", lake, "--force")
    return root, lake, second.output


def test_a_taken_folder_name_becomes_name_2_and_says_so(two_lots):
    root, lake, output = two_lots
    assert set(_lots(lake)) == {"csv", "csv-2"}
    assert "ingested lot csv-2" in output
    assert "lot named 'csv-2': 'csv' is the name of another lot in this lake" in output


def test_a_given_lot_name_that_another_lot_carries_is_refused(two_lots):
    root, lake, _ = two_lots
    before = Lake(lake).runs().height
    r = cli("ingest", root / "c" / "csv", "-c", root / "c" / "csv" / "cyclo.toml", "--lake", lake, "--force",
            "--lot", "csv", code=2)
    assert r.output.startswith("error: lot name 'csv' is already the name of ingest run ")
    assert len(r.output.strip().splitlines()) == 1 and Lake(lake).runs().height == before


def test_show_of_a_serial_in_several_lots_lists_them_and_takes_lot(two_lots):
    root, lake, _ = two_lots
    lots = _lots(lake)
    shown = cli("show", BIG_PIN_REDUCER, "--lake", lake).output
    assert f"this serial is in 2 runs: lot 'csv-2' (run {lots['csv-2']}), lot 'csv' (run {lots['csv']})" in shown
    assert shown.splitlines()[0].startswith(f"reducer {BIG_PIN_REDUCER}, lot csv-2")
    picked = cli("show", BIG_PIN_REDUCER, "--lake", lake, "--lot", "csv").output
    assert picked.splitlines()[0].startswith(f"reducer {BIG_PIN_REDUCER}, lot csv (")
    by_run = json.loads(cli("show", BIG_PIN_REDUCER, "--lake", lake, "--lot", lots["csv"], "--json").stdout)
    assert by_run["sample_run_id"] == lots["csv"] and len(by_run["held_by"]) == 2
    missing = cli("show", BIG_PIN_REDUCER, "--lake", lake, "--lot", "nope", code=2).output
    assert f"not in lot 'nope'; it is in lot 'csv-2'" in missing
    case = root / "g7.json"
    cli("export-case", BIG_PIN_REDUCER, "--lake", lake, "--lot", "csv", "-o", case)
    assert json.loads(case.read_text())["name"] == BIG_PIN_REDUCER


def test_failure_weeks_never_merge_two_lots_of_one_name(tmp_path, monkeypatch):
    """A lake written before names were unique may hold two lots called csv: counted apart, by ingest run."""
    from pipelines.jobs.ingest import lake_io

    lake = tmp_path / "lake"
    make_fault_lot(tmp_path / "c" / "csv")
    a = json.loads(cli("ingest", CSV_LOT, "-c", CSV_LOT / "cyclo.toml", "--lake", lake, "--json").stdout)["run_id"]
    monkeypatch.setattr(lake_io, "lot_names", lambda *_: {})  # the older cyclo: no uniqueness
    c = json.loads(cli("ingest", tmp_path / "c" / "csv", "-c", tmp_path / "c" / "csv" / "cyclo.toml", "--lake", lake,
                       "--force", "--json").stdout)["run_id"]
    assert list(_lots(lake)) == ["csv"]
    for run in (a, c):
        cli("evaluate", run, "--lake", lake, "--step-deg", "30", "--maxima", "grid")
    weeks = run_query(Lake(lake), "failure_weeks", {"lot": "csv"})
    assert weeks.height == 2 and set(weeks["ingest_run_id"]) == {a, c}
    by_run = dict(zip(weeks["ingest_run_id"], weeks["n_reducers"]))
    assert by_run == {a: 20, c: 20}
    failures = dict(zip(weeks["ingest_run_id"], weeks["n_failures"]))
    assert failures[a] == 0 and failures[c] >= 2
