"""The lake on real parquet and real DuckDB: schemas, atomic commits, replacement, crash safety."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import duckdb
import numpy as np
import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from engine.geometry import Design, Modification
from pipelines.lake import Lake, LakeError
from pipelines.lake.convert import design_to_table, geometry_to_table, table_to_geometry
from pipelines.lake.schema import TABLES, file_schema
from pipelines.model.sampling import Tolerances, sample_geometry

DESIGN = Design(10, 30.0, 3.0, 1.1)
MOD = Modification(0.02, 0.03)
TOL = Tolerances(0.0025, 0.0015, 0.0015, 0.0122, 0.0167, 0.0043)
REPO = Path(__file__).resolve().parents[1]


def _samples(count=50, seed=3, start=0):
    return geometry_to_table(sample_geometry(DESIGN, MOD, TOL, seed, start=start, count=count), start_index=start)


def _visible_files(root: Path) -> list[Path]:
    return sorted((root / "runs").glob("*/*/*.parquet")) if (root / "runs").exists() else []


def test_schema__every_table_declares_run_id_first_and_units_on_lengths():
    for name, schema in TABLES.items():
        assert schema.names[0] == "run_id", name
        for f in schema:
            if f.name.endswith(("_x", "_y", "_radius")):
                pytest.fail(f"{name}.{f.name} has no unit suffix")


def test_samples__round_trip_through_parquet_keeps_geometry_bit_exact(tmp_path):
    g = sample_geometry(DESIGN, MOD, TOL, seed=7, count=40)
    lake = Lake(tmp_path)
    with lake.run("sample", {"n": 40}, seed=7) as run:
        run.write("samples", geometry_to_table(g))
    back = table_to_geometry(lake.read("samples", run.run_id))
    for name in ("pin_x_mm", "pin_y_mm", "pin_radius_mm", "profile_Rg_mm", "profile_rg_mm", "profile_eg_mm",
                 "crank_eccentricity_mm", "tooth_angle_rad"):
        np.testing.assert_array_equal(getattr(back, name), getattr(g, name), err_msg=name)
    assert back.nc == g.nc
    df = lake.read("samples", run.run_id)
    assert df.columns == TABLES["samples"].names
    assert df["sample_index"].to_list() == list(range(40))


def test_designs__round_trip_keeps_types_and_nulls(tmp_path):
    lake = Lake(tmp_path)
    with lake.run("ingest", {"file": "x"}) as run:
        run.write("designs", design_to_table(DESIGN, MOD, None, 150.0, None))
    df = lake.read("designs")
    assert df.schema["nc"] == pl.Int32 and df["tz_A_Rrp_mm"].null_count() == 1
    assert df["backlash_limit_arcsec"].to_list() == [None] and df["ke_limit_arcsec"].to_list() == [150.0]
    assert pq.read_schema(lake.files("designs")[0]).remove_metadata().equals(file_schema("designs").remove_metadata())


def test_write__rejects_missing_extra_and_mistyped_columns_by_name(tmp_path):
    lake = Lake(tmp_path)
    good = _samples(5)
    with pytest.raises(LakeError, match="missing column.*serial"):
        with lake.run("sample", {}) as run:
            run.write("samples", good.drop_columns(["serial"]))
    with pytest.raises(LakeError, match="unknown column.*bogus"):
        with lake.run("sample", {}) as run:
            run.write("samples", good.append_column("bogus", pa.array([1] * 5)))
    bad = good.set_column(good.schema.get_field_index("disks"), "disks", pa.array(["a"] * 5))
    with pytest.raises(LakeError, match=r"samples\.disks"):
        with lake.run("sample", {}) as run:
            run.write("samples", bad)
    nulls = good.set_column(good.schema.get_field_index("nc"), "nc", pa.array([10, None, 10, 10, 10], pa.int32()))
    with pytest.raises(LakeError, match=r"samples\.nc: null.*row 1"):
        with lake.run("sample", {}) as run:
            run.write("samples", nulls)
    assert lake.runs().height == 0 and _visible_files(tmp_path) == []


def test_write__accepts_polars_frames_and_casts_to_the_declared_types(tmp_path):
    lake = Lake(tmp_path)
    df = pl.from_arrow(_samples(4)).with_columns(pl.col("nc").cast(pl.Int64))
    with lake.run("sample", {}) as run:
        run.write("samples", df)
    assert lake.read("samples")["nc"].dtype == pl.Int32


def test_exception_inside_run__leaves_nothing_visible(tmp_path):
    lake = Lake(tmp_path)
    with pytest.raises(RuntimeError):
        with lake.run("sample", {"a": 1}, run_id="sample-x") as run:
            run.write("samples", _samples(10))
            raise RuntimeError("boom")
    assert not lake.has_run("sample-x")
    assert _visible_files(tmp_path) == []
    assert list((tmp_path / "_staging").iterdir()) == []


def test_same_run_id__replaces_the_run_exactly_and_other_runs_stay(tmp_path):
    lake = Lake(tmp_path)
    with lake.run("sample", {"v": 1}, run_id="r-a") as run:
        run.write("samples", _samples(30))
        run.write("designs", design_to_table(DESIGN, MOD, TOL))
    with lake.run("sample", {"v": 1}, run_id="r-b") as run:
        run.write("samples", _samples(7))
    with lake.run("sample", {"v": 2}, run_id="r-a") as run:
        run.write("samples", _samples(12, seed=9))
    assert lake.read("samples", "r-a").height == 12
    assert lake.read("designs", "r-a").height == 0  # the old run's tables are gone, not merged
    assert lake.read("samples", "r-b").height == 7
    assert sorted(lake.runs()["run_id"].to_list()) == ["r-a", "r-b"]
    assert json.loads(lake.runs().filter(pl.col("run_id") == "r-a")["parameters_json"][0]) == {"v": 2}
    assert not (tmp_path / "_trash").exists() or list((tmp_path / "_trash").iterdir()) == []


def test_plain_duckdb_and_polars_read_the_lake_in_place(tmp_path):
    lake = Lake(tmp_path)
    for rid, n in (("s-1", 5), ("s-2", 8)):
        with lake.run("sample", {}, run_id=rid) as run:
            run.write("samples", _samples(n))
    glob = str(tmp_path / "runs" / "*" / "samples" / "*.parquet")
    counts = duckdb.sql(f"SELECT run_id, count(*) FROM read_parquet('{glob}', hive_partitioning = true) "
                        "GROUP BY run_id ORDER BY run_id").fetchall()
    assert counts == [("s-1", 5), ("s-2", 8)]
    df = pl.scan_parquet(glob, hive_partitioning=True).group_by("run_id").len().sort("run_id").collect()
    assert df["len"].to_list() == [5, 8]
    con = lake.connect()
    assert con.execute("SELECT count(*) FROM samples WHERE run_id = $r", {"r": "s-2"}).fetchone() == (8,)
    assert con.execute("SELECT count(*) FROM results").fetchone() == (0,)  # empty tables are typed views
    assert con.execute("SELECT count(*) FROM runs WHERE status = 'committed'").fetchone() == (2,)


def test_large_writes__stream_into_row_groups(tmp_path, monkeypatch):
    from pipelines.lake import store

    monkeypatch.setattr(store, "ROW_GROUP_ROWS", 16)
    monkeypatch.setattr(store, "FILE_ROWS", 48)
    lake = Lake(tmp_path)
    with lake.run("sample", {}, run_id="big") as run:
        for start in range(0, 100, 25):
            run.write("samples", _samples(25, start=start))
    files = lake.files("samples", "big")
    assert len(files) == 3 and lake.count("samples", "big") == 100
    assert max(pq.ParquetFile(f).metadata.row_group(0).num_rows for f in files) <= 16
    idx = np.concatenate([b.column("sample_index").to_numpy() for b in lake.iter_batches("samples", "big", 10)])
    np.testing.assert_array_equal(idx, np.arange(100))


_KILLED_WRITER = textwrap.dedent("""
    import sys, time
    from pipelines.lake import Lake
    from pipelines.lake.convert import geometry_to_table
    from pipelines.model.sampling import Tolerances, sample_geometry
    from engine.geometry import Design, Modification
    g = sample_geometry(Design(10, 30.0, 3.0, 1.1), Modification(0.02, 0.03),
                        Tolerances(0.0025, 0.0015, 0.0015, 0.0122, 0.0167, 0.0043), 1, count=200)
    with Lake(sys.argv[1]).run("sample", {{}}, run_id=sys.argv[2]) as run:
        for i in range(1000):
            run.write("samples", geometry_to_table(g, start_index=200 * i))
            if i == 3:
                print("writing", flush=True)
            {pause}
