"""queries/reliability.sql reads the results once (issue 21): the same answers as the query it replaced
(its flagged CTE read twice, kept in tests/data/queries/reliability_two_scans.sql) on generated lakes of
Monte Carlo runs, inspected lots measured over several weeks (Cpk within weeks), interfering, binding and
null-limit reducers, own files and compacted segments; and one parquet scan of the results per source
in DuckDB's plan where the old query had two."""
from __future__ import annotations

import re
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np
import polars as pl
import pyarrow as pa
import pytest
from polars.testing import assert_frame_equal

from pipelines.lake.queries import QUERY_MACROS_SQL
from pipelines.lake import Lake
from pipelines.lake.compact import compact
from pipelines.lake.convert import results_to_table
from pipelines.lake.schema import file_schema
from pipelines.lake.queries import bind, load_query

OLD_SQL = (Path(__file__).parent / "data" / "queries" / "reliability_two_scans.sql").read_text()
NEW = load_query("reliability")


def _table(name: str, columns: dict) -> pa.Table:
    schema = file_schema(name)
    n = len(next(iter(columns.values())))
    return pa.table({f.name: columns.get(f.name, pa.nulls(n, f.type)) for f in schema}, schema=schema)


def _lot(lake: Lake, run_id: str, n: int, rng: np.random.Generator, weeks: int) -> None:
    """An ingest-like run: one ring and one disk per reducer, measured on ``weeks`` weeks (some parts
    without a date)."""
    start = datetime(2026, 3, 2, tzinfo=timezone.utc)
    serial = [f"{run_id}-G{i:03d}" for i in range(n)]
    parts = {"run_id": [], "serial": [], "sample_index": [], "part_kind": [], "part_serial": []}
    insp = {"run_id": [], "part_kind": [], "part_serial": [], "feature": [], "value": [], "unit": [],
            "measured_at_utc": [], "source_file": [], "source_sha256": []}
    for i in range(n):
        for kind in ("ring", "disk"):
            ps = f"{kind}-{run_id}-{i}"
            for key, value in (("run_id", run_id), ("serial", serial[i]), ("sample_index", i),
                               ("part_kind", kind), ("part_serial", ps)):
                parts[key].append(value)
            when = (None if rng.random() < 0.05 else
                    start + timedelta(days=7 * int(rng.integers(weeks)), hours=float(rng.uniform(0, 100))))
            for key, value in (("run_id", run_id), ("part_kind", kind), ("part_serial", ps), ("feature", "r"),
                               ("value", 1.0), ("unit", "mm"), ("measured_at_utc", when),
                               ("source_file", "x.csv"), ("source_sha256", "0")):
                insp[key].append(value)
    with lake.run("ingest", {"lot": run_id}, run_id=run_id) as w:
        w.write("assemblies", _table("assemblies", parts))
        w.write("inspections", _table("inspections", insp))


def _results(lake: Lake, run_id: str, sample_run_id: str, n: int, rng: np.random.Generator, *,
             limits=(60.0, 480.0), interfering=0.05, binding=False, all_bad=0, null_ke=0.0) -> None:
    ke = rng.gamma(4.0, 12.0, n)
    bl = rng.normal(450.0, 25.0, n)
    bad = rng.random(n) < interfering
    bad[:all_bad] = True
    ke[:all_bad] = bl[:all_bad] = np.nan
    ke[rng.random(n) < null_ke] = np.nan  # a null maximum of a non-interfering reducer
    out = {"max_ke_arcsec": ke, "max_backlash_arcsec": bl, "n_interfering_angles": bad.astype(np.int32),
           "min_clearance_mm": rng.normal(0.01, 0.005, n), "is_interfering": bad}
    if binding:
        out["is_binding"] = rng.random(n) < 0.03
    t = results_to_table(out, sample_run_id=sample_run_id, sample_index=np.arange(n), serial=[None] * n,
                         solver="exact", start_deg=0, stop_deg=360, step_deg=10,
                         ke_limit_arcsec=limits[0], backlash_limit_arcsec=limits[1])
    with lake.run("evaluate", {"sample_run_id": sample_run_id, "v": run_id}, run_id=run_id) as w:
        w.write("results", t)


def _generated(root: Path, seed: int) -> Lake:
    rng = np.random.default_rng(seed)
    lake = Lake(root)
    for k in range(3):
        _lot(lake, f"lot{k}", int(rng.integers(8, 40)), rng, weeks=k + 1)
    runs = lake.runs()["run_id"].to_list()
    for k, lot in enumerate(sorted(r for r in runs if r.startswith("lot"))):
        n = Lake(root).count("assemblies", lot) // 2
        _results(lake, f"ev-{lot}", lot, n, rng, interfering=0.1 * k, binding=k == 1, null_ke=0.05 * k)
    _results(lake, "mc-a", "mc-sample", 2000, rng)
    _results(lake, "mc-nolimits", "mc-sample", 300, rng, limits=(None, None))
    _results(lake, "mc-allbad", "mc-sample", 5, rng, all_bad=5)
    _results(lake, "mc-one", "mc-sample", 1, rng, interfering=0.0)
    _results(lake, "mc-two", "mc-sample", 2, rng, interfering=0.0, binding=True)
    return lake


