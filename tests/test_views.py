"""The SQL views of the questions people ask: latest results per lot (kinds apart), reducer -> parts,
failure rate per week, parts of failing reducers, normalised inspection features, column docs."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from fault_lot import BIG_PIN_REDUCER, make_fault_lot
from pipelines.cli import app
from pipelines.lake import Lake
from pipelines.lake.schema import COLUMNS, TABLE_COLUMNS
from pipelines.lake.queries import run_query

runner = CliRunner()
EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples"


def cli(*args):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == 0, r.output
    return r.stdout


@pytest.fixture(scope="module")
def lake(tmp_path_factory):
    """Faulty CSV lot C (evaluated twice), AQDEF lot B, a Monte Carlo run and a sensitivity sweep."""
    root = tmp_path_factory.mktemp("views")
    path = root / "lake"
    make_fault_lot(root / "lot-c")
    c = json.loads(cli("ingest", root / "lot-c", "-c", root / "lot-c" / "cyclo.toml", "--lake", path, "--lot", "C",
                       "--json"))["run_id"]
    cli("evaluate", c, "--lake", path, "--step-deg", "10", "--run-id", "ev-c-old")
    cli("evaluate", c, "--lake", path, "--step-deg", "5", "--run-id", "ev-c-new")
    b = json.loads(cli("ingest", EXAMPLES / "inspection" / "aqdef", "-c", EXAMPLES / "inspection" / "aqdef" / "cyclo.toml",
                       "--lake", path, "--lot", "B", "--json"))["run_id"]
    cli("evaluate", b, "--lake", path, "--step-deg", "5", "--run-id", "ev-b")
    cli("sample", "-c", EXAMPLES / "thesis-class1-set1.toml", "--samples", "30", "--lake", path, "--run-id", "mc")
    cli("evaluate", "mc", "--lake", path, "--run-id", "ev-mc")
    cli("sensitivity", "--thesis", "pin_radius", "--lake", path, "--run-id", "sens")
    return Lake(path)


def test_latest_results_keeps_kinds_apart_and_takes_the_newest_evaluation(lake):
    df = run_query(lake, "latest_results")
    kinds = {k: set(g["results_run_id"]) for (k,), g in df.group_by(["result_kind"])}
    assert kinds == {"inspection": {"ev-c-new", "ev-b"}, "monte_carlo": {"ev-mc"}, "sensitivity": {"sens"}}
    insp = run_query(lake, "latest_results", {"result_kind": "inspection"})
    assert insp.height == 25 and set(insp["lot"]) == {"C", "B"} and set(insp["step_deg"]) == {5.0}
    assert run_query(lake, "latest_results", {"result_kind": "inspection"})["max_backlash_arcsec"].max() < 1000


def test_reducer_parts_lists_ring_pins_by_hole_disk_crank(lake):
    df = run_query(lake, "reducer_parts", {"serial": BIG_PIN_REDUCER})
    assert df["part_kind"].to_list() == ["ring"] + ["pin"] * 11 + ["disk", "crank"]
    assert df.filter(df["part_kind"] == "pin")["position"].to_list() == list(range(1, 12))
    assert (df["n_measured_values"] > 0).all() and set(df["lot"]) == {"C"}


def test_failure_weeks_add_up_to_the_lot(lake):
    weeks = run_query(lake, "failure_weeks", {"lot": "C"})
    lots = run_query(lake, "lots", {"lot": "C"})
    for col in ("n_reducers", "n_ke_failures", "n_backlash_failures", "n_interfering"):
        assert weeks[col].sum() == lots[col][0]
    assert weeks["week"].to_list() == ["2024-W10"]  # example lot A was measured on 4 and 5 March 2024
    assert (weeks["backlash_failure_rate_lower"] <= weeks["backlash_failure_rate"]).all()


def test_failing_parts_are_those_of_the_failing_reducers(lake):
    from pipelines.views.query_causes import with_causes

    every = with_causes(lake, "failing_parts", run_query(lake, "failing_parts", {"all_parts": True}), {"all_parts": True})
    assert set(every["serial"]) == {"G-A003", "G-A007", "G-A012"} and every.height == 3 * 14
    df = with_causes(lake, "failing_parts", run_query(lake, "failing_parts"))  # only those outside (issue 22.6)
    assert set(df["serial"]) == {"G-A003", "G-A007", "G-A012"} and 0 < df.height < every.height
    assert (df["deviation_um"].abs() > df["zone_um"]).all()
    pin7 = df.filter((df["serial"] == BIG_PIN_REDUCER) & (df["position"] == 7))
    assert pin7["failure_modes"][0] == "interference" and pin7["feature"][0] == "radius − Rrp"


def test_inspection_features_read_the_same_for_csv_and_aqdef_lots(lake):
    rings = run_query(lake, "inspection_features", {"part_kind": "ring"})
    names = {lot: set(g["feature"]) for (lot,), g in rings.group_by(["lot"])}
    assert names["C"] == names["B"] == {"hole_radial_deviation", "hole_angular_deviation"}
    assert set(rings.filter(rings["lot"] == "C")["raw_feature"]) == {"hole_x,hole_y"}
    assert set(rings.filter(rings["lot"] == "B")["raw_feature"]) == {"hole_radial_deviation", "hole_angular_deviation"}
    # the derived radial deviation is the one the engine's geometry holds (samples)
    from pipelines.views.diagnose import part_deviations

    ingest = rings.filter(rings["lot"] == "C")["ingest_run_id"][0]
    devs = part_deviations(lake, ingest)
    radial = devs.filter((devs["error"] == "A_Rp") & (devs["serial"] == "G-A001")).sort("position")
    sql = rings.filter((rings["part_serial"] == "R-A01") & (rings["feature"] == "hole_radial_deviation")) \
        .sort("feature_index")
    np.testing.assert_allclose(sql["value"].to_numpy() * 1e3, radial["deviation_um"].to_numpy(), atol=1e-9)
    cranks = run_query(lake, "inspection_features", {"part_kind": "crank"})
    assert set(cranks["feature"]) == {"eccentricity_deviation"}


def test_columns_lists_every_declared_column_with_its_doc(lake):
    df = run_query(lake, "columns")
    assert df.height == sum(len(v) for v in TABLE_COLUMNS.values())
    row = df.filter((df["table_name"] == "results") & (df["column_name"] == "min_clearance_mm")).row(0, named=True)
    assert row["unit"] == "mm" and row["doc"] == COLUMNS["min_clearance_mm"].doc and not row["is_nullable"]
