"""A traced disk's waviness is a cause (issue 22.3): G-A008 and G-A004 of the bundled traced lot fail
from disk form (20.4 and 12.4 µm p-p), not from "no part outside its zone; nearest: pin ..."."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.views.diagnose import explain, part_deviations
from pipelines.lake import Lake

INSPECTION = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection"


def _cli(*args, code=0):
    r = CliRunner().invoke(app, [str(a) for a in args])
    assert r.exit_code == code, r.output
    return r


@pytest.fixture(scope="module")
def traced_lot(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("traced")
    lake = tmp / "lake"
    ingest = json.loads(_cli("ingest", INSPECTION / "csv", INSPECTION / "traced" / "traces.csv",
                             "-c", INSPECTION / "csv" / "cyclo.toml", "--lake", lake, "--json").stdout)["run_id"]
    _cli("evaluate", ingest, "--lake", lake, "--step-deg", "2", "--maxima", "grid", "--run-id", "ev", "--json")
    return Lake(lake), ingest


def test_the_waviness_is_named_as_the_cause_of_g_a008_and_g_a004(traced_lot):
    lake, _ = traced_lot
    items = {i["serial"]: i for i in explain(lake, "ev")}
    for serial, disk, pv in (("G-A008", "D-A08", 20.4), ("G-A004", "D-A04", 12.4)):
        item = items[serial]
        assert item["verdict"] == "FAIL"
        first = item["causes"][0]
        assert (first["part_serial"], first["error"]) == (disk, "form")
        assert first["deviation_um"] == pytest.approx(pv, abs=0.1) and first["zone_half_um"] == pytest.approx(5.0)


def test_form_rows_appear_only_with_the_results_run_and_judge_against_the_form_zone(traced_lot):
    lake, ingest = traced_lot
    without = part_deviations(lake, ingest)
    assert "form" not in without["error"].to_list()
    devs = part_deviations(lake, ingest, results_run="ev")
    form = devs.filter(devs["error"] == "form")
    assert form.height == 10  # D-A01..D-A10 are traced
    outside = sorted(form.filter(form["is_outside_zone"])["part_serial"].to_list())
    assert outside == ["D-A04", "D-A08"]  # the others' ~1 µm p-p lie inside the 5 µm default zone


def test_show_and_the_report_name_the_form(traced_lot, tmp_path):
    lake, _ = traced_lot
    shown = _cli("show", "G-A008", "--lake", lake.root).stdout
    assert "D-A08" in shown and "profile form p-p" in shown and "OUTSIDE" in shown
    page = Path(json.loads(_cli("report", "ev", "--lake", lake.root, "-o", tmp_path, "--json").stdout)["html"]).read_text()
    assert "disk D-A08 profile form p-p (tooth 3, after registration) 20.4 µm, form zone 5.0 µm" in page


def test_a_wider_form_zone_from_the_lot_config_clears_the_cause(tmp_path):
    lot = tmp_path / "csv"
    shutil.copytree(INSPECTION / "csv", lot)
    text = (lot / "cyclo.toml").read_text()
    assert "profile_pv_mm = 0.005" in text
    (lot / "cyclo.toml").write_text(text.replace("profile_pv_mm = 0.005", "profile_pv_mm = 0.025"))
    lake = tmp_path / "lake"
    ingest = json.loads(_cli("ingest", lot, INSPECTION / "traced" / "traces.csv", "-c", lot / "cyclo.toml",
                             "--lake", lake, "--json").stdout)["run_id"]
    _cli("evaluate", ingest, "--lake", lake, "--step-deg", "30", "--maxima", "grid", "--run-id", "ev2", "--json")
    devs = part_deviations(Lake(lake), ingest, results_run="ev2")
    form = devs.filter(devs["error"] == "form")
    assert form.height == 10 and not form["is_outside_zone"].any() and (form["zone_half_um"] == 25.0).all()


def test_the_failing_query_states_a_form_p_p_without_a_sign_against_the_form_zone(traced_lot):
    """`cyclo query failing`'s causes column printed '+20.38 µm (zone 5.00 µm)' for a form p-p: a
    peak-to-peak has no sign and its zone is the whole form zone, as `show` and the report say."""
    lake, _ = traced_lot
    out = _cli("query", "failing", "-p", "run_id=ev", "--lake", lake.root, "-f", "csv").stdout
    line = next(x for x in out.splitlines() if "G-A008" in x)
    assert "profile form p-p (tooth 3, after registration) 20.38 µm (form zone 5.00 µm)" in line
    assert "+20.38" not in line
