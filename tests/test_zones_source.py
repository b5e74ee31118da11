"""Which zones judged the parts (issue 22.4), and a lot name that is not applied (22.5), said everywhere."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pipelines.cli import app

runner = CliRunner()
CSV_LOT = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection" / "csv"


def cli(*args, code=0):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == code, r.output
    return r


def _without_tolerances(tmp_path: Path) -> Path:
    lot = tmp_path / "plain"
    shutil.copytree(CSV_LOT, lot)
    text = (lot / "cyclo.toml").read_text()
    (lot / "cyclo.toml").write_text(text[: text.index("# The zones that judge")])
    return lot


@pytest.mark.parametrize("with_zones", [True, False])
def test_ingest_evaluate_show_and_report_name_the_source_of_the_zones(tmp_path, with_zones):
    lot = CSV_LOT if with_zones else _without_tolerances(tmp_path)
    lake = tmp_path / "lake"
    expected = f"{lot / 'cyclo.toml'} [tolerances]" if with_zones else "defaults (thesis Table 4-3"
    ingested = cli("ingest", lot, "-c", lot / "cyclo.toml", "--lake", lake)
    assert f"parts judged against the tolerance zones of: {expected}" in ingested.output
    run = json.loads(cli("ingest", lot, "-c", lot / "cyclo.toml", "--lake", lake, "--json").stdout)["run_id"]
    evaluated = cli("evaluate", run, "--lake", lake, "--step-deg", "30", "--maxima", "grid", "--run-id", "ev")
    assert f"parts judged against the tolerance zones of: {expected}" in evaluated.output
    assert f"zones from: {expected}" in cli("show", "G-A001", "--lake", lake).output
    assert json.loads(cli("show", "G-A001", "--lake", lake, "--json").stdout)["zones_source"].startswith(expected)
    page = Path(json.loads(cli("report", "ev", "--lake", lake, "-o", tmp_path / "r", "--json").stdout)["html"]).read_text()
    assert "parts judged against the zones of" in page and expected.split(" (")[0] in page
    assert "Pareto of out-of-zone features" in page


def test_a_lot_name_on_an_already_ingested_lot_is_refused(tmp_path):
    """Issue 22.5: a re-ingest under another lot name is refused (exit 2, nothing written), not a quiet no-op."""
    lake = tmp_path / "lake"
    cli("ingest", CSV_LOT, "-c", CSV_LOT / "cyclo.toml", "--lake", lake)
    again = cli("ingest", CSV_LOT, "-c", CSV_LOT / "cyclo.toml", "--lake", lake, "--lot", "A-2024-03", code=2)
    assert again.output.startswith("error: these files are already ingested as run ") and "lot 'csv'" in again.output
    assert "the lot name 'A-2024-03' is not applied and nothing was written" in again.output
    assert len(again.output.strip().splitlines()) == 1
    same = cli("ingest", CSV_LOT, "-c", CSV_LOT / "cyclo.toml", "--lake", lake, "--lot", "csv")  # its own name: a no-op
    assert "already ingested" in same.output
    from pipelines.lake import Lake

    assert Lake(lake).runs(kind="ingest").height == 1
