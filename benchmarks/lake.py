"""The lake after a year of nights: opening and querying a lake of 10 000 small runs (issue 21).

The fixture (built once, then reused; ``CYCLO_BENCH_LAKE`` or ``~/.cache/cyclo/bench-lake-<runs>x<rows>``)
is a lake of ``runs`` committed evaluate runs of ``rows`` results rows each (10 000 x 1 000 = 10^7
rows). The first run is written through :meth:`Lake.run`; the others are its files hard-linked
under their own run directories with their own manifests (the layout a year of nights leaves,
written in seconds instead of hours), then compacted as ``cyclo lake compact`` does (segments of
at most 8 Mi rows: 2 segments, 10 files; pipelines/lake/compact.py). Timed, each the median of
``repeat`` fresh processes' worth of work in this one:

* ``lake_index_read_10k_runs_s``: reading the index and checking it is current (O(1) in the runs);
* ``lake_verify_10k_runs_s``: the damage check, one ``stat`` per manifest, table directory and file
  (``lake_verify_10k_runs_stats`` of them), in 8 threads;
* ``lake_open_10k_runs_s``: ``Lake(root).connect()`` (what every command does first; target 0.3 s):
  both of the above, and one DuckDB view per table over every healthy run's files;
* ``lake_query_10k_runs_s``: ``cyclo query runs`` end to end as the command runs it: connect, the
  runs query, its rows formatted (target 1 s);
* ``lake_reliability_1e7_rows_s``: ``run_query(lake, "reliability")`` over every results row of the
  lake, Clopper-Pearson bounds included (target 2 s): the median of ``reliability_repeat``; ``_first_s``
  the first of them (the process's lazy imports included), ``_cpu_s`` the median CPU seconds of all
  the process's threads (DuckDB's), which the other processes' load does not inflate as much as the
  wall; ``lake_load_1min`` the load average when it ended.
"""
from __future__ import annotations

import os
import shutil
import statistics
import time
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from pipelines.lake.compact import compact
from pipelines.lake.store import MANIFEST_FILE, Lake, canonical_json, code_version, make_run_id
from pipelines.lake.schema import file_schema


def _results(rows: int, rng: np.random.Generator, sample_run_id: str) -> pa.Table:
    ke = rng.gamma(4.0, 10.0, rows)
    bl = rng.gamma(4.0, 12.0, rows)
    interfering = rng.random(rows) < 1e-3
    data = {
        "sample_run_id": [sample_run_id] * rows, "sample_index": np.arange(rows, dtype=np.int64),
        "serial": pa.nulls(rows, pa.string()), "max_ke_arcsec": ke, "max_backlash_arcsec": bl,
        "is_interfering": interfering, "n_interfering_angles": interfering.astype(np.int32),
        "min_clearance_mm": rng.normal(0.01, 0.003, rows), "solver": ["exact"] * rows,
        "start_deg": np.zeros(rows), "stop_deg": np.full(rows, 360.0), "step_deg": np.full(rows, 1.0),
        "ke_limit_arcsec": np.full(rows, 90.0), "backlash_limit_arcsec": np.full(rows, 110.0),
        "is_ke_failure": interfering | (ke > 90.0), "is_backlash_failure": interfering | (bl > 110.0),
        "is_binding": pa.nulls(rows, pa.bool_()), "max_binding_overlap_arcsec": pa.nulls(rows, pa.float64()),
        "maxima_method": ["suprema"] * rows,
    }
    return pa.table(data)


def fixture_root(runs: int, rows: int) -> Path:
    base = os.environ.get("CYCLO_BENCH_LAKE")
    if base:
        return Path(base)
    return Path.home() / ".cache" / "cyclo" / f"bench-lake-{runs}x{rows}"


