"""Views for plain DuckDB users (issue 21): `cyclo lake views --sql` and `--db` read every committed run's
rows, compacted or not, the same rows as cyclo's own views; a compacted run replaced since reads its
new rows only; a run committed after the views were written is seen without writing them again."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import duckdb
import polars as pl
import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake
from pipelines.lake.compact import compact
from pipelines.lake.views import plain_views_sql

runner = CliRunner()


def cyclo(*args, code=0):
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code == code, (result.stdout, result.stderr)
    return result


@pytest.fixture(scope="module")
def base_lake(tmp_path_factory):
    lake = tmp_path_factory.mktemp("views") / "lake"
    cyclo("sample", "--samples", 30, "--seed", 5, "--run-id", "S", "--lake", lake)
    for run in ("A", "B"):
        cyclo("evaluate", "S", "--run-id", run, "--step-deg", 60, "--lake", lake)
    return lake


@pytest.fixture
def lake(base_lake, tmp_path):
    copy = tmp_path / "lake"
    shutil.copytree(base_lake, copy)
    return copy


def _plain(sql: str, query: str) -> pl.DataFrame:
    con = duckdb.connect()
    con.execute(sql)
    return pl.from_arrow(con.sql(query).to_arrow_table())


def _cyclo_view(root: Path, query: str) -> pl.DataFrame:
    return pl.from_arrow(Lake(root).connect().sql(query).to_arrow_table())


RESULTS = "SELECT run_id, sample_index, max_ke_arcsec, max_backlash_arcsec, is_interfering FROM results ORDER BY ALL"
SAMPLES = "SELECT run_id, sample_index, nc FROM samples ORDER BY ALL"


def test_views__plain_read_parquet_misses_compacted_rows_the_views_do_not(lake):
    compact(Lake(lake))
    glob = f"SELECT count(*) AS n FROM read_parquet('{lake}/runs/*/results/*.parquet', hive_partitioning = true)"
    with pytest.raises(duckdb.IOException):  # every results row is in segments/ now: no file there
        duckdb.sql(glob).fetchall()
    sql = cyclo("lake", "views", "--sql", "--lake", lake).stdout
    assert 'CREATE OR REPLACE VIEW "results"' in sql and "segments" in sql
    for query in (RESULTS, SAMPLES, "SELECT run_id, kind FROM runs ORDER BY run_id"):
        assert _plain(sql, query).equals(_cyclo_view(lake, query)), query
    assert _plain(sql, "SELECT count(*) AS n FROM results")["n"][0] == 60


def test_views__own_files_compacted_replaced_and_later_runs(lake):
    compact(Lake(lake))
    cyclo("evaluate", "S", "--run-id", "B", "--step-deg", 30, "--replace", "--lake", lake)  # B: own files again
    sql = plain_views_sql(Lake(lake))
    cyclo("evaluate", "S", "--run-id", "C", "--step-deg", 90, "--lake", lake)  # after the views were written
    mine = _plain(sql, RESULTS)
    assert mine.equals(_cyclo_view(lake, RESULTS))
    assert mine.group_by("run_id").len().sort("run_id").rows() == [("A", 30), ("B", 30), ("C", 30)]
    # B's old (compacted) rows are still in its segment, and left out
    b = _plain(sql, "SELECT max(step_deg) AS s FROM results WHERE run_id = 'B'")
    assert b["s"][0] == 30


def test_views__db_file_holds_the_views(lake, tmp_path):
    compact(Lake(lake))
    db = tmp_path / "lake.duckdb"
    out = json.loads(cyclo("lake", "views", "--db", db, "--json", "--lake", lake).stdout)
    assert {"results", "samples", "runs"} <= set(out["views"])
    con = duckdb.connect(str(db), read_only=True)
    assert pl.from_arrow(con.sql(RESULTS).to_arrow_table()).equals(_cyclo_view(lake, RESULTS))


def test_views__needs_sql_or_db_and_a_lake(tmp_path):
    assert "error:" in cyclo("lake", "views", "--lake", tmp_path, code=2).stderr
    r = cyclo("lake", "views", "--sql", "--lake", tmp_path / "none", code=2)
    assert r.stderr.startswith("error:") and "Traceback" not in r.stderr