def _run(con, sql: str, values: dict) -> pl.DataFrame:
    return pl.from_arrow(con.sql(sql, params=bind(NEW, values)).to_arrow_table())


PARAMETERS = [{}, {"run_id": "ev-lot1"}, {"run_id": "mc-a"}, {"ke_limit_arcsec": 45.0, "backlash_limit_arcsec": 470.0},
              {"z": 2.5758}]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_reliability__one_scan_gives_the_answers_of_the_two_scan_query_own_files_and_segments(tmp_path, seed):
    lake = _generated(tmp_path / "lake", seed)
    for state in ("own files", "compacted"):
        if state == "compacted":
            assert compact(lake, min_runs=2), "nothing compacted"
        con = lake.connect()
        con.execute(QUERY_MACROS_SQL)
        for values in PARAMETERS:
            old, new = _run(con, OLD_SQL, values), _run(con, NEW.sql, values)
            assert old.height == new.height > 0
            assert_frame_equal(new, old, check_exact=False, rel_tol=1e-9, abs_tol=1e-9)
            if not values:  # the lots measured over two and three weeks do have a Cpk within weeks
                cpk = dict(zip(old["run_id"], old["cpk_backlash"]))
                assert cpk["ev-lot2"] is not None and cpk["mc-a"] is None
        con.close()


def _plan(con, sql: str) -> str:
    return "\n".join(row[1] for row in con.sql("EXPLAIN " + sql, params=bind(NEW, {})).fetchall())


def test_reliability__duckdb_streams_one_results_scan_with_no_materialised_cte(tmp_path):
    """The old query's flagged CTE, read twice, was materialised (10^7 rows held, then scanned twice:
    3.6 CPU-s at 10 000 compacted runs); the new plan reads each parquet source once and streams."""
    lake = _generated(tmp_path / "lake", 4)
    con = lake.connect(tables={"results", "assemblies", "inspections"})
    con.execute(QUERY_MACROS_SQL)
    new = _plan(con, NEW.sql)
    assert len(re.findall(r"READ_PARQUET|PARQUET_SCAN", new)) == 3, new  # results, assemblies, inspections
    assert "CTE" not in new, new
    assert "CTE" in _plan(con, OLD_SQL)  # what the test would catch coming back


def test_reliability__a_run_with_two_solvers_and_grids_reports_the_least_of_each_as_the_two_scan_query(tmp_path):
    """The text and grid columns of a run are min() over its rows, as in the query replaced (not
    any_value(), whose pick would depend on the scan order): a sensitivity run may hold sweeps on
    two solvers and grids. The first rows written are the larger values, so a pick of the first row fails."""
    lake = Lake(tmp_path / "lake")
    rng = np.random.default_rng(5)
    n = 50
    parts = []
    for solver, step in (("tpdpm", 10.0), ("exact", 1.0)):
        out = {"max_ke_arcsec": rng.gamma(4.0, 12.0, n), "max_backlash_arcsec": rng.normal(450.0, 25.0, n),
               "n_interfering_angles": np.zeros(n, np.int32), "min_clearance_mm": np.full(n, 0.01),
               "is_interfering": np.zeros(n, bool)}
        parts.append(results_to_table(out, sample_run_id=f"s-{solver}", sample_index=np.arange(n), serial=[None] * n,
                                      solver=solver, start_deg=0, stop_deg=360, step_deg=step,
                                      ke_limit_arcsec=60.0, backlash_limit_arcsec=480.0))
    with lake.run("sensitivity", {"v": 1}, run_id="sens-two") as w:
        for t in parts:
            w.write("results", t)
    con = lake.connect()
    con.execute(QUERY_MACROS_SQL)
    old, new = _run(con, OLD_SQL, {}), _run(con, NEW.sql, {})
    assert new.select("solver", "step_deg", "sample_run_id").row(0) == ("exact", 1.0, "s-exact")
    assert_frame_equal(new, old, check_exact=False, rel_tol=1e-9, abs_tol=1e-9)


def test_clopper_pearson__betaincinv_is_scipy_stats_beta_ppf_bit_for_bit():
    """pipelines/model/bounds.py takes the beta quantile from scipy.special (no scipy.stats import, about
    1.3 CPU-s of every `cyclo query reliability`): the very values scipy.stats.beta.ppf gave."""
    from scipy.stats import beta

    from pipelines.model.bounds import clopper_pearson_arrays, clopper_pearson_interval

    rng = np.random.default_rng(21)
    n = np.concatenate([np.arange(1, 400), rng.integers(1, 10**7, 3000)]).astype(float)
    k = np.minimum(np.floor(rng.random(n.size) * (n + 1)), n)
    for level in (0.9, 0.95, 0.99):
        q = (1.0 + level) / 2.0
        lower, upper = clopper_pearson_arrays(k, n, level)
        want_lo = np.where(k > 0, beta.ppf(1.0 - q, k, n - k + 1), 0.0)
        want_up = np.where(k < n, beta.ppf(q, k + 1, n - k), 1.0)
        np.testing.assert_array_equal(lower, want_lo)
        np.testing.assert_array_equal(upper, want_up)
    q = (1.0 + 0.95) / 2.0
    assert clopper_pearson_interval(3, 100) == (float(beta.ppf(1.0 - q, 3, 98)), float(beta.ppf(q, 4, 97)))