def build_fixture(root: Path, runs: int = 10_000, rows: int = 1_000, seed: int = 21) -> Path:
    """A lake of ``runs`` evaluate runs of ``rows`` results rows each at ``root`` (reused if complete)."""
    done = root / "_fixture_complete"
    compacted = any((root / "segments").glob("segment=*"))  # a marker shared by a hard-linked copy is no proof
    if done.is_file() and done.read_text() == f"{runs} {rows} compacted" and compacted:
        return root
    if done.is_file() and done.read_text() == f"{runs} {rows} compacted":  # marker without segments: compact
        done.unlink()
        compact(Lake(root))
        done.write_text(f"{runs} {rows} compacted")
        return root
    if done.is_file() and done.read_text() == f"{runs} {rows}":  # built before compaction: compacted now
        compact(Lake(root))
        done.write_text(f"{runs} {rows} compacted")
        return root
    shutil.rmtree(root, ignore_errors=True)
    rng = np.random.default_rng(seed)
    lake = Lake(root)
    params = {"sample_run_id": "sample-20260101T000000000-00000000", "step_deg": 1.0, "night": 0}
    with lake.run("evaluate", params, seed=None) as w:
        w.write("results", _results(rows, rng, params["sample_run_id"]))
    template = next(lake.runs_dir.iterdir())
    files = [p.relative_to(template) for p in template.rglob("*.parquet") if p.name != MANIFEST_FILE]
    tables = canonical_json({"results": rows})
    version = code_version()
    start = datetime(2026, 1, 1, tzinfo=timezone.utc)
    schema = file_schema("runs")
    for i in range(1, runs):
        created = start + timedelta(minutes=53 * i)
        p = dict(params, night=i)
        run_id = make_run_id("evaluate", p, None, created)
        d = lake.runs_dir / f"run_id={run_id}"
        for f in files:
            (d / f).parent.mkdir(parents=True, exist_ok=True)
            os.link(template / f, d / f)
        manifest = pa.Table.from_pydict({
            "kind": ["evaluate"], "status": ["committed"], "created_at_utc": [created],
            "committed_at_utc": [created + timedelta(seconds=30)], "seed": [None],
            "parameters_json": [canonical_json(p)], "code_version": [version], "tables_json": [tables]},
            schema=schema)
        pq.write_table(manifest, d / MANIFEST_FILE, compression="zstd")
    done.write_text(f"{runs} {rows}")
    compact(Lake(root))  # what `cyclo lake compact` does to a year of nights: a few segments
    done.write_text(f"{runs} {rows} compacted")
    return root


def _median(fn, repeat: int) -> float:
    return _timed(fn, repeat)[0]


def _timed(fn, repeat: int) -> tuple[float, float, float]:
    """(median wall s, median CPU s of this process, all its threads (DuckDB's included), first wall s)."""
    walls, cpus = [], []
    for _ in range(repeat):
        c, t = os.times(), time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t)
        c2 = os.times()
        cpus.append(c2.user - c.user + c2.system - c.system)
    return statistics.median(walls), statistics.median(cpus), walls[0]


def bench_lake(runs: int = 10_000, rows: int = 1_000, repeat: int = 3, reliability_repeat: int = 3) -> dict:
    """Open, ``query runs`` and a reliability query of a lake of ``runs`` runs (fixture built once)."""
    import io
    from contextlib import redirect_stdout

    from pipelines.views.table_text import print_table
    from pipelines.lake.queries import run_query

    t = time.perf_counter()
    root = build_fixture(fixture_root(runs, rows), runs, rows)
    build_s = time.perf_counter() - t
    Lake(root).connect().close()  # a first open (builds the index where there is one to build)

    def open_():
        Lake(root).connect().close()

    def query_runs():
        df = run_query(Lake(root), "runs")
        with redirect_stdout(io.StringIO()):
            print_table(df.select(["run_id", "kind", "lot", "created_utc", "seed"]))
        assert df.height == runs, df.height

    def reliability():
        df = run_query(Lake(root), "reliability")
        assert df.height == runs, df.height

    from pipelines.lake import catalog

    def read_index():  # the O(1) part of opening: the index, runs/ and _staging
        catalog.reconcile(root)

    rec = catalog.reconcile(root)
    index = rec.table

    def verify():  # the damage check: one stat per file, table directory and manifest of runs holding their
        assert not catalog.verify(root / "runs", index, rec.segments)  # own files, and of each segment

    classic = index.filter(pc.is_null(index.column("segment")))
    stats = classic.num_rows + sum(len(d) + len(f) for d, f in zip(classic.column("table_dirs").to_pylist(),
                                                                    classic.column("files").to_pylist()))
    stats += sum(1 + len(e["table_dirs"]) + len(e["files"]) for e in rec.segments)
    tag = f"{runs // 1000}k" if runs % 1000 == 0 else str(runs)
    rel = f"lake_reliability_{runs * rows:.0e}_rows".replace("+", "")
    rel_wall, rel_cpu, rel_first = _timed(reliability, reliability_repeat)
    return {
        f"lake_fixture_{tag}_runs_build_s": build_s,
        f"lake_index_read_{tag}_runs_s": _median(read_index, repeat),
        f"lake_verify_{tag}_runs_s": _median(verify, repeat),
        f"lake_verify_{tag}_runs_stats": stats,
        f"lake_open_{tag}_runs_s": _median(open_, repeat),
        f"lake_query_{tag}_runs_s": _median(query_runs, repeat),
        f"{rel}_s": rel_wall,
        f"{rel}_first_s": rel_first,  # the first call of the process: its lazy imports included
        f"{rel}_cpu_s": rel_cpu,  # CPU seconds of every thread: comparable under another load
        "lake_load_1min": os.getloadavg()[0],
    }
