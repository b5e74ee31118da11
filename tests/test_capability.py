"""One-sided capability of max KE / max backlash (upper limit only): Ppk with the overall σ, Cpk with
the σ pooled within weeks of measurement, no Cp; flagged below 1.33."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake

runner = CliRunner()
EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection" / "csv"


def cli(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def two_weeks(tmp_path_factory):
    """The example lot A with reducers 11-20 measured a week after reducers 1-10, evaluated."""
    root = tmp_path_factory.mktemp("cap")
    lot = root / "lot"
    shutil.copytree(EXAMPLE, lot)
    rings = (lot / "rings.csv").read_text().replace("2024-03-05T", "2024-03-12T")
    (lot / "rings.csv").write_text(rings)
    r = cli("ingest", lot, "-c", lot / "cyclo.toml", "--lake", root / "lake", "--json")
    assert r.exit_code == 0, r.output
    ingest = json.loads(r.stdout)["run_id"]
    assert cli("evaluate", ingest, "--lake", root / "lake", "--run-id", "ev", "--step-deg", "5").exit_code == 0
    row = json.loads(cli("query", "reliability", "--lake", root / "lake", "-f", "json").stdout)[0]
    return Lake(root / "lake"), row


def test_no_cp_with_an_invented_lower_limit(two_weeks):
    _, row = two_weeks
    assert not any(k.startswith("cp_") for k in row)


def test_ppk_uses_the_overall_sd_and_cpk_the_sd_within_weeks(two_weeks):
    lake, row = two_weeks
    res = lake.read("results", "ev").sort("sample_index")
    for mode, col, limit in (("ke", "max_ke_arcsec", 150.0), ("backlash", "max_backlash_arcsec", 500.0)):
        x = res[col].to_numpy()
        assert row[f"ppk_{mode}"] == pytest.approx((limit - x.mean()) / (3 * x.std(ddof=1)), rel=1e-12)
        first, second = x[:10], x[10:]  # G-A001..010 measured in one week, G-A011..020 the next
        within = np.sqrt((9 * first.var(ddof=1) + 9 * second.var(ddof=1)) / 18)
        assert row[f"cpk_{mode}"] == pytest.approx((limit - x.mean()) / (3 * within), rel=1e-12)
        assert row[f"is_{mode}_capable"] == (row[f"cpk_{mode}"] >= 1.33)


def test_cpk_is_null_without_two_subgroups(tmp_path):
    r = cli("ingest", EXAMPLE.parent / "aqdef", "-c", EXAMPLE.parent / "aqdef" / "cyclo.toml", "--lake",
            tmp_path / "lake", "--json")
    ingest = json.loads(r.stdout)["run_id"]
    assert cli("evaluate", ingest, "--lake", tmp_path / "lake", "--step-deg", "5").exit_code == 0
    row = json.loads(cli("query", "reliability", "--lake", tmp_path / "lake", "-f", "json").stdout)[0]
    assert row["cpk_ke"] is None and row["ppk_ke"] is not None
