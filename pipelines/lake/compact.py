"""Compaction: many small committed runs into a few large files (a *segment*), every run still a run.

A lake of a year of nights holds thousands of runs of a few thousand rows each: one file per table
per run makes every query open thousands of files (a reliability query over 10^7 rows of 10 000
runs read 10 000 footers). :func:`compact` moves the rows of the small runs into segments::

    <root>/segments/segment=<id>/manifest.parquet        the member runs' manifest rows (with run_id)
    <root>/segments/segment=<id>/<table>/part-00000.parquet  their rows, sorted by run_id, with a run_id column
    <root>/runs/run_id=<id>/manifest.parquet              each run keeps its directory and manifest ...
    <root>/runs/run_id=<id>/_segment                      ... and names the segment holding its rows

So every run stays addressable by its id (``has_run``, ``read``, ``iter_batches``, ``-p run_id=``),
is replaced, kept in ``_history``, restored or quarantined as before (its directory moves; the
segment's rows of a run whose directory no longer names it are left out of every read), and is
damaged when a file of its segment is (checked against the index like a run's own files).
The rows are the same values in the same order per run, so every query gives the same table
before and after (tests/test_lake_compact.py); :func:`uncompact` writes runs back as their own files.

Crash safety (each step a ``_step`` the tests kill a real process at): the segment is written and
fsynced in ``_staging``, then a journal ``_staging/compact-<id>.compact`` names it and the runs with
their directory inodes, then the segment is renamed into ``segments/``, then each run gets its
``_segment`` file (written and renamed: atomic), its own table directories moved to
``_trash/`` (deleted by ``cyclo lake gc``: a query already reading them keeps working), then
the index is rewritten and the journal removed. A run's state is always whole: before its
``_segment`` file it reads its own files, after it the segment's (its table directories, if
still there, are ignored). The next writer (or a reader when the lock is free) rolls an
unfinished compaction forward, or removes its staging if the segment was not yet in place.
"""
from __future__ import annotations

import json
import os
import shutil
import socket
import uuid
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from . import catalog, layout, store
from .schema import PARTITION_COLUMN, TABLES, file_schema

#: a run is compacted when it holds at most this many rows in all (the runs of a night)
SMALL_RUN_ROWS = store.ROW_GROUP_ROWS
#: rows of the largest table of one segment
SEGMENT_ROWS = 8 * store.FILE_ROWS
#: a segment whose largest table holds fewer rows is merged with the other small ones (and small runs)
SMALL_SEGMENT_ROWS = SEGMENT_ROWS // 2
#: :func:`auto_compact` (the nightly's end) compacts once this many small runs hold their own files ...
AUTO_COMPACT_RUNS = 64
#: ... or this many small segments are in the lake (a year of nights: a few segments, not 365)
AUTO_MERGE_SEGMENTS = 8


def _segment_schema(table: str) -> pa.Schema:
    return pa.schema([pa.field(PARTITION_COLUMN, pa.string(), nullable=False), *file_schema(table)])


def _eligible(snap: "catalog.Snapshot", max_run_rows: int) -> list[dict]:
    """Healthy runs holding their own files, small, every table registered with the declared columns."""
    out = []
    for row in snap.classic.select(["run_id", "tables_json", "files", "segment"]).to_pylist():
        try:
            tables = json.loads(row["tables_json"])
        except (TypeError, ValueError):
            continue
        if not tables or sum(tables.values()) > max_run_rows:
            continue
        ok = True
        for f in row["files"]:
            schema = TABLES.get(f["table"])
            if schema is None or f["table"] == "runs":
                ok = False
                break
            have = set(f["columns"].split(",")) if f["columns"] else set()
            want = file_schema(f["table"])
            if f["table"] == "samples" and layout.is_legacy(have):  # before the one layout: upgraded as moved
                have = (have - set(layout.LEGACY_SCALAR_COLUMNS)) | set(layout.UPGRADED_COLUMNS)
            if have - set(want.names) or any(not fld.nullable for fld in want if fld.name not in have):
                ok = False  # old-schema columns, or a table written under another schema: left as it is
                break
        if ok and set(tables) == {f["table"] for f in row["files"]}:
            out.append({"run_id": row["run_id"], "tables": tables, "files": row["files"]})
    return sorted(out, key=lambda r: r["run_id"])


