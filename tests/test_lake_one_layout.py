"""One samples layout for every reducer kind (issue 19.5, pipelines/lake/layout.py).

A single disk is N = 1 in the per-disk list columns (no scalar profile columns are stored); lakes
written before — a single disk's profile, crank and tooth angles in scalar columns, ``disks`` null;
an assembly's disk 1 in them too — read in the one layout through every reader (``Lake.read``,
``iter_batches``, DuckDB views, ``cyclo lake views``), evaluate to the same results and answer every
query the same; ``samples_one_disk`` gives plain-DuckDB users the scalar columns.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import duckdb
import numpy as np
import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.jobs.evaluate import EvaluationSettings, evaluate_run
from pipelines.jobs.sample import write_samples
from pipelines.lake import Lake
from pipelines.lake.compact import compact
from pipelines.lake.convert import table_to_assembly, table_to_geometry, table_to_reducers
from pipelines.lake.layout import LEGACY_SCALAR_COLUMNS
from pipelines.lake.queries import list_queries, run_query
from pipelines.lake.schema import TABLES, file_schema
from pipelines.lake.views import plain_views_sql
from pipelines.model.sampling import sample_geometry
from pipelines.settings.config import load_config

from legacy_lake import old_writer

runner = CliRunner()
ONE_DISK = ["sampling.samples=8", "sampling.step_deg=30.0", "sampling.maxima=grid", "sampling.seed=5"]
TWO_DISKS = [*ONE_DISK, "assembly.disks=2"]
SETTINGS = EvaluationSettings(step_deg=30.0, ke_limit_arcsec=40.0, backlash_limit_arcsec=450.0)


def _rewrite_old(root: Path, run_id: str) -> None:
    files = sorted((root / "runs" / f"run_id={run_id}" / "samples").glob("*.parquet"))
    assert files
    for f in files:
        pq.write_table(old_writer(pq.read_table(f)), f)
    assert set(LEGACY_SCALAR_COLUMNS) <= set(pq.read_schema(files[0]).names)


def _lake(root: Path, config: list[str]) -> Lake:
    lake = Lake(root)
    write_samples(lake, load_config(assignments=config), run_id="s")
    return lake


def test_one_disk_samples__stored_as_n_1_in_the_per_disk_columns_no_scalar_column(tmp_path):
    lake = _lake(tmp_path / "lake", ONE_DISK)
    f = sorted((tmp_path / "lake" / "runs" / "run_id=s" / "samples").glob("*.parquet"))[0]
    stored = pq.read_table(f)
    assert not set(LEGACY_SCALAR_COLUMNS) & set(stored.column_names)
    assert stored.column_names == file_schema("samples").names
    assert stored.column("disks").to_pylist() == [1] * 8
    assert {len(v) for v in stored.column("disk_profile_generating_eccentricity_mm").to_pylist()} == {1}
    c = load_config(assignments=ONE_DISK)
    want = sample_geometry(c.design.engine(), c.modification.engine(), c.tolerances.engine(), 5, 0, 8)
    back = table_to_reducers(lake.read("samples", "s").to_arrow())
    assert type(back).__name__ == "ReducerGeometry"
    for name in ("pin_x_mm", "pin_y_mm", "pin_radius_mm", "profile_Rg_mm", "profile_rg_mm", "profile_eg_mm",
                 "crank_eccentricity_mm", "tooth_angle_rad"):
        np.testing.assert_array_equal(getattr(back, name), getattr(want, name), err_msg=name)


def _answers(lake: Lake) -> dict:
    """Every query (defaults; a required run id: the evaluation "r"), timestamps left out."""
    out = {}
    for name, query in sorted(list_queries().items()):
        values = {p.name: "r" for p in query.params if p.required}
        if name == "optimize_verifications" or (values and name not in ("failing", "failing_parts", "loaded_failing")):
            continue  # an optimize run's query: none in this lake
        frame = run_query(lake, name, values)
        out[name] = frame.select([c for c, t in frame.schema.items() if not isinstance(t, pl.Datetime)
                                  and not c.endswith("_utc") and c not in ("code_version", "seconds", "elapsed_s")]).to_dicts()
    return out


@pytest.mark.parametrize("config", [ONE_DISK, TWO_DISKS], ids=["one disk", "two disks"])
def test_lake_written_before__reads_evaluates_and_answers_every_query_as_the_one_layout(tmp_path, config):
    new = _lake(tmp_path / "new", config)
    shutil.copytree(tmp_path / "new", tmp_path / "old")
    _rewrite_old(tmp_path / "old", "s")
    old = Lake(tmp_path / "old")
    # every reader gives the one layout
    assert old.read("samples").equals(new.read("samples"))
    assert old.read("samples", "s", columns=["sample_index", "disk_tooth_angle_rad"]).equals(
        new.read("samples", "s", columns=["sample_index", "disk_tooth_angle_rad"]))
    assert [b.to_pylist() for b in old.iter_batches("samples", "s", 3)] == \
        [b.to_pylist() for b in new.iter_batches("samples", "s", 3)]
    assert [b.to_pylist() for b in old.iter_batches("samples", "s", 5, ["sample_index", "disks"])] == \
        [b.to_pylist() for b in new.iter_batches("samples", "s", 5, ["sample_index", "disks"])]
    sql = "SELECT * FROM samples ORDER BY sample_index"
    assert old.connect().sql(sql).fetchall() == new.connect().sql(sql).fetchall()
    sql = "SELECT * FROM samples_one_disk ORDER BY sample_index"
    one = old.connect().sql(sql).pl()
    assert one.equals(new.connect().sql(sql).pl())
    g = table_to_geometry(new.read("samples", "s").to_arrow())
    np.testing.assert_array_equal(one["profile_generating_eccentricity_mm"].to_numpy(), g.profile_eg_mm)
    np.testing.assert_array_equal(np.stack(one["tooth_angle_rad"].to_list()), g.tooth_angle_rad)
    if "assembly.disks=2" in config:
        a, b = (table_to_assembly(x.read("samples", "s").to_arrow()) for x in (old, new))
        for name in ("profile_eg_mm", "tooth_angle_rad", "crank_offset_rad", "output_shift_rad"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    # the same results and the same answer of every query
    for lake in (old, new):
        evaluate_run(lake, "s", SETTINGS, threads=1, run_id="r")
    assert old.read("results").equals(new.read("results"))
    answers = _answers(new)
    assert _answers(old) == answers
    # compaction moves the old run's samples into a segment in the one layout; every answer stays
    assert compact(old, min_runs=2) and compact(new, min_runs=2)
    assert old.read("samples").equals(new.read("samples")) and _answers(old) == answers
    segment = sorted((tmp_path / "old" / "segments").glob("segment=*/samples/*.parquet"))
    assert segment and not set(LEGACY_SCALAR_COLUMNS) & set(pq.read_schema(segment[0]).names)
    # nothing to report in the old lake; plain DuckDB over it and the new one together
    r = runner.invoke(app, ["lake", "check", "--lake", str(tmp_path / "old")])
    assert r.exit_code == 0, r.stdout + r.stderr
    con = duckdb.connect()
    con.execute(plain_views_sql(old))
    assert con.execute("SELECT count(*), min(disks) FROM samples").fetchall()[0][0] == 8
    assert con.execute("SELECT count(*) FROM samples_one_disk WHERE crank_eccentricity_mm IS NULL").fetchall() == [(0,)]
    described = [row[0] for row in con.execute("DESCRIBE samples").fetchall()]
    assert described == TABLES["samples"].names
