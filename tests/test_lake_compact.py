"""Compaction of small runs into segments (issue 21): every query gives the same table before and
after (and after the undo), every run stays addressable by its id, damage of a segment is found and
named, replace / history / restore of a compacted run, a SIGKILL of a real process at every step,
and an index entry read again when a file is rewritten in place with the same rows."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake, LakeError, catalog
from pipelines.lake.check import check_lake
from pipelines.lake.compact import compact, uncompact
from pipelines.lake.queries import QueryError, list_queries, run_query

REPO = Path(__file__).resolve().parents[1]
runner = CliRunner()


def cyclo(*args, code=0):
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code == code, (result.stdout, result.stderr)
    return result


def _env():
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    env.pop("CYCLO_LAKE", None)
    return env


@pytest.fixture(scope="module")
def base_lake(tmp_path_factory):
    """A sample run S (designs, samples), two evaluations A, B of it, and a run of one lot."""
    lake = tmp_path_factory.mktemp("base") / "lake"
    cyclo("sample", "--samples", 40, "--seed", 4, "--run-id", "S", "--lake", lake)
    for run in ("A", "B"):
        cyclo("evaluate", "S", "--run-id", run, "--step-deg", 60, "--lake", lake)
    _lots_run(Lake(lake), "L", "lot-1")
    return lake


@pytest.fixture
def lake(base_lake, tmp_path):
    copy = tmp_path / "lake"
    shutil.copytree(base_lake, copy)
    return copy


def _lots_run(lake: Lake, run_id: str, lot: str) -> None:
    from pipelines.lake.schema import file_schema

    row = {f.name: [None] for f in file_schema("lots")}
    row["lot"] = [lot]
    with lake.run("sample", {"v": lot}, seed=1, run_id=run_id) as w:
        w.write("lots", pa.table(row))


def _answers(root: Path) -> dict:
    """Every query that runs with its defaults, every table read whole and run by run, streamed batches."""
    out = {}
    lake = Lake(root)
    for name, query in sorted(list_queries().items()):
        if any(p.required for p in query.params):
            continue
        try:
            out[name] = run_query(lake, name).to_dicts()
        except QueryError as exc:
            out[name] = f"error: {exc}"
    for run in ("A", "B"):
        out[f"reliability {run}"] = run_query(lake, "reliability", {"run_id": run}).to_dicts()
        out[f"failing {run}"] = run_query(lake, "failing", {"run_id": run}).to_dicts()
    for table in ("results", "samples", "designs", "lots", "runs"):
        out[f"read {table}"] = lake.read(table).to_dicts()
        for run in ("A", "B", "S", "L"):
            out[f"read {table} {run}"] = lake.read(table, run).to_dicts()
            if table != "runs":
                out[f"count {table} {run}"] = lake.count(table, run)
    out["batches"] = [b.to_pylist() for b in lake.iter_batches("samples", "S", 7)]
    out["batches columns"] = [b.to_pylist() for b in lake.iter_batches("results", "A", 9, ["sample_index"])]
    return out


def _compacted_runs(root: Path) -> dict[str, str]:
    return {p.name.split("=", 1)[1]: catalog.read_pointer(p) for p in (root / "runs").iterdir()
            if catalog.read_pointer(p) is not None}


def test_compact__every_query_the_same_table_before_after_and_after_the_undo(lake):
    before = _answers(lake)
    assert "reliability" in before and len(before["read results"]) == 80
    r = cyclo("lake", "compact", "--lake", lake, "--json")
    done = json.loads(r.stdout)
    assert [sorted(d["run_ids"]) for d in done] == [["A", "B", "L", "S"]]
    assert set(_compacted_runs(lake)) == {"A", "B", "L", "S"}
    assert not list((lake / "runs").glob("*/results"))  # the runs' own files are gone from runs/
    assert sorted(p.name for p in (lake / "runs" / "run_id=A").iterdir()) == ["_segment", "manifest.parquet"]
    after = _answers(lake)
    assert {k: v for k, v in after.items() if v != before[k]} == {}
    assert check_lake(Lake(lake), quick=False) == [], check_lake(Lake(lake))
    assert cyclo("lake", "compact", "--lake", lake).stdout.startswith("nothing to compact")
    r = cyclo("lake", "compact", "--undo", "--lake", lake, "--json")
    assert sorted(json.loads(r.stdout)) == ["A", "B", "L", "S"]
    assert _compacted_runs(lake) == {}
    assert _answers(lake) == before
    assert check_lake(Lake(lake)) == []
    gone = json.loads(cyclo("lake", "gc", "--lake", lake, "--json").stdout)  # the segment nobody names
    assert any("segments" in g for g in gone) and not list((lake / "segments").iterdir())


def test_compact__a_compacted_sample_run_is_evaluated_to_the_same_results(lake):
    compact(Lake(lake))
    cyclo("evaluate", "S", "--run-id", "C", "--step-deg", 60, "--lake", lake)
    lake_ = Lake(lake)
    cols = [c for c in lake_.read("results", "A").columns if c != "run_id"]
    assert lake_.read("results", "C").select(cols).equals(lake_.read("results", "A").select(cols))
    assert compact(Lake(lake)) == []  # one small run alone: nothing to do by default
    compact(Lake(lake), min_runs=1)  # the new run in a segment of its own
    assert set(_compacted_runs(lake)) == {"A", "B", "C", "L", "S"}
    rel = run_query(Lake(lake), "reliability")
    assert rel["run_id"].to_list() == ["A", "B", "C"] and rel["n_samples"].to_list() == [40, 40, 40]


def _segment_file(root: Path, table: str) -> Path:
    return next((root / "segments").glob(f"*/{table}/part-00000.parquet"))


@pytest.mark.parametrize("how", ["deleted", "truncated", "extra", "fewer rows"])
def test_compact__a_damaged_segment_leaves_its_runs_out_with_a_warning_naming_each_run_and_the_file(lake, how):
    compact(Lake(lake))
    cyclo("evaluate", "S", "--run-id", "C", "--step-deg", 60, "--lake", lake)  # C holds its own files
    part = _segment_file(lake, "results")
    if how == "deleted":
        part.unlink()
    elif how == "truncated":
        part.write_bytes(part.read_bytes()[:100])
    elif how == "extra":
        shutil.copy(part, part.with_name("part-00001.parquet"))
        part = part.with_name("part-00001.parquet")
    else:
        t = pq.read_table(part)
        pq.write_table(t.slice(1), part)
    r = cyclo("query", "reliability", "--lake", lake, "-f", "json")
    assert [row["run_id"] for row in json.loads(r.stdout)] == ["C"]
    for run in ("A", "B", "S", "L"):  # every run of the segment is left out, each named with the file
        assert f"warning: run {run} is damaged" in r.stderr and str(part) in r.stderr, r.stderr
    r = cyclo("query", "reliability", "-p", "run_id=A", "--lake", lake, code=2)
    assert "run 'A' is damaged" in r.stderr and str(part) in r.stderr
    with pytest.raises(LakeError, match="damaged"):
        Lake(lake).read("results", "A")
    assert Lake(lake).read("results")["run_id"].unique().to_list() == ["C"]
    findings = check_lake(Lake(lake), quick=True)
    assert {f.run_id for f in findings if f.run_id} == {"A", "B", "L", "S"}
    cyclo("lake", "repair", "--lake", lake)
    assert Lake(lake).runs()["run_id"].to_list() == ["C"] and check_lake(Lake(lake)) == []
    assert list((lake / "_quarantine").glob("*/segments/segment=*"))


def test_compact__replace_history_restore_of_a_compacted_run(lake):
    compact(Lake(lake))
    old = Lake(lake).read("lots", "L")["lot"].to_list()
    _lots_run(Lake(lake), "L", "lot-2")  # replaces the compacted L: its directory (naming the segment) to _history
    assert Lake(lake).read("lots", "L")["lot"].to_list() == ["lot-2"]
    assert Lake(lake).read("lots")["lot"].to_list() == ["lot-2"]  # the segment's old row of L is left out
    con = Lake(lake).connect()
    assert con.sql("SELECT lot FROM lots").fetchall() == [("lot-2",)]
    hist = json.loads(cyclo("query", "runs", "--history", "--lake", lake, "-f", "json").stdout)
    assert [row["run_id"] for row in hist] == ["L"]
    cyclo("lake", "gc", "--lake", lake)  # the segment is still named by the kept run: not deleted
    assert list((lake / "segments").iterdir())
    cyclo("lake", "restore", "L", "--lake", lake)
    assert Lake(lake).read("lots", "L")["lot"].to_list() == old
    assert Lake(lake).read("lots")["lot"].to_list() == old
    assert check_lake(Lake(lake)) == []


def test_compact__an_in_place_rewrite_with_the_same_rows_is_read_again_into_the_index(lake):
    """Known gap of the last session: size/mtime changed, rows the same -> the footer is read again and
    the index entry (size, mtime, columns) refreshed, instead of re-reading the footer at every open."""
    part = lake / "runs" / "run_id=A" / "results" / "part-00000.parquet"
    Lake(lake).connect().close()
    t = pq.read_table(part)
    t = t.set_column(t.schema.get_field_index("max_ke_arcsec"), t.schema.field("max_ke_arcsec"),
                     pa.array([1.0] * t.num_rows))
    pq.write_table(t, part, compression="none")  # same rows, another size
    assert Lake(lake).read("results", "A")["max_ke_arcsec"].to_list() == [1.0] * 40  # not damaged
    stored = catalog.read_index(lake)[0]
    files = {r: f for r, f in zip(stored.column("run_id").to_pylist(), stored.column("files").to_pylist())}
    entry = next(f for f in files["A"] if f["table"] == "results")
    st = part.stat()
    assert (entry["size"], entry["mtime_ns"], entry["rows"]) == (st.st_size, st.st_mtime_ns, 40)
    stale: list = []
    catalog.verify(lake / "runs", stored, catalog.read_index(lake)[1]["segments"], stale)
    assert stale == []  # nothing left to read again
    compact(Lake(lake))  # the same for a segment's file
    seg = _segment_file(lake, "results")
    pq.write_table(pq.read_table(seg), seg, compression="none")
    assert run_query(Lake(lake), "reliability")["run_id"].to_list() == ["A", "B"]
    entry = next(f for e in catalog.read_index(lake)[1]["segments"] for f in e["files"] if f["table"] == "results")
    assert entry["size"] == seg.stat().st_size


# -- a SIGKILL at every step of a compaction and of its undo ----------------------------------------
COMPACT_STEPS = ["segment written", "compaction journal written", "first run points at its segment",
                 "first run's own files moved", "index written"]
UNDO_STEPS = ["first run's files written back", "first run holds its own files again"]
_CRASH = textwrap.dedent("""
    import os, signal, sys
    from pipelines.lake import Lake, store
    from pipelines.lake.compact import compact, uncompact
    root, op, step = sys.argv[1], sys.argv[2], sys.argv[3]
    def die(name):
        if name == step:
            os.kill(os.getpid(), signal.SIGKILL)
    store._step = die
    (compact if op == "compact" else uncompact)(Lake(root))
