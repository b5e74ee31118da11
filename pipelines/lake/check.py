"""Integrity of a lake: find damaged or inconsistent runs and leftovers, and quarantine them.

:func:`check_lake` reads every committed run (manifest, row counts against ``tables_json``, and,
unless ``quick``, every row group of every file), the ``_staging`` and ``_trash`` directories and
index files left half-written. Replaced runs kept in ``_history`` are not problems (``cyclo lake gc``).
:func:`repair_lake` moves what it found into ``<root>/_quarantine/<UTC time>/`` (same relative
paths): nothing is deleted, and the lake's readers no longer see the moved runs.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from .schema import LEGACY_COLUMNS, PARTITION_COLUMN
from .catalog import COMPACT_JOURNAL, INDEX_FILE, POINTER_FILE, SEGMENT_PREFIX, SEGMENTS_DIR, read_pointer, scan_segment
from .store import MANIFEST_FILE, Lake, _one_line, staging_is_dead

QUARANTINE = "_quarantine"


@dataclass(frozen=True)
class Finding:
    """One problem: ``kind`` is damaged (unreadable), inconsistent (counts differ), leftover, or
    old-schema (written before a column rename: readable with the SQL of docs/ARCHITECTURE.md, not
    quarantined by :func:`repair_lake`)."""

    kind: str
    path: Path
    message: str
    run_id: str | None = None

    def __str__(self) -> str:
        who = f"run {self.run_id}: " if self.run_id else ""
        return f"{self.kind}: {who}{self.path}: {self.message}"


def _rows(path: Path, quick: bool) -> int:
    """Rows of one parquet file: from its footer, and (unless ``quick``) by decoding every row group."""
    pf = pq.ParquetFile(path)
    if not quick:
        for i in range(pf.num_row_groups):
            pf.read_row_group(i, use_threads=False)
    return pf.metadata.num_rows


def _legacy_columns(table: str, path: Path) -> list[str]:
    """Column names of ``path`` that ``table`` had before a rename."""
    old = LEGACY_COLUMNS.get(table, {})
    return [n for n in pq.read_schema(path).names if n in old] if old else []


def _segment_counts(seg_dir: Path, quick: bool) -> tuple[dict, list[Finding]]:
    """(run id -> table -> rows) of one segment read from its files (every row group unless
    ``quick``: then only the run_id column), and its problems."""
    counts: dict[str, dict[str, int]] = {}
    out = []
    entry = scan_segment(seg_dir)
    if entry is None:
        return counts, [Finding("leftover", seg_dir, "not a segment (no manifest)")]
    if entry["problem"] is not None:
        out.append(Finding("damaged", seg_dir, entry["problem"]))
        return counts, out
    for f in entry["files"]:
        path = seg_dir / f["table"] / f["name"]
        try:
            if not quick:
                _rows(path, quick=False)
            ids = pq.read_table(path, columns=[PARTITION_COLUMN]).column(PARTITION_COLUMN)
            for rid, n in zip(*(lambda vc: (vc.field("values").to_pylist(), vc.field("counts").to_pylist()))(
                    pc.value_counts(ids))):
                counts.setdefault(rid, {})[f["table"]] = counts.get(rid, {}).get(f["table"], 0) + n
        except (pa.ArrowException, OSError, ValueError, KeyError) as exc:
            out.append(Finding("damaged", path, f"unreadable ({_one_line(exc)})"))
            return {}, out
    return counts, out


def check_run(run_dir: Path, quick: bool = False, segments: dict | None = None) -> list[Finding]:
    """Problems of one directory under ``runs/`` (``segments``: segment id -> (run id -> table ->
    rows) of the segments checked so far, for compacted runs)."""
    run_id = run_dir.name.split("=", 1)[1] if run_dir.name.startswith(PARTITION_COLUMN + "=") else None
    manifest = run_dir / MANIFEST_FILE
    if run_id is None or not manifest.is_file():
        return [Finding("leftover", run_dir, "not a committed run (no run_id=<id> directory with a manifest)", run_id)]
    try:
        row = pq.read_table(manifest).to_pylist()
        if len(row) != 1:
            raise ValueError(f"{len(row)} manifest rows, expected 1")
        declared = json.loads(row[0]["tables_json"])
    except (pa.ArrowException, OSError, ValueError, KeyError, TypeError) as exc:
        return [Finding("damaged", manifest, f"unreadable manifest ({_one_line(exc)})", run_id)]
    sid = read_pointer(run_dir)
    if sid is not None:  # compacted: its rows in its segment, its own table directories left over
        out = [Finding("leftover", p, "a compacted run's own files (the next compaction or `lake repair` moves them)")
               for p in sorted(run_dir.iterdir()) if p.is_dir()]
        seg_dir = run_dir.parent.parent / SEGMENTS_DIR / f"{SEGMENT_PREFIX}{sid}"
        if segments is None:
            segments = {}
        if sid not in segments:
            segments[sid] = _segment_counts(seg_dir, quick)[0] if seg_dir.is_dir() else None
        counts = segments[sid]
        if counts is None:
            return out + [Finding("damaged", run_dir / POINTER_FILE, f"its segment {seg_dir} is missing", run_id)]
        have = counts.get(run_id, {})
        want = {t: n for t, n in declared.items() if n}
        if not counts and seg_dir.is_dir():
            return out + [Finding("damaged", run_dir / POINTER_FILE, f"its segment {seg_dir} is damaged", run_id)]
        if have != want:
            return out + [Finding("inconsistent", run_dir / POINTER_FILE,
                                  f"the manifest lists {want} rows, its segment {seg_dir} holds {have}", run_id)]
        return out
    out, old = [], []
    found = {}
    for table_dir in sorted(p for p in run_dir.iterdir() if p.is_dir()):
        total = 0
        for f in sorted(table_dir.glob("part-*.parquet")):
            try:
                total += _rows(f, quick)
                legacy = _legacy_columns(table_dir.name, f)
            except (pa.ArrowException, OSError, ValueError) as exc:
                out.append(Finding("damaged", f, f"unreadable ({_one_line(exc)})", run_id))
                total = None
                break
            if legacy:
                renames = LEGACY_COLUMNS[table_dir.name]
                old.append(Finding("old-schema", f, "written before the column rename: "
                                   + ", ".join(f"{n} is now {renames[n]}" for n in legacy), run_id))
        found[table_dir.name] = total
    if out:
        return out
    out = old
    for table in sorted(set(declared) | set(found)):
        want, have = declared.get(table), found.get(table)
        if want is None:
            out.append(Finding("inconsistent", run_dir / table, f"table {table} ({have} rows) is not in the manifest",
                               run_id))
        elif have is None:
            out.append(Finding("inconsistent", run_dir / table,
                               f"the manifest lists {want} rows of {table}, the run has no such table", run_id))
        elif want != have:
            out.append(Finding("inconsistent", run_dir / table,
                               f"the manifest lists {want} rows of {table}, the files hold {have}", run_id))
    return out


def check_lake(lake: Lake, quick: bool = False) -> list[Finding]:
    """Every problem of the lake (empty: all runs readable and consistent, nothing left over)."""
    lake.require()
    out = []
    segments: dict = {}
    if lake.segments_dir.is_dir():
        for d in sorted(lake.segments_dir.iterdir()):
            if d.is_dir() and d.name.startswith(SEGMENT_PREFIX):
                counts, found = _segment_counts(d, quick)
                segments[d.name[len(SEGMENT_PREFIX):]] = counts
                out += found
            else:
                out.append(Finding("leftover", d, "not a segment"))
    if lake.runs_dir.is_dir():
        for d in sorted(lake.runs_dir.iterdir()):
            out += check_run(d, quick, segments) if d.is_dir() else [Finding("leftover", d, "a file among the runs")]
    if lake.staging_dir.is_dir():
        for p in sorted(lake.staging_dir.iterdir()):
            if p.name.endswith(".commit"):
                out.append(Finding("leftover", p, "unfinished commit (the next write rolls it forward)"))
            elif p.name.endswith(COMPACT_JOURNAL):
                out.append(Finding("leftover", p, "unfinished compaction (the next write finishes it)"))
            elif not p.is_dir() or staging_is_dead(p):
                out.append(Finding("leftover", p, "staging of a writer that is gone"))
    trash = lake.root / "_trash"
    if trash.is_dir():
        out += [Finding("leftover", p, "replaced run not yet deleted") for p in sorted(trash.iterdir())
                if not p.name.startswith("compacted-")]  # compacted runs' own files: `cyclo lake gc` deletes them
    for p in sorted(lake.root.glob(f"{INDEX_FILE}.*.tmp")):
        pid = p.name[len(INDEX_FILE) + 1:].split(".", 1)[0]
        if not pid.isdigit() or not os.path.exists(f"/proc/{pid}"):
            out.append(Finding("leftover", p, "index being written by a process that is gone"))
    return out


def repair_lake(lake: Lake, quick: bool = False) -> list[tuple[Path, Path]]:
    """Move every damaged, inconsistent or left-over path into the quarantine; returns (from, to) pairs.

    Unfinished commits are rolled forward first (they are complete runs), after the replaced
    runs they would delete are moved away. Runs that are being written are left alone.
    """
    lake.require()
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S%fZ")
    target_root = lake.root / QUARANTINE / stamp
    moves = []

    def move(path: Path) -> None:
        target = target_root / path.relative_to(lake.root)
        target.parent.mkdir(parents=True, exist_ok=True)
        os.rename(path, target)
        moves.append((path, target))

    with lake._lock():
        trash = lake.root / "_trash"
        if trash.is_dir():
            for p in sorted(trash.iterdir()):
                move(p)
        if lake.staging_dir.is_dir():
            for journal in sorted(lake.staging_dir.glob("*.commit")):
                lake._roll_forward(journal)
        done = set()
        for f in check_lake(lake, quick):
            if f.kind == "old-schema":
                continue  # readable, only under older names: never quarantined
            path = f.path
            if f.kind == "leftover" and f.run_id is not None and path.parent.parent == lake.runs_dir:
                pass  # a compacted run's own table directory: moved alone
            elif path.is_relative_to(lake.segments_dir) and path != lake.segments_dir:
                path = lake.segments_dir / path.relative_to(lake.segments_dir).parts[0]
            elif f.run_id is not None or path.parent == lake.runs_dir:
                path = lake.runs_dir / path.relative_to(lake.runs_dir).parts[0]
            if path not in done and path.exists():
                done.add(path)
                move(path)
        lake._write_index()
    return moves
