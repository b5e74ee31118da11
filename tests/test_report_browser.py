"""Every report page, rendered in a real headless Chromium: no console message, no error, no missing
file, every image decoded, one self-contained file (images inline), the verdict where there is one;
screenshots go to $CYCLO_SCREENSHOTS (if set) to look at."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from typer.testing import CliRunner

from browser import browser, render
from fault_lot import make_fault_lot
from pipelines.cli import app

pytestmark = pytest.mark.skipif(browser() is None, reason="no headless Chromium installed "
                                "(apt-get install chromium-headless-shell; .ci/run installs it)")
runner = CliRunner()
EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples"


def cli(*args):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == 0, r.output
    return r.stdout


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    """A report directory with a failing lot, a passing lot, a Monte Carlo run and a sensitivity page."""
    root = tmp_path_factory.mktemp("browser")
    lake, out = root / "lake", root / "reports"
    make_fault_lot(root / "lot-c")
    for lot, name in ((root / "lot-c", "C-faulty"), (EXAMPLES / "inspection" / "aqdef", None)):
        run = json.loads(cli("ingest", lot, "-c", lot / "cyclo.toml", "--lake", lake, "--json",
                             *(["--lot", name] if name else [])))["run_id"]
        ev = json.loads(cli("evaluate", run, "--lake", lake, "--json", "--step-deg", "5"))["run_id"]
        cli("report", ev, "--lake", lake, "-o", out)
    mc = cli("sample", "-c", EXAMPLES / "thesis-class1-set1.toml", "--samples", "40", "--lake", lake).split()[0].rstrip(":")
    ev = json.loads(cli("evaluate", mc, "--lake", lake, "--json"))["run_id"]
    cli("report", ev, "--lake", lake, "-o", out)
    cli("sensitivity", "--thesis", "pin_radius", "--lake", lake, "--report", out)
    return out


def _pages(out: Path) -> list[Path]:
    return [out / "index.html", *sorted(out.glob("*/report.html")), out / "sensitivity.html"]


def test_index_links_every_page(reports):
    index = (reports / "index.html").read_text()
    for page in _pages(reports)[1:]:
        assert f'href="{page.relative_to(reports).as_posix()}"' in index, page


def test_every_page_renders_cleanly_in_chromium(reports):
    shots = os.environ.get("CYCLO_SCREENSHOTS")
    for page in _pages(reports):
        shot = Path(shots) / f"{page.parent.name}-{page.stem}.png" if shots else None
        got = render(page, shot)
        where = page.relative_to(reports)
        assert got["console"] == [] and got["errors"] == [], (where, got)
        assert got["missing"] == [], (where, got["missing"])
        assert all(i["ok"] for i in got["images"]), (where, got["images"])
        if page.name != "index.html":
            assert got["images"] and all(i["src"].startswith("data:image/png;base64,") for i in got["images"]), where
        if page.name == "report.html":
            assert got["verdict"], where


def test_the_failing_lot_page_says_fail(reports):
    page = next(p for p in reports.glob("*/report.html") if "C-faulty" in p.read_text())
    assert "<strong>FAIL</strong>: 3 of 20 reducers fail" in page.read_text()