def _small_segments(snap: "catalog.Snapshot", below_rows: int) -> set[str]:
    """Healthy segments whose largest table holds fewer than ``below_rows`` rows."""
    return {e["segment"] for e in snap.segments if max(e["tables"].values(), default=0) < below_rows}


def _segment_members(snap: "catalog.Snapshot", segments: set[str]) -> list[dict]:
    """The healthy runs whose rows are in ``segments`` (read back through :meth:`Lake.iter_batches`)."""
    out = []
    for row in snap.healthy.select(["run_id", "tables_json", "segment"]).to_pylist():
        if row["segment"] in segments:
            out.append({"run_id": row["run_id"], "tables": json.loads(row["tables_json"]), "files": None,
                        "segment": row["segment"]})
    return out


def _groups(runs: list[dict], segment_rows: int) -> list[list[dict]]:
    groups, current, rows = [], [], {}
    for r in runs:
        grown = {t: rows.get(t, 0) + n for t, n in r["tables"].items()}
        if current and max(grown.values()) > segment_rows:
            groups.append(current)
            current, grown = [], dict(r["tables"])
        current.append(r)
        rows = grown
    if current:
        groups.append(current)
    return groups


def _read_run_table(lake: "store.Lake", run_id: str, table: str, files: list[dict] | None) -> pa.Table:
    """One run's rows of ``table`` with a leading run_id column: from its own ``files``, or (None) from
    the segment holding them."""
    schema = file_schema(table)
    parts = []
    if files is None:
        parts = [pa.Table.from_batches([b]) if isinstance(b, pa.RecordBatch) else b
                 for b in lake.iter_batches(table, run_id)]
        files = []
    for f in sorted((f for f in files if f["table"] == table), key=lambda f: f["name"]):
        path = lake.run_dir(run_id) / table / f["name"]
        with store._reading(path):
            t = pq.read_table(path)
        if table == "samples":  # a lake written before the one samples layout: moved in it
            t = layout.upgrade_samples(t)
        for fld in schema:
            if fld.name not in t.column_names:
                t = t.append_column(fld, pa.nulls(t.num_rows, fld.type))
        parts.append(t.select(schema.names).cast(schema))
    t = pa.concat_tables(parts) if parts else schema.empty_table()
    return t.add_column(0, _segment_schema(table).field(0), pa.array([run_id] * t.num_rows, pa.string()))


class _PartWriter:
    """Rows appended in order into ``part-NNNNN.parquet`` files of at most ``FILE_ROWS`` rows, in row
    groups of ``ROW_GROUP_ROWS`` rows (many small runs' rows buffered into one row group: a reader's
    cost grows with the number of row groups)."""

    def __init__(self, directory: Path, schema: pa.Schema, written: list[Path]):
        self.directory, self.schema, self.written = directory, schema, written
        self.pending: list[pa.Table] = []
        self.pending_rows = 0
        self.part, self.in_part, self.writer = -1, 0, None

    def add(self, t: pa.Table) -> None:
        self.pending.append(t)
        self.pending_rows += t.num_rows
        while self.pending_rows >= store.ROW_GROUP_ROWS:
            self._flush(store.ROW_GROUP_ROWS)

    def _flush(self, rows: int) -> None:
        buf = pa.concat_tables(self.pending) if self.pending else self.schema.empty_table()
        if self.writer is None or self.in_part >= store.FILE_ROWS:
            if self.writer is not None:
                self.writer.close()
            self.part += 1
            path = self.directory / store._PART.format(self.part)
            self.writer = pq.ParquetWriter(path, self.schema, compression="zstd", write_statistics=True)
            self.written.append(path)
            self.in_part = 0
        rows = min(rows, buf.num_rows, store.FILE_ROWS - self.in_part)
        if rows:
            self.writer.write_table(buf.slice(0, rows), row_group_size=store.ROW_GROUP_ROWS)
        self.in_part += rows
        rest = buf.slice(rows)
        self.pending = [rest] if rest.num_rows else []
        self.pending_rows = rest.num_rows

    def close(self) -> None:
        while self.pending_rows or self.writer is None:
            self._flush(store.ROW_GROUP_ROWS)
        self.writer.close()


