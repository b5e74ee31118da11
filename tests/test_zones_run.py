"""``cyclo evaluate --zones RUN``: a lot judged against a recommendation's zones (issue 22.4), said by
evaluate, show and report; refused for a run that recommends nothing for this design."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pipelines.cli import app

runner = CliRunner()
CSV_LOT = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection" / "csv"
#: a three-point optimisation whose whole box is feasible: zones 2-3 µm, tighter than the lot's own
TINY = ("[design]\nnc = 10\nRp = 30.0\nRrp = 3.0\ne = 1.1\n[modification]\ndRp = 0.02\ndRrp = 0.03\n"
        "[limits]\nke_arcsec = 600.0\nbacklash_arcsec = 3000.0\n"
        "[optimize]\nevaluations = 3\nmax_failure_rate = 0.1\nverify = false\n[optimize_bounds]\n"
        + "".join(f"{k} = [0.001, 0.004]\n" for k in ("A_Rrp", "A_Rp", "Re", "D_A", "Fp", "A_A")))


def cli(*args, code=0):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == code, r.output
    return r


@pytest.fixture(scope="module")
def lake(tmp_path_factory):
    root = tmp_path_factory.mktemp("zones")
    (root / "opt.toml").write_text(TINY)
    lake = root / "lake"
    cli("optimize", "-c", root / "opt.toml", "--lake", lake, "--run-id", "opt")
    cli("ingest", CSV_LOT, "-c", CSV_LOT / "cyclo.toml", "--lake", lake, "--run-id", "lot")
    return lake


def test_evaluate_show_and_report_judge_against_the_recommendation(lake, tmp_path):
    from pipelines.lake import Lake

    own = cli("evaluate", "lot", "--lake", lake, "--step-deg", "30", "--maxima", "grid", "--run-id", "ev-own",
              "--json").stdout
    theirs = cli("evaluate", "lot", "--lake", lake, "--step-deg", "30", "--maxima", "grid", "--run-id", "ev-opt",
                 "--zones", "opt").output
    said = "the recommendation of optimize run opt"
    assert f"parts judged against the tolerance zones of: {said}" in theirs
    assert Lake(lake).run_info("ev-opt")["parameters"]["zones_run"] == "opt"
    assert json.loads(own)["zones_source"].startswith(str(CSV_LOT / "cyclo.toml"))
    shown = cli("show", "G-A001", "--lake", lake).output  # the newest evaluation: ev-opt
    assert f"zones from: {said}" in shown
    zone = Lake(lake).read("optimize_results", "opt")["tz_A_Rp_mm"][0]
    assert zone * 1e3 / 2 != 0.75 and f"±{zone * 1e3 / 2:.2f} (A_Rp)" in shown  # the lot's own: ±0.75
    page = Path(json.loads(cli("report", "ev-opt", "--lake", lake, "-o", tmp_path / "r", "--json").stdout)["html"])
    assert said in page.read_text()


@pytest.mark.parametrize("zones, words", [("lot", "is a 'ingest' run, not an optimize run"),
                                          ("nope", "no committed run of that id")])
def test_zones_of_a_run_that_recommends_nothing_are_refused(lake, zones, words):
    r = cli("evaluate", "lot", "--lake", lake, "--step-deg", "30", "--zones", zones, code=2)
    assert r.output.startswith(f"error: --zones {zones!r}: ") and words in r.output