""")


@pytest.mark.parametrize("op,step", [("compact", s) for s in COMPACT_STEPS] + [("undo", s) for s in UNDO_STEPS])
def test_compact__sigkill_at_every_step_loses_nothing_and_the_next_command_finishes_it(lake, tmp_path, op, step):
    if op == "undo":
        compact(Lake(lake))
    before = _answers(lake)
    script = tmp_path / "crash.py"
    script.write_text(_CRASH)
    proc = subprocess.run([sys.executable, str(script), str(lake), op, step], cwd=REPO, env=_env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert _answers(lake) == before  # a reader (which finishes the work when the lock is free)
    _lots_run(Lake(lake), "N", "next")  # the next command that writes
    after = Lake(lake)
    assert sorted(after.runs()["run_id"].to_list()) == ["A", "B", "L", "N", "S"]
    assert after.read("results", "A").to_dicts() == before["read results A"]
    assert check_lake(after) == [], check_lake(after)
    assert not list((lake / "_staging").iterdir())
    compacted = set(_compacted_runs(lake))
    if op == "compact":
        assert compacted in (set(), {"A", "B", "L", "S"})
        if COMPACT_STEPS.index(step) >= COMPACT_STEPS.index("compaction journal written"):
            assert compacted == {"A", "B", "L", "S"}  # rolled forward
    else:
        assert compacted <= {"A", "B", "L", "S"}
    compact(Lake(lake))
    uncompact(Lake(lake))
    assert _compacted_runs(lake) == {}
    again = _answers(lake)
    keys = [k for k in before if any(w in k for w in ("results", "reliability", "samples", "batches", "designs"))]
    assert [k for k in keys if again[k] != before[k]] == []


def test_index__the_previous_versions_index_is_taken_over_without_reading_every_run(lake, monkeypatch):
    Lake(lake).connect().close()
    t = pq.read_table(lake / "_index.parquet")
    meta = {k: v for k, v in t.schema.metadata.items() if k not in (b"segments", b"segments_key")}
    meta[b"format"] = b"cyclo-lake-index/1"
    pq.write_table(t.drop_columns(["segment"]).replace_schema_metadata(meta), lake / "_index.parquet")

    def no_scan(run_dir):
        raise AssertionError(f"{run_dir} read again")

    monkeypatch.setattr(catalog, "scan_run", no_scan)
    assert sorted(Lake(lake).runs()["run_id"].to_list()) == ["A", "B", "L", "S"]
    assert catalog.read_index(lake)[1]["format"] == catalog.INDEX_FORMAT


# -- merging small segments, automatic compaction (the nightly's end) --------------------------------
def _live_segments(root: Path) -> set[str]:
    return set(_compacted_runs(root).values())


def _three_segments(lake: Path) -> None:
    """A, B, L, S compacted into one segment, then two more segments of two new runs each (no merge)."""
    compact(Lake(lake), merge_below_rows=0)
    for batch in (("N1", "N2"), ("N3", "N4")):
        for rid in batch:
            _lots_run(Lake(lake), rid, f"lot-{rid}")
        compact(Lake(lake), merge_below_rows=0)
    assert len(_live_segments(lake)) == 3


def test_compact__small_segments_are_merged_into_one_and_every_query_is_the_same(lake):
    _three_segments(lake)
    before = _answers(lake)
    old = _live_segments(lake)
    done = compact(Lake(lake))
    assert len(done) == 1 and sorted(done[0][1]) == ["A", "B", "L", "N1", "N2", "N3", "N4", "S"]
    assert _live_segments(lake) == {done[0][0]} and not old & _live_segments(lake)
    assert _answers(lake) == before
    assert check_lake(Lake(lake)) == []
    assert compact(Lake(lake)) == []  # one small segment alone: nothing to do
    gone = Lake(lake).gc()
    assert {p.name for p in gone} >= {f"segment={s}" for s in old}  # the merged segments, no run names them
    assert _answers(lake) == before


def test_auto_compact__only_past_its_thresholds(lake):
    from pipelines.lake.compact import auto_compact

    assert auto_compact(Lake(lake), runs=5) == []  # 4 small runs hold their own files
    assert _compacted_runs(lake) == {}
    assert len(auto_compact(Lake(lake), runs=4)) == 1
    for rid in ("N1", "N2"):
        _lots_run(Lake(lake), rid, f"lot-{rid}")
    compact(Lake(lake), merge_below_rows=0)
    assert auto_compact(Lake(lake), runs=100, segments=3) == []  # two small segments
    _lots_run(Lake(lake), "N3", "lot-N3")
    _lots_run(Lake(lake), "N4", "lot-N4")
    compact(Lake(lake), merge_below_rows=0)
    before = _answers(lake)
    assert len(auto_compact(Lake(lake), runs=100, segments=3)) == 1
    assert len(_live_segments(lake)) == 1 and _answers(lake) == before


MERGE_STEPS = ["segment written", "compaction journal written", "segment renamed into place",
               "first run points at its segment", "first run's own files moved", "index written"]
_MERGE_CRASH = textwrap.dedent("""
    import os, signal, sys
    from pipelines.lake import Lake, store
    from pipelines.lake.compact import auto_compact
    root, step = sys.argv[1], sys.argv[2]
    def die(name):
        if name == step:
            os.kill(os.getpid(), signal.SIGKILL)
    store._step = die
    auto_compact(Lake(root), runs=100, segments=3)
