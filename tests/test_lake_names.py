"""Lake column names survive SQL's case folding: every name unique ignoring case, the profile read back
by its plain name in real DuckDB, and runs written under the old names reported by `cyclo lake check`."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake
from pipelines.lake.layout import LEGACY_SCALAR_COLUMNS
from pipelines.lake.schema import COLUMNS, GEOMETRY_COLUMNS, LEGACY_COLUMNS, TABLES

from legacy_lake import old_writer

runner = CliRunner()


def test_every_column_name_is_unique_ignoring_case_across_every_table():
    seen: dict[str, str] = {}
    for table, schema in TABLES.items():
        for name in schema.names:
            other = seen.setdefault(name.lower(), name)
            assert other == name, f"{table}.{name} and {other} are one column in SQL"
    assert len({n.lower() for n in COLUMNS}) == len(COLUMNS)


def test_geometry_fields_map_to_declared_samples_columns():
    # the pin ring's columns are samples columns; disk 1's scalar ones are the view samples_one_disk of the
    # per-disk lists (pipelines/lake/layout.py), which the samples columns hold
    names = set(TABLES["samples"].names)
    assert set(GEOMETRY_COLUMNS.values()) <= names | set(LEGACY_SCALAR_COLUMNS)
    assert set(LEGACY_SCALAR_COLUMNS.values()) <= names and not set(LEGACY_SCALAR_COLUMNS) & names
    for table, renames in LEGACY_COLUMNS.items():
        assert not set(renames) & set(TABLES[table].names) and set(renames.values()) <= names | set(LEGACY_SCALAR_COLUMNS)


def test_duckdb_reads_each_profile_value_by_its_lower_case_name(tmp_path):
    lake = tmp_path / "lake"
    r = runner.invoke(app, ["sample", "--samples", "3", "--lake", str(lake), "--json"])
    assert r.exit_code == 0, r.stderr
    con = Lake(lake).connect()
    rg_big, rg_small, eg = con.execute("SELECT profile_generating_radius_mm, profile_generating_pin_radius_mm, "
                                       "profile_generating_eccentricity_mm FROM samples_one_disk LIMIT 1").fetchone()
    assert (rg_big, rg_small) == (30.0 + 0.02, 3.0 + 0.03)  # quickstart defaults: Rp + dRp, Rrp + dRrp
    assert abs(eg - 1.1) < 0.1
    described = [row[0] for row in con.execute("DESCRIBE samples").fetchall()]
    assert described == TABLES["samples"].names  # no DuckDB-made `_1` names


def _write_old_schema_run(lake_root: Path) -> tuple[str, Path]:
    """A sample run, then its samples file rewritten under the names used before the rename."""
    r = runner.invoke(app, ["sample", "--samples", "4", "--lake", str(lake_root), "--json"])
    assert r.exit_code == 0, r.stderr
    run_id = json.loads(r.stdout)["run_id"]
    f = sorted((lake_root / "runs" / f"run_id={run_id}" / "samples").glob("*.parquet"))[0]
    t = old_writer(pq.read_table(f))  # the layout of lakes written before the rename
    back = {v: k for k, v in LEGACY_COLUMNS["samples"].items()}
    pq.write_table(t.rename_columns([back.get(n, n) for n in t.column_names]), f)
    return run_id, f


def test_old_schema_run__lake_check_reports_it_and_repair_keeps_it(tmp_path):
    lake = tmp_path / "lake"
    run_id, f = _write_old_schema_run(lake)
    r = runner.invoke(app, ["lake", "check", "--lake", str(lake), "--json"])
    assert r.exit_code == 1
    found = json.loads(r.stdout)
    assert [(x["kind"], x["run_id"], x["path"]) for x in found] == [("old-schema", run_id, str(f))]
    assert "profile_Rg_mm is now profile_generating_radius_mm" in found[0]["message"]
    r = runner.invoke(app, ["lake", "repair", "--lake", str(lake), "--json"])
    assert r.exit_code == 0 and json.loads(r.stdout) == [] and f.is_file()


def test_old_schema_run__the_documented_sql_reads_the_right_values(tmp_path):
    import duckdb

    lake = tmp_path / "lake"
    run_id, f = _write_old_schema_run(lake)
    want = pq.read_table(f).to_pydict()
    sql = (Path(__file__).resolve().parents[1] / "docs" / "ARCHITECTURE.md").read_text()
    sql = sql.split("```sql\n", 1)[1].split("```", 1)[0]
    sql = sql.replace("data/lake", str(lake)).replace("<old run>", run_id)
    got = duckdb.connect().execute(sql).fetchnumpy()
    np.testing.assert_array_equal(got["profile_generating_radius_mm"], want["profile_Rg_mm"])
    np.testing.assert_array_equal(got["profile_generating_pin_radius_mm"], want["profile_rg_mm"])
    np.testing.assert_array_equal(got["profile_generating_eccentricity_mm"], want["profile_eg_mm"])
