"""Every page kind that `./run main` and README's quality-engineer sequences write, rendered in headless
Chromium at 1280 px (issue 22): index, a lot page (the planted-fault lot), a two-disk lot page, a Monte
Carlo page, the recommendation page of an optimize run with several verifications, the
predicted-vs-measured page. Each: no console message or error, no missing file, no horizontal overflow,
its sections present, no character the fonts lack (the position sign ⌖ is drawn as SVG). Screenshots
go to $CYCLO_SCREENSHOTS (if set) to look at."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from typer.testing import CliRunner

from browser import browser, page_problems
from fault_lot import make_fault_lot
from pipelines.cli import app
from pipelines.lake import Lake

pytestmark = pytest.mark.skipif(browser() is None, reason="no headless Chromium installed "
                                "(apt-get install chromium-headless-shell; .ci/run installs it)")
runner = CliRunner()
EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples"
TINY = ["--set", "optimize.max_failure_rate=0.1", "--evaluations", "25",
        "--set", "optimize_bounds.D_A=[0.01,0.02]", "--set", "optimize_bounds.Fp=[0.01,0.02]",
        "--set", "optimize_bounds.A_Rrp=[0.001,0.004]"]


def cli(*args, codes=(0,)):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code in codes, r.output
    return r.stdout


def _run_id(stdout: str) -> str:
    return json.loads(stdout)["run_id"]


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    root = tmp_path_factory.mktemp("pages")
    lake, out = root / "lake", root / "reports"
    kinds = {}
    make_fault_lot(root / "lot-c")
    lot = _run_id(cli("ingest", root / "lot-c", "-c", root / "lot-c" / "cyclo.toml", "--lot", "C-faulty",
                      "--lake", lake, "--json"))
    ev = _run_id(cli("evaluate", lot, "--lake", lake, "--json", "--step-deg", "10"))
    cli("report", ev, "--lake", lake, "-o", out)
    kinds[ev] = "lot"
    results = Lake(lake).read("results", ev).sort("serial")
    lines = ["reducer_serial,max_ke_arcsec,max_backlash_arcsec,test_rig,tested_at"]
    for i, (serial, ke, bl) in enumerate(zip(results["serial"], results["max_ke_arcsec"],
                                             results["max_backlash_arcsec"])):
        if ke is not None and bl is not None:
            lines.append(f"{serial},{ke + 2.0:.4f},{bl + (1.0 if i % 2 else -1.0):.4f},rig-2,2026-12-01T10:00:00Z")
    (root / "eol.csv").write_text("\n".join(lines) + "\n")
    cli("eol", root / "eol.csv", "--report", out / "predicted-vs-measured.html", "--lake", lake)
    two = EXAMPLES / "inspection" / "two_disk"
    lot2 = _run_id(cli("ingest", two, "-c", two / "cyclo.toml", "--lake", lake, "--json"))
    ev2 = _run_id(cli("evaluate", lot2, "--lake", lake, "--json", "--step-deg", "30", "--maxima", "grid"))
    cli("report", ev2, "--lake", lake, "-o", out)
    kinds[ev2] = "two-disk"
    mc = cli("sample", "-c", EXAMPLES / "thesis-class1-set1.toml", "--samples", "40", "--lake", lake).split()[0].rstrip(":")
    ev3 = _run_id(cli("evaluate", mc, "--lake", lake, "--json"))
    cli("report", ev3, "--lake", lake, "-o", out)
    kinds[ev3] = "monte-carlo"
    opt = _run_id(cli("optimize", *TINY, "--lake", lake, "--json"))
    for _ in range(2):
        cli("verify", opt, "--lake", lake, codes=(0, 3))
    cli("report", opt, "--lake", lake, "-o", out)
    kinds[opt] = "recommendation"
    listing = [(out / "index.html", "index"), (out / "predicted-vs-measured.html", "predicted-vs-measured")]
    return out, listing + [(out / run / "report.html", kind) for run, kind in kinds.items()]


def test_every_page_kind_fits_1280_px_with_its_sections(pages):
    out, listing = pages
    shots = os.environ.get("CYCLO_SCREENSHOTS")
    problems = {}
    for page, kind in listing:
        shot = Path(shots) / f"{kind}.png" if shots else None
        got = page_problems(page, kind, shot)
        if got:
            problems[f"{kind} ({page.relative_to(out)})"] = got
    assert problems == {}


def test_the_index_links_every_report_page(pages):
    out, listing = pages
    index = (out / "index.html").read_text()
    for page, kind in listing:
        if kind != "index":
            assert f'href="{page.relative_to(out).as_posix()}"' in index, kind
    # each under its own heading (the predicted-vs-measured page was listed under Monte Carlo runs)
    assert '<h2>End-of-line tests</h2><ul><li><a href="predicted-vs-measured.html">' in index
    for heading in ("Inspection lots", "Monte Carlo runs", "Optimisation"):
        assert f"<h2>{heading}</h2>" in index
