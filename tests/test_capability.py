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


def test_imr_limits_are_the_standard_ones():
    from pipelines.views.control_chart import imr_limits

    x = np.array([10.0, 12.0, 11.0, 15.0, 9.0])
    lim = imr_limits(x)
    mr_bar = (2 + 1 + 4 + 6) / 4
    assert lim.centre == pytest.approx(11.4) and lim.mr_centre == pytest.approx(mr_bar)
    assert lim.upper == pytest.approx(11.4 + 3 * mr_bar / 1.128) and lim.lower == pytest.approx(11.4 - 2.6596 * mr_bar, rel=1e-4)
    assert lim.mr_upper == pytest.approx(3.267 * mr_bar)
    assert list(lim.out_of_control(np.array([11.0, 11.4 + 3 * mr_bar]))) == [1]
    with pytest.raises(ValueError):
        imr_limits([1.0])


def test_report_of_a_lot_embeds_the_imr_chart(two_weeks, tmp_path):
    lake, _ = two_weeks
    r = cli("report", "ev", "--lake", lake.root, "-o", tmp_path, "--json")
    assert r.exit_code == 0, r.output
    page = Path(json.loads(r.stdout)["html"]).read_text()
    assert "Control charts (I-MR)" in page and 'alt="I-MR chart" src="data:image/png;base64,' in page
    assert "in order of measurement" in page