def _write_segment(lake: "store.Lake", group: list[dict], manifest: pa.Table, staging: Path) -> None:
    """The segment of ``group`` (runs sorted by id) in ``staging``: every table, the manifest; fsynced."""
    tables = sorted({t for r in group for t in r["tables"]})
    written: list[Path] = []
    for table in tables:
        schema = _segment_schema(table)
        (staging / table).mkdir(parents=True)
        out = _PartWriter(staging / table, schema, written)
        counts = {}
        for r in group:
            if table in r["tables"]:
                t = _read_run_table(lake, r["run_id"], table, r["files"])
                counts[r["run_id"]] = t.num_rows
                out.add(t)
        out.close()
        for r in group:  # the rows read are the rows the manifest lists (else nothing is compacted)
            if table in r["tables"] and counts.get(r["run_id"]) != r["tables"][table]:
                raise store.LakeError(f"run {r['run_id']}: {counts.get(r['run_id'])} rows of {table} read, its manifest "
                                      f"lists {r['tables'][table]}; nothing was compacted")
    pq.write_table(manifest, staging / store.MANIFEST_FILE, compression="zstd")
    written.append(staging / store.MANIFEST_FILE)
    for p in written:
        store._fsync(p)
    for d in {p.parent for p in written} | {staging}:
        store._fsync(d)


def _manifest_rows(snap: "catalog.Snapshot", run_ids: list[str]) -> pa.Table:
    schema = store.TABLES["runs"]
    t = snap.healthy.filter(pc.is_in(snap.healthy.column("run_id"), pa.array(run_ids, pa.string())))
    t = t.select(schema.names).cast(schema)
    return t.take(pc.sort_indices(t, sort_keys=[("run_id", "ascending")]))


def compact(lake: "store.Lake", max_run_rows: int = SMALL_RUN_ROWS, segment_rows: int = SEGMENT_ROWS,
            min_runs: int = 2, merge_below_rows: int = SMALL_SEGMENT_ROWS, merge_segments: int = 2,
            due: "Callable[[int, int], bool] | None" = None) -> list[tuple[str, list[str]]]:
    """Move the rows of every healthy run of at most ``max_run_rows`` rows, and those of the segments
    smaller than ``merge_below_rows`` rows when there are at least ``merge_segments`` of them (merged:
    their runs point at the new segment, the old ones are left for ``cyclo lake gc``), into segments
    of at most ``segment_rows`` rows per table (fewer than ``min_runs`` small runs and no segments to
    merge: nothing to do).
    ``due(small runs, small segments)``: compact only if it returns True (checked under the lock).
    Returns (segment id, its run ids) per segment written. Damaged runs, runs of tables no module
    declares and old-schema runs are left as they are."""
    if max_run_rows < 1 or segment_rows < 1:
        raise store.LakeError("compact: max_run_rows and segment_rows must be >= 1")
    lake.require()
    done = []
    with lake._lock():
        lake._recover_locked()
        lake._invalidate()
        rec = catalog.reconcile(lake.root, force_listing=True)
        damaged = catalog.verify(lake.runs_dir, rec.table, rec.segments)
        healthy = rec.table.filter(pa.array([r not in damaged for r in rec.table.column("run_id").to_pylist()],
                                            pa.bool_()))
        snap = catalog.Snapshot(rec.table, healthy, damaged, rec.segments)
        runs = _eligible(snap, max_run_rows)
        small = _small_segments(snap, merge_below_rows) if merge_below_rows > 0 else set()
        if due is not None and not due(len(runs), len(small)):
            return []
        if len(small) < max(2, merge_segments):
            small = set()  # too few small segments to merge: the small runs alone
        if not small and len(runs) < min_runs:
            return []
        runs = sorted(runs + _segment_members(snap, small), key=lambda r: r["run_id"])
        inodes = dict(zip(rec.table.column("run_id").to_pylist(), rec.table.column("inode").to_pylist()))
        lake.segments_dir.mkdir(exist_ok=True)
        for group in _groups(runs, segment_rows):
            now = datetime.now(timezone.utc)
            sid = f"{now:%Y%m%dT%H%M%S%f}-{uuid.uuid4().hex[:8]}"
            ids = [r["run_id"] for r in group]
            staging = lake.staging_dir / f"{catalog.SEGMENT_PREFIX}{sid}.{os.getpid()}.{uuid.uuid4().hex[:8]}"
            staging.mkdir(parents=True)
            (staging / "_writer.json").write_text(json.dumps(
                {"segment": sid, "pid": os.getpid(), "host": socket.gethostname(),
                 "start": store._process_start(os.getpid())}))
            try:
                _write_segment(lake, group, _manifest_rows(snap, ids), staging)
            except OSError as exc:
                shutil.rmtree(staging, ignore_errors=True)
                raise store._io_error(exc, staging, f"writing segment {sid}") from exc
            except BaseException:
                shutil.rmtree(staging, ignore_errors=True)
                raise
            store._step("segment written")
            journal = lake.staging_dir / f"compact-{sid}{catalog.COMPACT_JOURNAL}"
            journal.write_text(json.dumps({"op": "compact", "segment": sid, "staging": staging.name,
                                           "runs": {rid: inodes[rid] for rid in ids}}))
            store._fsync(journal)
            store._fsync(lake.staging_dir)
            store._step("compaction journal written")
            store.roll_compaction(lake, journal)
            done.append((sid, ids))
    return done