""")


def _kill_mid_write(root: Path, run_id: str, pause: str = "time.sleep(0.01)") -> None:
    proc = subprocess.Popen([sys.executable, "-c", _KILLED_WRITER.format(pause=pause), str(root), run_id],
                            stdout=subprocess.PIPE, text=True, cwd=REPO)
    assert proc.stdout.readline().strip() == "writing"
    time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL


def test_sigkill_mid_write__leaves_no_visible_partial_run_and_keeps_the_old_one(tmp_path):
    lake = Lake(tmp_path)
    with lake.run("sample", {"old": True}, run_id="victim") as run:
        run.write("samples", _samples(9))
    before = {p: p.read_bytes() for p in _visible_files(tmp_path)}
    _kill_mid_write(tmp_path, "victim")
    _kill_mid_write(tmp_path, "newcomer")
    assert {p: p.read_bytes() for p in _visible_files(tmp_path)} == before
    assert lake.runs()["run_id"].to_list() == ["victim"] and lake.read("samples", "victim").height == 9
    assert not lake.has_run("newcomer")
    glob = str(tmp_path / "runs" / "*" / "samples" / "*.parquet")
    assert duckdb.sql(f"SELECT count(*) FROM read_parquet('{glob}')").fetchall() == [(9,)]
    leftovers = [p.name for p in (tmp_path / "_staging").iterdir()]
    assert [n.split(".")[0] for n in leftovers] == ["newcomer"]  # the 2nd writer removed the 1st's staging
    with lake.run("sample", {}, run_id="after") as run:  # the next writer cleans up after dead ones
        run.write("samples", _samples(2))
    assert list((tmp_path / "_staging").iterdir()) == []


def test_journaled_commit_interrupted_between_renames__is_rolled_forward(tmp_path):
    """State after a crash between 'old run to trash' and 'staging into place', built by hand."""
    lake = Lake(tmp_path)
    with lake.run("sample", {"v": "new"}, run_id="swap") as run:
        run.write("samples", _samples(6))
    staged = tmp_path / "_staging" / "swap.999999.deadbeef"
    shutil.move(lake.run_dir("swap"), staged)  # the old run is already in the trash, new one staged
    (staged.parent / (staged.name + ".commit")).write_text("swap")
    assert not lake.has_run("swap")
    lake.recover()
    assert lake.read("samples", "swap").height == 6
    assert list((tmp_path / "_staging").iterdir()) == []


def test_bad_run_ids_and_unknown_tables_are_named(tmp_path):
    lake = Lake(tmp_path)
    with pytest.raises(LakeError, match="run id"):
        with lake.run("sample", {}, run_id="../escape"):
            pass
    with pytest.raises(ValueError, match="unknown lake table 'sample'"):
        lake.read("sample")
    with pytest.raises(LakeError, match="not in the lake"):
        lake.read("samples", "nope")


def test_default_root_follows_cyclo_lake(monkeypatch, tmp_path):
    monkeypatch.setenv("CYCLO_LAKE", str(tmp_path / "elsewhere"))
    assert Lake().root == tmp_path / "elsewhere"
    monkeypatch.delenv("CYCLO_LAKE")
    assert Lake().root == Path("data/lake")


def test_results_to_table__nan_maxima_become_null_and_interference_fails_both(tmp_path):
    from pipelines.lake.convert import results_to_table

    out = {"max_ke_arcsec": np.array([10.0, np.nan, 200.0, 20.0]),
           "max_backlash_arcsec": np.array([400.0, np.nan, 450.0, 600.0]),
           "n_interfering_angles": np.array([0, 37, 0, 2]), "min_clearance_mm": np.array([0.01, -0.1, 0.0, -0.01]),
           "is_interfering": np.array([False, True, False, True])}
    t = results_to_table(out, sample_run_id="s", sample_index=np.arange(4), serial=["a", None, "c", "d"],
                         solver="exact", start_deg=0, stop_deg=360, step_deg=10, ke_limit_arcsec=150.0,
                         backlash_limit_arcsec=500.0)
    lake = Lake(tmp_path)
    with lake.run("evaluate", {}, run_id="e") as run:
        run.write("results", t)
    df = lake.read("results", "e")
    assert df["max_ke_arcsec"].to_list() == [10.0, None, 200.0, 20.0]
    assert df["is_ke_failure"].to_list() == [False, True, True, True]
    assert df["is_backlash_failure"].to_list() == [False, True, False, True]
    assert df["serial"].to_list() == ["a", None, "c", "d"]
    none = results_to_table(out, sample_run_id="s", sample_index=np.arange(4), serial=[None] * 4, solver="exact",
                            start_deg=0, stop_deg=360, step_deg=10, ke_limit_arcsec=None, backlash_limit_arcsec=None)
    assert none.column("is_ke_failure").null_count == 4


def test_table_to_geometry__wrong_pin_count_is_named(tmp_path):
    t = _samples(3)
    lists = t.column("pin_radius_mm").to_pylist()
    lists[1] = lists[1][:-1]
    bad = t.set_column(t.schema.get_field_index("pin_radius_mm"), "pin_radius_mm",
                       pa.array(lists, pa.list_(pa.float64())))
    with pytest.raises(LakeError, match=r"samples\.pin_radius_mm: row 1 .* has 10 entries, expected 11"):
        table_to_geometry(bad)


def test_connect__shows_tables_that_are_not_declared(tmp_path, monkeypatch):
    schema = pa.schema([pa.field("run_id", pa.string(), nullable=False), pa.field("value_mm", pa.float64())])
    with monkeypatch.context() as m:  # written by code that declared a table this code does not know
        m.setitem(TABLES, "scratch_values", schema)
        lake = Lake(tmp_path)
        with lake.run("scratch", {}, run_id="x") as run:
            run.write("scratch_values", pa.table({"value_mm": [1.5, 2.5]}))
    assert "scratch_values" not in TABLES
    con = Lake(tmp_path).connect()  # a fresh process would not know the table: the view comes from the files
    assert con.execute("SELECT run_id, sum(value_mm) FROM scratch_values GROUP BY ALL").fetchall() == [("x", 4.0)]


def test_connect_in_a_fresh_interpreter__has_a_view_of_every_declared_table(tmp_path):
    code = ("import sys; from pipelines.lake import Lake; con = Lake(sys.argv[1]).connect(); "
            "print(' '.join(r[0] for r in con.execute('SELECT view_name FROM duckdb_views() "
            "WHERE NOT internal').fetchall()))")
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1])
    assert out.returncode == 0, out.stderr
    assert set(out.stdout.split()) == set(TABLES) | {"samples_one_disk"}  # + disk 1's scalar columns (layout.py)
    assert {"sweep_points", "contributions", "optimize_verifications", "nightly_stages"} <= set(TABLES)


def test_every_column_is_declared_once_with_its_unit_suffix():
    from pipelines.lake.schema import COLUMNS, TABLE_COLUMNS

    for table, names in TABLE_COLUMNS.items():
        assert names[0] == "run_id" and len(set(names)) == len(names), table
        for n in names:
            assert n.rstrip("?") in COLUMNS, f"{table}.{n}"
    suffix = {"mm": "_mm", "deg": "_deg", "rad": "_rad", "arcsec": "_arcsec", "s": "seconds", "arcmin": "_arcmin",
              "N·m/arcmin": "_Nm_per_arcmin", "MPa": "_MPa", "N": "_N"}
    for c in COLUMNS.values():
        if c.unit:
            assert c.name.endswith(suffix[c.unit]), c.name