""")


@pytest.mark.parametrize("step", MERGE_STEPS)
def test_auto_compact__sigkill_at_every_step_of_a_merge_loses_nothing(lake, tmp_path, step):
    _three_segments(lake)
    before = _answers(lake)
    old = _live_segments(lake)
    script = tmp_path / "crash.py"
    script.write_text(_MERGE_CRASH)
    proc = subprocess.run([sys.executable, str(script), str(lake), step], cwd=REPO, env=_env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert _answers(lake) == before  # a reader (which finishes the work when the lock is free)
    _lots_run(Lake(lake), "N", "next")  # the next command that writes
    after = Lake(lake)
    assert check_lake(after) == [], check_lake(after)
    assert not list((lake / "_staging").iterdir())
    live = _live_segments(lake)
    if MERGE_STEPS.index(step) >= MERGE_STEPS.index("compaction journal written"):
        assert len(live) == 1 and not live & old  # rolled forward: every run in the merged segment
    else:
        assert live == old  # dropped: the three segments as they were
    assert {k: v for k, v in _answers(lake).items() if "lots" not in k and "runs" not in k} == \
        {k: v for k, v in before.items() if "lots" not in k and "runs" not in k}
    after.gc()
    assert check_lake(Lake(lake)) == [] and _answers(lake)["read results A"] == before["read results A"]