def uncompact(lake: "store.Lake", run_ids: list[str] | None = None) -> list[str]:
    """Write compacted runs (all, or ``run_ids``) back as their own files, the rows read from their
    segments; returns the run ids. Undoes :func:`compact` (the segments stay until ``cyclo lake gc``)."""
    lake.require()
    with lake._lock():
        lake._recover_locked()
        lake._invalidate()
        rec = catalog.reconcile(lake.root, force_listing=True)
        t = rec.table.filter(pc.invert(pc.is_null(rec.table.column("segment"))))
        rows = {r["run_id"]: r for r in t.select(["run_id", "segment", "tables_json"]).to_pylist()}
        if run_ids is not None:
            unknown = [r for r in run_ids if r not in rows]
            if unknown:
                raise store.LakeError(f"run {unknown[0]!r} is not a compacted run of the lake at {lake.root}")
            rows = {r: rows[r] for r in run_ids}
        if not rows:
            return []
        damaged = catalog.verify(lake.runs_dir, t, rec.segments)
        bad = sorted(set(rows) & set(damaged))
        if bad:
            raise store.LakeError(f"run {bad[0]} is damaged ({damaged[bad[0]]}); nothing was written back")
        journal = lake.staging_dir / f"uncompact-{uuid.uuid4().hex[:8]}{catalog.COMPACT_JOURNAL}"
        lake.staging_dir.mkdir(parents=True, exist_ok=True)
        journal.write_text(json.dumps({"op": "uncompact", "runs": {r: rows[r]["segment"] for r in sorted(rows)}}))
        store._fsync(journal)
        first = True
        for rid in sorted(rows):
            d = lake.run_dir(rid)
            for table, n in sorted(json.loads(rows[rid]["tables_json"]).items()):
                target = d / table
                if target.exists():
                    shutil.rmtree(target)
                target.mkdir()
                part, written, writer = 0, 0, None
                for batch in lake.iter_batches(table, rid):
                    if writer is None or written >= store.FILE_ROWS * (part + 1):
                        if writer is not None:
                            writer.close()
                            part += 1
                        writer = pq.ParquetWriter(target / store._PART.format(part), file_schema(table),
                                                  compression="zstd", write_statistics=True)
                    writer.write_table(batch, row_group_size=store.ROW_GROUP_ROWS)
                    written += batch.num_rows
                if writer is None:
                    writer = pq.ParquetWriter(target / store._PART.format(0), file_schema(table), compression="zstd")
                writer.close()
                if written != n:
                    raise store.LakeError(f"run {rid}: {written} rows of {table} in its segment, its manifest lists {n}")
                for p in target.iterdir():
                    store._fsync(p)
                store._fsync(target)
            if first:
                store._step("first run's files written back")
            (d / catalog.POINTER_FILE).unlink()
            store._fsync(d)
            if first:
                store._step("first run holds its own files again")
                first = False
        lake._write_index()
        journal.unlink()
        lake._invalidate()
        return sorted(rows)


def auto_compact(lake: "store.Lake", runs: int = AUTO_COMPACT_RUNS, segments: int = AUTO_MERGE_SEGMENTS
                 ) -> list[tuple[str, list[str]]]:
    """:func:`compact` when at least ``runs`` small runs hold their own files or ``segments`` small
    segments are in the lake (run at the nightly's end: a year of nights stays a few segments);
    else nothing. Atomic and crash-safe as :func:`compact` is."""
    if runs < 1 or segments < 2:
        raise store.LakeError("auto_compact: runs must be >= 1 and segments >= 2")
    return compact(lake, merge_segments=segments,
                   due=lambda n_runs, n_segments: n_runs >= runs or n_segments >= segments)
