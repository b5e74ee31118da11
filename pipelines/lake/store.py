"""The parquet lake: staged writes, atomic commit, committed-only reads, DuckDB views.

Layout (one directory per committed run, so a run appears or disappears with one rename)::

    <root>/runs/run_id=<id>/manifest.parquet          the run's row of the ``runs`` table
    <root>/runs/run_id=<id>/<table>/part-00000.parquet  its rows of <table> (no run_id column)
    <root>/_staging/<id>.<pid>.<nonce>/               a run being written (invisible)
    <root>/_staging/<id>.<pid>.<nonce>.commit         commit journal while it is renamed in
    <root>/_index.parquet                             index of the committed runs (catalog.py)
    <root>/_history/<UTC time>.run_id=<id>/           replaced runs, kept ``[lake] keep_replaced_days``
    <root>/_quarantine/<UTC time>/                    damaged runs moved away by ``cyclo lake repair``

Run ids are chosen, and replacements checked (see :class:`Lake`), under the lake's lock when a run
starts and again at its commit. Commit protocol: every table is written into the staging directory, files are fsynced, the
manifest row (status ``committed``) is written next to them, a journal file is written, the
previous run of the same id (if any) is renamed into ``_history``, the staging directory is
renamed to ``runs/run_id=<id>``, the index is rewritten and the journal removed. A crash before the
journal leaves only staging (removed by the next writer once the writing process is dead); a crash
after it is rolled forward by the next writer, and readers read a journaled run from its files
until then. Two commands writing one explicit run id at once: the second is refused when it
starts (the first one's staging is alive) or at its commit (the run changed since it started), so
neither run is lost silently. Readers see ``runs/*`` only, so plain DuckDB and polars see committed runs only::

    SELECT * FROM read_parquet('data/lake/runs/*/results/*.parquet', hive_partitioning = true)
    pl.scan_parquet('data/lake/runs/*/results/*.parquet', hive_partitioning=True)
"""
from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import time
import uuid
from contextlib import contextmanager
from datetime import datetime, timedelta, timezone
from functools import lru_cache
from pathlib import Path
from typing import Callable, Iterator

import polars as pl
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from . import catalog, layout
from .schema import PARTITION_COLUMN, TABLES, file_schema, table_schema

ROW_GROUP_ROWS = 65_536
FILE_ROWS = 16 * ROW_GROUP_ROWS
MANIFEST_FILE = "manifest.parquet"
_RUN_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,127}")  # used with fullmatch: "$" would admit a final "\n"
_PART = "part-{:05d}.parquet"
_URL = re.compile(r"[A-Za-z][A-Za-z0-9+.-]+:/")  # s3://b/x (a Path folds "//" into "/"); not C:/ (one letter)
HISTORY_DIR = "_history"
KEEP_REPLACED_DAYS = 30


def _step(name: str) -> None:
    """A named step of a commit (a no-op; the crash tests kill the process at each one)."""


def history_stamp(now: datetime | None = None) -> str:
    return (now or datetime.now(timezone.utc)).strftime("%Y%m%dT%H%M%S%fZ")


def parse_history_name(name: str) -> tuple[str, datetime] | None:
    """(run id, replaced at) of a ``_history`` entry name ``<UTC time>.run_id=<id>``, else None."""
    stamp, sep, rid = name.partition(".run_id=")
    try:
        return (rid, datetime.strptime(stamp, "%Y%m%dT%H%M%S%fZ").replace(tzinfo=timezone.utc)) if sep else None
    except ValueError:
        return None


class LakeError(ValueError):
    """Bad use of the lake (unknown run or table, data not matching the declared schema)."""


class RunConflict(LakeError):
    """A run the lake refuses to commit: it would replace or duplicate ``existing`` (a run id)."""

    def __init__(self, message: str, existing: str | None = None):
        super().__init__(message)
        self.existing = existing


def _io_error(exc: OSError, path: Path, doing: str) -> LakeError:
    """``exc`` (raised while ``doing`` at ``path``) as a one-line :class:`LakeError` saying what to do."""
    reason = os.strerror(exc.errno) if exc.errno else str(exc)
    hint = {errno.ENOSPC: "free disk space", errno.EDQUOT: "free disk space (quota exceeded)",
            errno.EFBIG: "free disk space or raise the file-size limit (ulimit -f)",
            errno.EROFS: "the file system is read-only: give --lake a writable directory",
            errno.EACCES: "no write permission: give --lake a writable directory",
            errno.EPERM: "no write permission: give --lake a writable directory"}.get(exc.errno, "check the disk")
    return LakeError(f"{path}: {doing} failed ({reason}): {hint}; nothing was committed")


def input_runs(parameters: dict) -> set[str]:
    """Run ids a run is derived from: its top-level parameters ``*run_id`` (a string) and ``*run_ids`` (a list)."""
    out = set()
    for key, value in (parameters or {}).items():
        if key.endswith("run_id") and isinstance(value, str):
            out.add(value)
        elif key.endswith("run_ids") and isinstance(value, (list, tuple)):
            out |= {v for v in value if isinstance(v, str)}
    return out


def default_lake_root() -> Path:
    """``CYCLO_LAKE`` if set, else ``data/lake`` (relative to the working directory)."""
    return Path(os.environ.get("CYCLO_LAKE") or "data/lake")


@lru_cache(maxsize=1)
def code_version() -> str:
    """``git describe --always --dirty`` of this checkout, else the installed package version."""
    repo = Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(["git", "-C", str(repo), "describe", "--always", "--dirty", "--abbrev=12"],
                             capture_output=True, text=True, timeout=10)
        if out.returncode == 0 and out.stdout.strip():
            return "git:" + out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    from importlib.metadata import PackageNotFoundError, version

    try:
        return "cyclo " + version("cyclo")
    except PackageNotFoundError:
        return "unknown"


def canonical_json(value) -> str:
    """Sorted, compact JSON (the form hashed into run ids and stored in the manifest)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False, default=str)


def make_run_id(kind: str, parameters: dict, seed: int | None, now: datetime | None = None) -> str:
    """``<kind>-<UTC yyyymmddTHHMMSSmmm>-<8 hex of sha256(parameters, seed)>`` (millisecond resolution,
    so two runs of the same parameters made one after the other do not share an id)."""
    now = now or datetime.now(timezone.utc)
    digest = hashlib.sha256(canonical_json({"parameters": parameters, "seed": seed}).encode()).hexdigest()[:8]
    return f"{kind}-{now:%Y%m%dT%H%M%S}{now.microsecond // 1000:03d}-{digest}"


def check_run_id(run_id: str) -> str:
    """``run_id`` unchanged when it is a valid id (the whole string: no trailing newline), else :class:`LakeError`."""
    if not isinstance(run_id, str) or not _RUN_ID.fullmatch(run_id):
        raise LakeError(f"run id {run_id!r}: use 1-128 letters, digits, '.', '_' or '-', starting with a letter or digit")
    return run_id


def conform(table_name: str, data, run_id: str | None = None) -> pa.Table:
    """``data`` (pyarrow Table/RecordBatch or polars DataFrame) cast to the file schema of ``table_name``.

    A ``run_id`` column, if present, must equal ``run_id`` and is dropped (it is the partition).
    Missing or extra columns, failed casts and nulls in non-null columns raise :class:`LakeError`
    naming the table, column and first bad row.
    """
    schema = file_schema(table_name)
    if isinstance(data, pl.DataFrame):
        data = data.to_arrow()
    elif isinstance(data, pa.RecordBatch):
        data = pa.Table.from_batches([data])
    elif not isinstance(data, pa.Table):
        raise LakeError(f"{table_name}: expected a pyarrow Table or polars DataFrame, got {type(data).__name__}")
    if PARTITION_COLUMN in data.column_names:
        col = data.column(PARTITION_COLUMN)
        if run_id is not None and len(col) and (col.null_count or not pc.all(pc.equal(col, run_id)).as_py()):
            raise LakeError(f"{table_name}.run_id: rows belong to another run than {run_id!r}")
        data = data.drop_columns([PARTITION_COLUMN])
    missing = [n for n in schema.names if n not in data.column_names]
    extra = [n for n in data.column_names if n not in schema.names]
    if missing or extra:
        parts = []
        if missing:
            parts.append(f"missing column(s) {', '.join(missing)}")
        if extra:
            parts.append(f"unknown column(s) {', '.join(extra)}")
        raise LakeError(f"{table_name}: {'; '.join(parts)} (schema: pipelines/lake/schema.py)")
    columns = []
    for f in schema:
        col = data.column(f.name)
        try:
            col = col.cast(f.type, safe=True) if col.type != f.type else col
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError, pa.ArrowTypeError) as exc:
            raise LakeError(f"{table_name}.{f.name}: cannot store {col.type} as {f.type}: {exc}") from None
        if not f.nullable and col.null_count:
            row = pc.index(pc.is_null(col), True).as_py()
            raise LakeError(f"{table_name}.{f.name}: null in a non-null column (row {row})")
        columns.append(col)
    return pa.Table.from_arrays(columns, schema=schema)


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _process_start(pid: int) -> str | None:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


def _process_alive(info: dict) -> bool:
    if info.get("host") != socket.gethostname():
        return True  # another machine's writer: never touch it
    pid = int(info.get("pid", -1))
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    start = info.get("start")
    return start is None or _process_start(pid) == start


class RunWriter:
    """A run being written: ``write(table, data)`` appends to staged parquet files."""

    def __init__(self, lake: "Lake", run_id: str, kind: str, parameters: dict, seed: int | None,
                 staging: Path, created_at: datetime):
        self.lake, self.run_id, self.kind = lake, run_id, kind
        self.parameters, self.seed = parameters, seed
        self.path, self.created_at = staging, created_at
        self.rows: dict[str, int] = {}
        self._writers: dict[str, tuple[pq.ParquetWriter, int, int]] = {}  # table -> writer, part, rows in part
        self._files: list[Path] = []

    def write(self, table_name: str, data) -> int:
        """Append ``data`` to ``table_name`` of this run (schema enforced); returns rows written."""
        if table_name == "runs":
            raise LakeError("runs: the manifest is written by the lake on commit")
        table = conform(table_name, data, self.run_id)
        try:
            return self._write(table_name, table)
        except OSError as exc:
            raise _io_error(exc, self.path / table_name, f"writing table {table_name} of run {self.run_id}") from exc

    def _write(self, table_name: str, table: pa.Table) -> int:
        if table_name not in self._writers:  # the file exists even if the table stays empty
            self._writers[table_name] = self._open(table_name, 0)
        offset = 0
        while offset < table.num_rows:
            writer, part, in_part = self._writers[table_name]
            if in_part >= FILE_ROWS:
                writer.close()
                self._writers[table_name] = self._open(table_name, part + 1)
                continue
            take = min(table.num_rows - offset, FILE_ROWS - in_part)
            writer.write_table(table.slice(offset, take), row_group_size=ROW_GROUP_ROWS)
            self._writers[table_name] = (writer, part, in_part + take)
            offset += take
        self.rows[table_name] = self.rows.get(table_name, 0) + table.num_rows
        return table.num_rows

    def _open(self, table_name: str, part: int):
        path = self.path / table_name / _PART.format(part)
        path.parent.mkdir(parents=True, exist_ok=True)
        writer = pq.ParquetWriter(path, file_schema(table_name), compression="zstd", write_statistics=True)
        self._files.append(path)
        return writer, part, 0

    def _close(self) -> None:
        writers = list(self._writers.items())
        self._writers.clear()  # closed at most once, even if a close fails
        for name, (writer, _, _) in writers:
            try:
                writer.close()
            except OSError as exc:
                raise _io_error(exc, self.path / name, f"writing table {name} of run {self.run_id}") from exc

    def _abort(self) -> None:
        """Close every open file, ignoring errors (the staging directory is removed next)."""
        writers = list(self._writers.values())
        self._writers.clear()
        for writer, _, _ in writers:
            try:
                writer.close()
            except Exception:  # noqa: BLE001  (the run is being discarded; the first error is raised)
                pass

    def _manifest(self) -> pa.Table:
        row = {
            "kind": [self.kind],
            "status": ["committed"],
            "created_at_utc": [self.created_at],
            "committed_at_utc": [datetime.now(timezone.utc)],
            "seed": [self.seed],
            "parameters_json": [canonical_json(self.parameters)],
            "code_version": [code_version()],
            "tables_json": [canonical_json(dict(sorted(self.rows.items())))],
        }
        return pa.Table.from_pydict(row, schema=file_schema("runs"))


class Lake:
    """A parquet lake rooted at ``root`` (argument > ``CYCLO_LAKE`` > ``data/lake``).

    ``allow_replace`` (a command's ``--replace``): an explicit run id may replace a run of another
    kind or one other runs were derived from. Without it only a run of the same kind is replaced,
    and one that other runs were derived from only by a rerun of itself (same parameters and seed);
    a run's own input is never replaced. ``on_damaged`` receives
    one line per damaged run left out of the reads (default: a warning on stderr).
    """

    def __init__(self, root: str | Path | None = None, *, allow_replace: bool = False,
                 on_damaged: Callable[[str], None] | None = None):
        raw = str(root) if root is not None else str(default_lake_root())
        if _URL.match(raw):
            raise LakeError(f"lake {raw}: object storage is not supported yet; use a local or network directory "
                            "(docs/scale-out.md)")
        self.root = Path(root) if root is not None else default_lake_root()
        self.allow_replace = allow_replace
        self.on_damaged = on_damaged
        self._warned: set[str] = set()
        self._cached: tuple | None = None  # (key, Snapshot, when) of the last verification
        self._rec_cache: tuple | None = None  # (key, Reconciled, when) of the last index read

    # -- layout ---------------------------------------------------------------------------------
    @property
    def runs_dir(self) -> Path:
        return self.root / "runs"

    @property
    def staging_dir(self) -> Path:
        return self.root / "_staging"

    def run_dir(self, run_id: str) -> Path:
        return self.runs_dir / f"{PARTITION_COLUMN}={check_run_id(run_id)}"

    @property
    def history_dir(self) -> Path:
        return self.root / HISTORY_DIR

    @property
    def segments_dir(self) -> Path:
        return self.root / catalog.SEGMENTS_DIR

    def _all_run_dirs(self) -> list[Path]:
        if not self.runs_dir.is_dir():
            return []
        return sorted(p for p in self.runs_dir.iterdir() if p.name.startswith(PARTITION_COLUMN + "=")
                      and (p / MANIFEST_FILE).is_file())

    def _key(self) -> tuple:
        return (catalog._mtime(self.runs_dir), catalog._mtime(self.root / catalog.INDEX_FILE),
                catalog._mtime(self.segments_dir), tuple(sorted(catalog.journaled_runs(self.staging_dir))))

    def snapshot(self) -> "catalog.Snapshot":
        """The committed runs, verified against the index (see :mod:`.catalog`); each damaged run is
        reported once (``on_damaged``) and left out of ``healthy``."""
        key = self._key()
        if self._cached is not None and self._cached[0] == key and time.monotonic() - self._cached[2] < 2.0:
            snap = self._cached[1]
        else:
            if key[3] and self.runs_dir.is_dir():  # a commit was cut short: finish it now if nobody is writing (a crash left it)
                self._if_lock_free(self._recover_locked)
            rec = catalog.reconcile(self.root)
            if rec.changed and self.runs_dir.is_dir():
                rec = self._if_lock_free(self._store_index) or rec
            stale: list[str] = []
            damaged = catalog.verify(self.runs_dir, rec.table, rec.segments, stale)
            if stale:  # files rewritten in place, still consistent: their entries read again (footers)
                rec = self._if_lock_free(lambda: self._store_index(refresh=stale)) or rec
            healthy = rec.table
            if damaged:
                mask = pa.array([r not in damaged for r in rec.table.column("run_id").to_pylist()])
                healthy = rec.table.filter(mask)
            order = pc.sort_indices(healthy, sort_keys=[("created_at_utc", "ascending"), ("run_id", "ascending")])
            snap = catalog.Snapshot(rec.table, healthy.take(order), damaged, rec.segments)
            self._cached = (self._key(), snap, time.monotonic())
        for rid, problem in sorted(snap.damaged.items()):
            self._warn(rid, problem)
        return snap

    def _invalidate(self) -> None:
        self._cached = None
        self._rec_cache = None

    def _if_lock_free(self, fn):
        """``fn()`` under the lake's lock if this process may write the lake and nobody holds the lock,
        else None (a read-only lake, or a writer at work that will do it itself)."""
        if not self.root.is_dir():
            return None
        try:
            fh = open(self.root / "_lock", "a+")
        except OSError:
            return None
        with fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                return None
            try:
                return fn()
            except (OSError, LakeError):
                return None
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)

    def _store_index(self, refresh: list[str] = ()) -> "catalog.Reconciled":
        """Rewrite the index from the stored one, ``runs/`` and ``segments/`` (under the lock);
        ``refresh``: run ids and ``segment=<id>`` names whose entries are read from disk again."""
        fresh = catalog.reconcile(self.root, force_listing=True)
        runs = {r for r in refresh if not r.startswith(catalog.SEGMENT_PREFIX)}
        segs = {r[len(catalog.SEGMENT_PREFIX):] for r in refresh if r.startswith(catalog.SEGMENT_PREFIX)}
        if runs:
            ids = fresh.table.column("run_id").to_pylist()
            rows = [catalog.scan_run(self.runs_dir / f"{PARTITION_COLUMN}={r}") for r in sorted(runs & set(ids))]
            mask = pa.array([r not in runs for r in ids], pa.bool_())
            fresh.table = pa.concat_tables([fresh.table.filter(mask), catalog.rows_table([r for r in rows if r])])
        if segs:
            fresh.segments = [catalog.scan_segment(self.segments_dir / f"{catalog.SEGMENT_PREFIX}{e['segment']}") or e
                              if e["segment"] in segs else e for e in fresh.segments]
        catalog.write_index(self.root, fresh.table, fresh.runs_key, fresh.segments, fresh.segments_key)
        self._invalidate()
        return fresh

    def _write_index(self) -> None:
        """Rewrite the index from the stored one and ``runs/`` (under the lock)."""
        self._store_index()

    def _run_dirs(self) -> list[Path]:
        """Committed runs whose files match their manifest; each damaged one is reported once and left out."""
        return [self.runs_dir / f"{PARTITION_COLUMN}={rid}" for rid in self.snapshot().healthy.column("run_id").to_pylist()]

    def _warn(self, run_id: str, problem: str) -> None:
        if run_id in self._warned:
            return
        self._warned.add(run_id)
        line = (f"run {run_id} is damaged and left out of the lake's tables ({problem}); "
                f"see `cyclo lake check --lake {self.root}`")
        if self.on_damaged is not None:
            self.on_damaged(line)
        else:
            print(f"warning: {line}", file=sys.stderr)

    def require(self) -> "Lake":
        """``self`` if ``root`` is an existing lake, else :class:`LakeError` saying what is wrong (never creates it)."""
        where = f"lake {self.root}"
        if not self.root.exists():
            raise LakeError(f"{where}: no such directory (give --lake DIR or set CYCLO_LAKE; the default data/lake "
                            "is relative to the working directory)")
        if not self.root.is_dir():
            raise LakeError(f"{where}: is a file, not a lake directory (give --lake the lake's directory)")
        if not (self.runs_dir.is_dir() or (self.root / "_lock").exists() or self.staging_dir.is_dir()):
            raise LakeError(f"{where}: not a cyclo lake (no runs/ directory); give --lake the lake's directory")
        return self

    def _writable_root(self) -> None:
        if self.root.exists() and not self.root.is_dir():
            raise LakeError(f"lake {self.root}: is a file, not a lake directory (give --lake a directory)")
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise _io_error(exc, self.root, "creating the lake directory") from exc

    @contextmanager
    def _lock(self):
        self._writable_root()
        path = self.root / "_lock"
        try:
            fh = open(path, "a+")
        except OSError as exc:
            raise LakeError(f"{path}: cannot open the lake's lock file for writing ({os.strerror(exc.errno or 0)}): "
                            "the lake is read-only here; give --lake a writable lake") from exc
        with fh:
            fcntl.flock(fh, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)

    # -- writing --------------------------------------------------------------------------------
    @contextmanager
    def run(self, kind: str, parameters: dict, seed: int | None = None, run_id: str | None = None,
            guard: Callable[["Lake"], None] | None = None) -> Iterator[RunWriter]:
        """Stage a run; it becomes visible atomically on clean exit.

        An explicit ``run_id`` of an existing run replaces it only as the class docstring says
        (else :class:`RunConflict`); a generated id is unique even for two runs in one millisecond.
        ``guard(lake)`` is called under the lake's lock before staging and again right before the
        commit; it raises (e.g. :class:`RunConflict`) to refuse the run, so a check such as
        "already ingested?" and the commit cannot interleave with another process.
        """
        if not re.fullmatch(r"[a-z][a-z0-9_]*", kind or ""):
            raise LakeError(f"run kind {kind!r}: use lower-case letters, digits and '_'")
        canonical_json(parameters)  # fail early on NaN or unserialisable parameters
        created = datetime.now(timezone.utc)
        explicit = run_id is not None
        if explicit:
            check_run_id(run_id)
        inputs = input_runs(parameters)
        pid = os.getpid()
        seen = None
        with self._lock():
            self._recover_locked()
            if guard is not None:
                guard(self)
            if explicit:
                self._refuse_concurrent(run_id)
                self._check_replace(run_id, kind, inputs, (canonical_json(parameters), seed))
                seen = _inode(self.run_dir(run_id))
            else:
                run_id = self._fresh_run_id(kind, parameters, seed, created)
            staging = self.staging_dir / f"{run_id}.{pid}.{uuid.uuid4().hex[:8]}"
            try:
                staging.mkdir(parents=True)
                info = {"run_id": run_id, "kind": kind, "pid": pid, "host": socket.gethostname(),
                        "start": _process_start(pid), "created_at_utc": created.isoformat()}
                (staging / "_writer.json").write_text(json.dumps(info))
            except OSError as exc:
                shutil.rmtree(staging, ignore_errors=True)
                raise _io_error(exc, staging, f"staging run {run_id}") from exc
        writer = RunWriter(self, run_id, kind, parameters, seed, staging, created)
        writer._seen = seen
        try:
            yield writer
            _step("tables written")
            writer._close()
            self._commit(writer, explicit, inputs, guard)
        except BaseException:
            try:
                writer._abort()
            finally:
                shutil.rmtree(staging, ignore_errors=True)
            raise

    def _fresh_run_id(self, kind: str, parameters: dict, seed: int | None, created: datetime) -> str:
        """The generated id, one millisecond later while a committed or staged run holds it (under the lock)."""
        now = created
        while True:
            run_id = make_run_id(kind, parameters, seed, now)
            if not self.run_dir(run_id).exists() and not any(self.staging_dir.glob(f"{run_id}.*")):
                return run_id
            now += timedelta(milliseconds=1)

    def _refuse_concurrent(self, run_id: str) -> None:
        """:class:`RunConflict` if another live process is writing ``run_id`` now (under the lock)."""
        for d in self.staging_dir.glob(f"{run_id}.*") if self.staging_dir.is_dir() else []:
            if d.is_dir() and d.name.rsplit(".", 2)[0] == run_id and not staging_is_dead(d):
                try:
                    pid = json.loads((d / "_writer.json").read_text()).get("pid", "?")
                except (OSError, ValueError):
                    pid = "?"
                raise RunConflict(f"run id {run_id!r}: another command (pid {pid}) is writing run {run_id} now; "
                                  "nothing was written: wait for it to finish, or choose another run id", run_id)

    def _reconciled(self) -> "catalog.Reconciled":
        """The index brought up to date with ``runs/`` and ``segments/`` (not verified), cached while
        neither they, the index nor the journals change."""
        key = self._key()
        if self._rec_cache is not None and self._rec_cache[0] == key and time.monotonic() - self._rec_cache[2] < 2.0:
            return self._rec_cache[1]
        rec = catalog.reconcile(self.root)
        self._rec_cache = (key, rec, time.monotonic())
        return rec

    def _indexed(self) -> pa.Table:
        """The index brought up to date with ``runs/`` (not verified: manifests only)."""
        return self._reconciled().table

    def derived_from(self, run_id: str) -> list[str]:
        """Committed runs whose parameters name ``run_id`` as an input."""
        t = self._indexed()
        out = []
        for rid, text in zip(t.column("run_id").to_pylist(), t.column("parameters_json").to_pylist()):
            try:
                if text is not None and run_id in input_runs(json.loads(text)):
                    out.append(rid)
            except ValueError:
                continue  # a damaged manifest: `lake check` reports it
        return sorted(out)

    def identical_run(self, kind: str, parameters: dict, seed: int | None) -> str | None:
        """The newest committed run of ``kind`` with exactly these parameters and seed (a rerun of it would
        write the same rows), or None. One lookup in the index."""
        t = self._indexed()
        if not t.num_rows:
            return None
        want = canonical_json(parameters)
        mask = pc.and_(pc.equal(t.column("kind"), kind), pc.equal(t.column("parameters_json"), want))
        mask = pc.and_(mask, pc.is_null(t.column("seed")) if seed is None else pc.equal(t.column("seed"), seed))
        hits = t.filter(pc.fill_null(mask, False))
        if not hits.num_rows:
            return None
        hits = hits.sort_by([("committed_at_utc", "descending"), ("run_id", "descending")])
        for rid in hits.column("run_id").to_pylist():
            if self.damage(rid) is None:
                return rid
        return None

    def _check_replace(self, run_id: str, kind: str, inputs: set[str], rerun: tuple[str, int | None]) -> None:
        """Refuse (:class:`RunConflict`) to replace ``run_id`` unless the policy of :class:`Lake` allows it.

        ``rerun`` (canonical parameters, seed) of the new run: a run others derive from may be
        replaced by a rerun of itself (same kind, parameters and seed: the same rows), as a
        deterministic pipeline does when it is run again.
        """
        if run_id in inputs:
            raise RunConflict(f"run id {run_id!r}: this {kind} run reads run {run_id}; writing it under the "
                              "same id would destroy its own input: choose another run id", run_id)
        if not self.has_run(run_id) or self.allow_replace:
            return
        try:
            old = pq.read_table(self.run_dir(run_id) / MANIFEST_FILE, columns=["kind", "parameters_json", "seed"])
            old_kind = old.column("kind")[0].as_py()
            old_rerun = (old.column("parameters_json")[0].as_py(), old.column("seed")[0].as_py())
        except (pa.ArrowException, OSError, ValueError, KeyError, IndexError):
            old_kind, old_rerun = "(damaged)", None
        if old_kind != kind:
            raise RunConflict(f"run id {run_id!r}: run {run_id} (kind {old_kind}) is in the lake; this {kind} run "
                              "would replace it: choose another run id, or pass --replace to replace it", run_id)
        derived = [r for r in self.derived_from(run_id) if r != run_id]
        if derived and old_rerun != rerun:
            raise RunConflict(f"run id {run_id!r}: {kind} run {run_id} is the input of run(s) {', '.join(derived)}; "
                              "replacing it would leave them without it: choose another run id, or pass --replace",
                              run_id)

    def _commit(self, w: RunWriter, explicit: bool, inputs: set[str], guard) -> None:
        manifest = w.path / MANIFEST_FILE
        try:
            pq.write_table(w._manifest(), manifest, compression="zstd")
            for path in [*w._files, manifest]:
                _fsync(path)
            for d in {p.parent for p in w._files} | {w.path}:
                _fsync(d)
        except OSError as exc:
            raise _io_error(exc, w.path, f"writing run {w.run_id}") from exc
        _step("manifest written")
        journal = w.path.with_name(w.path.name + ".commit")
        with self._lock():
            if guard is not None:
                guard(self)
            if explicit:
                now = _inode(self.run_dir(w.run_id))
                if now != getattr(w, "_seen", now):
                    raise RunConflict(f"run id {w.run_id!r}: another command committed run {w.run_id} while this "
                                      f"{w.kind} run was being written; nothing was committed (see `cyclo query runs`; "
                                      "choose another run id, or run again to replace it)", w.run_id)
                self._check_replace(w.run_id, w.kind, inputs, (canonical_json(w.parameters), w.seed))
            elif self.has_run(w.run_id):
                raise RunConflict(f"run id {w.run_id!r} was taken by another run meanwhile", w.run_id)
            try:
                journal.write_text(w.run_id)
                _fsync(journal)
                _fsync(journal.parent)
            except OSError as exc:
                journal.unlink(missing_ok=True)
                raise _io_error(exc, journal, f"committing run {w.run_id}") from exc
            _step("journal written")
            self._roll_forward(journal)

    def _roll_forward(self, journal: Path) -> None:
        """Finish a journaled commit (idempotent): the old run into ``_history``, the staged one into
        place, the index rewritten, the journal removed (under the lock)."""
        try:
            run_id = journal.read_text()  # written exactly as the id: never stripped
        except FileNotFoundError:
            return  # another process (recover) finished this commit already
        check_run_id(run_id)  # a journal naming no valid id is left alone (lake check reports it)
        staging = journal.with_name(journal.name[: -len(".commit")])
        target = self.run_dir(run_id)
        if staging.is_dir():
            (staging / "_writer.json").unlink(missing_ok=True)
            target.parent.mkdir(parents=True, exist_ok=True)
            if target.exists():
                self.history_dir.mkdir(exist_ok=True)
                os.rename(target, self.history_dir / f"{history_stamp()}.{PARTITION_COLUMN}={run_id}")
                _step("old run moved to history")
            os.rename(staging, target)
            _fsync(target.parent)
            _step("run renamed into place")
        self._write_index()
        _step("index written")
        journal.unlink()
        self._invalidate()

    def recover(self) -> None:
        """Roll journaled commits forward and delete staging left by dead writers."""
        if not self.staging_dir.is_dir():
            return
        with self._lock():
            self._recover_locked()

    def _recover_locked(self) -> None:
        staging_root = self.staging_dir
        if not staging_root.is_dir():
            return
        for journal in sorted(staging_root.glob("*.commit")):
            self._roll_forward(journal)
        for journal in sorted(staging_root.glob(f"*{catalog.COMPACT_JOURNAL}")):
            roll_compaction(self, journal)
        for d in staging_root.iterdir():
            if d.is_dir() and staging_is_dead(d):
                shutil.rmtree(d, ignore_errors=True)
        if not (self.root / catalog.INDEX_FILE).is_file() and self.runs_dir.is_dir():
            self._write_index()  # a lake written before the index (or the index removed): built once

    # -- reading --------------------------------------------------------------------------------
    def has_run(self, run_id: str) -> bool:
        return (self.run_dir(run_id) / MANIFEST_FILE).is_file()

    def damage(self, run_id: str) -> str | None:
        """What makes committed run ``run_id`` unreadable or inconsistent with its manifest (file and
        reason), or None: its files (or its segment's) against the index where it is indexed, else
        read from disk."""
        d = self.run_dir(run_id)
        inode = _inode(d)
        if inode is None:
            return None
        rec = self._reconciled()
        t = rec.table
        hit = t.filter(pc.equal(t.column("run_id"), run_id))
        if hit.num_rows == 1 and hit.column("inode")[0].as_py() == inode:
            stale: list[str] = []
            problem = catalog.verify(self.runs_dir, hit, rec.segments, stale).get(run_id)
            if stale:  # rewritten in place with the same rows: its entry read again (once, not at every open)
                self._if_lock_free(lambda: self._store_index(refresh=stale))
            return problem
        row = catalog.scan_run(d)
        if row is None:
            return None
        return catalog.verify(self.runs_dir, catalog.rows_table([row]), catalog.reconcile(self.root).segments).get(run_id)

    def _segment_of(self, run_id: str) -> dict | None:
        """The index entry of the segment holding ``run_id``'s rows, or None (it holds its own files)."""
        sid = catalog.read_pointer(self.run_dir(run_id))
        if sid is None:
            return None
        for e in self._reconciled().segments:
            if e["segment"] == sid:
                return e
        raise LakeError(f"run {run_id} is damaged ({self.run_dir(run_id)}: its rows are in segment {sid}, which is "
                        f"not in {self.segments_dir}); see `cyclo lake check`")

    def _segment_paths(self, entry: dict, table_name: str) -> list[Path]:
        d = self.segments_dir / f"{catalog.SEGMENT_PREFIX}{entry['segment']}" / table_name
        return [d / f["name"] for f in entry["files"] if f["table"] == table_name]

    def files(self, table_name: str, run_id: str | None = None) -> list[Path]:
        """Parquet files of ``table_name`` in committed runs (one run if ``run_id``). A compacted run's
        rows are in its segment's files (with a ``run_id`` column and other runs' rows):
        :meth:`read` and :meth:`iter_batches` select them."""
        table_schema(table_name)
        if run_id is not None:
            if not self.has_run(run_id):
                return []
            if table_name != "runs":
                entry = self._segment_of(run_id)
                if entry is not None:
                    return self._segment_paths(entry, table_name)
            dirs = [self.run_dir(run_id)]
        else:
            snap = self.snapshot()
            if table_name == "runs":
                return [self.runs_dir / f"{PARTITION_COLUMN}={r}" / MANIFEST_FILE
                        for r in snap.healthy.column("run_id").to_pylist()]
            return snap.files(self.runs_dir, table_name) + [Path(p) for _, p, _ in snap.segment_files(self.root, table_name)]
        if table_name == "runs":
            return [d / MANIFEST_FILE for d in dirs]
        return [f for d in dirs for f in sorted((d / table_name).glob("part-*.parquet"))]

    def _read_file(self, f: Path, schema: pa.Schema, file_names: list[str], run_id: str | None = None,
                   exclude: list[str] = ()) -> pa.Table:
        """One lake file's declared columns (a nullable column it lacks as nulls); a segment's file
        (``run_id`` given or ``exclude``) keeps its ``run_id`` column, filtered to ``run_id`` or
        without the ``exclude``d runs."""
        with _reading(f):
            present = set(pq.read_schema(f).names)
            segment = PARTITION_COLUMN in present
            want = [n for n in file_names if n in present] + ([PARTITION_COLUMN] if segment else [])
            legacy = schema is TABLES["samples"] and layout.is_legacy(present)
            if legacy:  # written before the one samples layout: read whole, then in the one layout
                want = [n for n in present if n != PARTITION_COLUMN] + ([PARTITION_COLUMN] if segment else [])
            if segment and run_id is not None:
                t = pq.read_table(f, columns=want, filters=[(PARTITION_COLUMN, "=", run_id)])
            else:
                t = pq.read_table(f, columns=want)
        if legacy:
            t = layout.upgrade_samples(t)
            present = set(t.column_names)
            t = t.select([n for n in file_names if n in present] + ([PARTITION_COLUMN] if segment else []))
        if segment and exclude:
            t = t.filter(pc.invert(pc.is_in(t.column(PARTITION_COLUMN), pa.array(exclude, pa.string()))))
        for name in file_names:  # a nullable column declared after the file was written (assemblies)
            if name not in present and schema.field(name).nullable:
                t = t.append_column(schema.field(name), pa.nulls(t.num_rows, schema.field(name).type))
        return t

    def read(self, table_name: str, run_id: str | None = None, columns: list[str] | None = None) -> pl.DataFrame:
        """Rows of ``table_name`` from committed runs (all, or ``run_id``), declared column order."""
        schema = table_schema(table_name)
        if run_id is not None and not self.has_run(run_id):
            raise LakeError(f"run {run_id!r} is not in the lake at {self.root} (no committed run of that id)")
        names = columns or schema.names
        if table_name == "runs" and run_id is None:  # the manifests, from the index
            healthy = self.snapshot().healthy
            return pl.from_arrow(healthy.select(schema.names).cast(schema).select(names))
        if run_id is not None and table_name != "runs":
            problem = self.damage(run_id)
            if problem is not None:
                raise LakeError(f"run {run_id} is damaged ({problem}); see `cyclo lake check`, and "
                                "`cyclo lake repair` to quarantine the run")
        file_names = [n for n in names if n != PARTITION_COLUMN]
        parts = []
        if run_id is None and table_name != "runs":
            snap = self.snapshot()
            files = snap.files(self.runs_dir, table_name)
            segment_files = snap.segment_files(self.root, table_name)
        else:
            files, segment_files = self.files(table_name, run_id), []
        for f in files:
            t = self._read_file(f, schema, file_names, run_id)
            if PARTITION_COLUMN not in t.column_names:
                rid = f.parent.name if table_name == "runs" else f.parent.parent.name
                rid = rid.split("=", 1)[1]
                t = t.append_column(PARTITION_COLUMN, pa.array([rid] * t.num_rows, pa.string()))
            parts.append(t.select([*file_names, PARTITION_COLUMN]))
        for _, f, exclude in segment_files:
            parts.append(self._read_file(Path(f), schema, file_names, exclude=exclude).select([*file_names, PARTITION_COLUMN]))
        if parts:
            table = pa.concat_tables(parts, promote_options="permissive")
        else:
            table = schema.empty_table()
        if segment_files:  # run by run in the order of the runs (as without segments)
            order = snap.healthy.column("run_id")
            rank = pc.index_in(table.column(PARTITION_COLUMN), value_set=order)
            table = table.take(pc.sort_indices(pa.table({"r": rank, "i": pa.array(range(table.num_rows))}),
                                               sort_keys=[("r", "ascending"), ("i", "ascending")]))
        return pl.from_arrow(table.select(names))

    def runs(self, kind: str | None = None) -> pl.DataFrame:
        """The manifest: one row per committed run, oldest first."""
        df = self.read("runs").sort(["created_at_utc", "run_id"])
        return df if kind is None else df.filter(pl.col("kind") == kind)

    def run_info(self, run_id: str) -> dict:
        """Manifest row of ``run_id`` with ``parameters`` and ``tables`` parsed from JSON."""
        rows = self.read("runs", run_id).to_dicts()
        info = rows[0]
        info["parameters"] = json.loads(info["parameters_json"])
        info["tables"] = json.loads(info["tables_json"])
        return info

    def count(self, table_name: str, run_id: str) -> int:
        """Rows of ``table_name`` in ``run_id`` (from parquet metadata, or a compacted run's manifest: reads no data)."""
        if table_name != "runs" and self.has_run(run_id) and self._segment_of(run_id) is not None:
            return int(json.loads(self.run_info(run_id)["tables_json"]).get(table_name, 0))
        total = 0
        for f in self.files(table_name, run_id):
            with _reading(f):
                total += pq.read_metadata(f).num_rows
        return total

    def iter_batches(self, table_name: str, run_id: str, batch_rows: int = ROW_GROUP_ROWS,
                     columns: list[str] | None = None) -> Iterator[pa.Table]:
        """Stream ``table_name`` of ``run_id`` in tables of at most ``batch_rows`` rows (no run_id)."""
        if not self.has_run(run_id):
            raise LakeError(f"run {run_id!r} is not in the lake at {self.root} (no committed run of that id)")
        problem = self.damage(run_id)
        if problem is not None:
            raise LakeError(f"run {run_id} is damaged ({problem}); see `cyclo lake check`, and "
                            "`cyclo lake repair` to quarantine the run")
        segment = table_name != "runs" and self._segment_of(run_id) is not None
        for f in self.files(table_name, run_id):
            # One row group at a time (iter_batches' read-ahead holds far more than one batch).
            with _reading(f):
                pf = pq.ParquetFile(f, pre_buffer=False)
            with pf:
                groups = range(pf.num_row_groups)
                if segment:  # a segment is sorted by run id: only the row groups that hold the run
                    k = pf.schema_arrow.get_field_index(PARTITION_COLUMN)
                    groups = [i for i in groups if _may_hold(pf.metadata.row_group(i).column(k).statistics, run_id)]
                    want = None if columns is None else [*columns, PARTITION_COLUMN]
                legacy = table_name == "samples" and layout.is_legacy(pf.schema_arrow.names)
                if legacy:  # written before the one samples layout: whole row groups, then in the one layout
                    want = None
                for i in groups:
                    with _reading(f):
                        group = pf.read_row_group(i, columns=want if segment or legacy else columns,
                                                  use_threads=False)
                    if legacy:
                        group = layout.upgrade_samples(group)
                    if segment:
                        group = group.filter(pc.equal(group.column(PARTITION_COLUMN), run_id)).drop_columns(
                            [PARTITION_COLUMN])
                        if columns is None:
                            group = group.select(file_schema(table_name).names)
                    if legacy:
                        group = group.select(columns or file_schema(table_name).names)
                    for start in range(0, group.num_rows, batch_rows):
                        yield group.slice(start, batch_rows)
                    del group

    def connect(self, database: str = ":memory:", history: bool = False,
                tables: set[str] | None = None) -> "duckdb.DuckDBPyConnection":  # noqa: F821
        """DuckDB connection with one view per table over the committed parquet files, in place.

        The ``runs`` view is the index (one file read); the others list the healthy runs' files
        from it (no glob, no footer read). ``replaced_runs`` holds the runs kept in ``_history``
        (read only with ``history``; else empty). ``tables``: only these data tables get a view
        (a query names the tables it reads: DuckDB binds each view over every file it lists)."""
        import duckdb

        con = duckdb.connect(database, config={"autoinstall_known_extensions": False,
                                               "autoload_known_extensions": False})
        con.execute("SET enable_progress_bar = false")  # no bar on a command's terminal
        snap = self.snapshot()
        runs_schema = TABLES["runs"]
        con.register("_cyclo_arrow", snap.healthy.select(runs_schema.names).cast(runs_schema))
        con.execute("CREATE OR REPLACE TEMP TABLE _cyclo_runs_index AS SELECT * FROM _cyclo_arrow")
        con.unregister("_cyclo_arrow")
        con.execute("CREATE OR REPLACE TEMP VIEW runs AS SELECT "
                    + ", ".join(_quote(n) for n in runs_schema.names) + " FROM _cyclo_runs_index")
        con.register("_cyclo_arrow", self.replaced_runs() if history else _REPLACED_SCHEMA.empty_table())
        con.execute("CREATE OR REPLACE TEMP TABLE replaced_runs AS SELECT * FROM _cyclo_arrow")  # a table: not a lake view
        con.unregister("_cyclo_arrow")
        found = snap.tables()
        for name in [*TABLES, *sorted(found - set(TABLES))]:
            if name == "runs" or (tables is not None and name not in tables):
                continue
            files = snap.file_names(self.runs_dir, name) if name in found else []
            segment_files = snap.segment_files(self.root, name) if name in found else []
            schema = TABLES.get(name)
            if files or segment_files:
                column_sets = snap.columns(name)
                union = ", union_by_name = true" if len(column_sets) > 1 else ""
                present = set().union(*column_sets) | {PARTITION_COLUMN}
                select = _select_declared(schema, present, name) if schema is not None \
                    else "run_id, * EXCLUDE (run_id)"  # a table no module registered: as stored
                sources = []
                if files:  # runs holding their own files: run_id from the directory name
                    listing = ", ".join(_sql_string(f) for f in files)
                    sources.append(f"SELECT {select} FROM read_parquet([{listing}], hive_partitioning = true, "
                                   f"hive_types = {{'run_id': VARCHAR}}{union})")
                if segment_files:  # compacted runs: one segment's files hold many runs (a run_id column)
                    listing = ", ".join(_sql_string(f) for _, f, _ in segment_files)
                    excluded = sorted({r for _, _, ex in segment_files for r in ex})
                    where = (" WHERE run_id NOT IN (" + ", ".join(_sql_string(r) for r in excluded) + ")"
                             if excluded else "")
                    sources.append(f"SELECT {select} FROM read_parquet([{listing}], hive_partitioning = false"
                                   f"{union}){where}")
                con.execute(f"CREATE OR REPLACE TEMP VIEW {_quote(name)} AS " + " UNION ALL ".join(sources))

            elif schema is not None:
                cols = ", ".join(f"CAST(NULL AS {_duck_type(f.type)}) AS {_quote(f.name)}" for f in schema)
                con.execute(f"CREATE OR REPLACE TEMP VIEW {_quote(name)} AS SELECT {cols} LIMIT 0")
            if name == "samples":  # disk 1's scalar columns (the layout of lakes written before)
                con.execute(layout.one_disk_view_sql().replace("CREATE OR REPLACE VIEW", "CREATE OR REPLACE TEMP VIEW"))
        return con

    # -- history --------------------------------------------------------------------------------
    def history(self) -> list[tuple[str, datetime, Path]]:
        """Replaced runs kept in ``_history``: (run id, replaced at, directory), oldest first."""
        if not self.history_dir.is_dir():
            return []
        out = []
        for d in self.history_dir.iterdir():
            parsed = parse_history_name(d.name)
            if parsed is not None and d.is_dir():
                out.append((parsed[0], parsed[1], d))
        return sorted(out, key=lambda e: (e[1], e[0]))

    def replaced_runs(self) -> pa.Table:
        """The manifest rows of the runs kept in ``_history`` with ``replaced_at_utc`` and ``history_path``."""
        rows = []
        for rid, when, d in self.history():
            try:
                row = pq.read_table(d / MANIFEST_FILE).to_pylist()[0]
            except (pa.ArrowException, OSError, IndexError):
                row = {}
            rows.append({"run_id": rid, **{c: row.get(c) for c in catalog.MANIFEST_COLUMNS},
                         "replaced_at_utc": when, "history_path": str(d)})
        return pa.Table.from_pylist(rows, schema=_REPLACED_SCHEMA)

    def restore(self, run_id: str, replaced_at: str | None = None) -> tuple[Path, bool]:
        """Put the newest kept version of ``run_id`` (or the one replaced at ``replaced_at``, its
        ``_history`` stamp) back in place; the run it replaces goes to ``_history`` in turn, so a
        restore can be undone. Returns (the restored directory, whether a run was replaced)."""
        check_run_id(run_id)
        with self._lock():
            self._recover_locked()
            kept = [e for e in self.history() if e[0] == run_id
                    and (replaced_at is None or e[2].name.split(".", 1)[0] == replaced_at)]
            if not kept:
                listing = ", ".join(sorted({e[2].name.split(".", 1)[0] for e in self.history() if e[0] == run_id}))
                raise LakeError(f"run {run_id!r}: no replaced version of it is kept in {self.history_dir}"
                                + (f" replaced at {replaced_at} (kept: {listing})" if replaced_at and listing else "")
                                + " (see `cyclo query runs --history`)")
            source = kept[-1][2]
            problem = (catalog.scan_run(source) or {"problem": f"{source}: no manifest"})["problem"]
            if problem is not None:
                raise LakeError(f"run {run_id}: the kept version is damaged ({problem}); nothing was restored")
            replaced = self.has_run(run_id)
            staging = self.staging_dir / f"{run_id}.restore.{uuid.uuid4().hex[:8]}"
            journal = staging.with_name(staging.name + ".commit")
            self.staging_dir.mkdir(parents=True, exist_ok=True)
            journal.write_text(run_id)
            _fsync(journal)
            os.rename(source, staging)
            self._roll_forward(journal)
            return self.run_dir(run_id), replaced

    def gc(self, keep_replaced_days: float = KEEP_REPLACED_DAYS, now: datetime | None = None) -> list[Path]:
        """Delete the runs kept in ``_history`` that were replaced more than ``keep_replaced_days`` ago
        (and what an older version left in ``_trash``); returns the deleted directories."""
        if keep_replaced_days < 0:
            raise LakeError(f"keep_replaced_days: must be >= 0, got {keep_replaced_days}")
        cutoff = (now or datetime.now(timezone.utc)) - timedelta(days=keep_replaced_days)
        gone = []
        with self._lock():
            for rid, when, d in self.history():
                if when < cutoff:
                    shutil.rmtree(d)
                    gone.append(d)
            self._recover_locked()
            trash = self.root / "_trash"
            if trash.is_dir():
                gone += sorted(trash.iterdir())
                shutil.rmtree(trash, ignore_errors=True)
            unused = self.unused_segments()
            for d in unused:
                shutil.rmtree(d)
            gone += unused
            if unused:
                self._write_index()
        return gone

    def unused_segments(self) -> list[Path]:
        """Segments (:mod:`.compact`) that no run in ``runs/`` nor in ``_history`` names."""
        if not self.segments_dir.is_dir():
            return []
        named = set()
        for base in (self.runs_dir, self.history_dir):
            if base.is_dir():
                for d in os.scandir(base):
                    sid = catalog.read_pointer(Path(d.path)) if d.is_dir() else None
                    if sid is not None:
                        named.add(sid)
        return sorted(d for d in self.segments_dir.iterdir()
                      if d.name.startswith(catalog.SEGMENT_PREFIX) and d.name[len(catalog.SEGMENT_PREFIX):] not in named)


_REPLACED_SCHEMA = pa.schema([*[f.with_nullable(True) for f in TABLES["runs"]],
                              pa.field("replaced_at_utc", pa.timestamp("us", tz="UTC")),
                              pa.field("history_path", pa.string())])


def _write_pointer(run_dir: Path, segment: str) -> None:
    tmp = run_dir / f"{catalog.POINTER_FILE}.tmp"
    tmp.write_text(segment)
    _fsync(tmp)
    os.rename(tmp, run_dir / catalog.POINTER_FILE)


def _move_own_tables(lake: "Lake", run_dir: Path, segment: str) -> None:
    """A compacted run's own table directories (ignored once it names its segment) into ``_trash``."""
    tables = [e for e in os.scandir(run_dir) if e.is_dir(follow_symlinks=False)]
    if not tables:
        return
    target = lake.root / "_trash" / f"compacted-{segment}" / run_dir.name
    target.mkdir(parents=True, exist_ok=True)
    for e in tables:
        dest = target / e.name
        if dest.exists():
            shutil.rmtree(dest)
        os.rename(e.path, dest)
    (run_dir / f"{catalog.POINTER_FILE}.tmp").unlink(missing_ok=True)


def roll_compaction(lake: "Lake", journal: Path) -> None:
    """Finish (or, before its segment is in place, drop) a journaled compaction or uncompaction of
    :mod:`.compact` (under the lock)."""
    try:
        plan = json.loads(journal.read_text())
        op, runs = plan["op"], plan["runs"]
    except FileNotFoundError:
        return
    except (OSError, ValueError, KeyError, TypeError):
        journal.unlink(missing_ok=True)  # torn while being written: nothing after it happened
        lake._write_index()
        return
    if op == "uncompact":
        for rid in runs:
            d = lake.runs_dir / f"{PARTITION_COLUMN}={rid}"
            if catalog.read_pointer(d) is not None and d.is_dir():  # not switched yet: drop what was written back
                for e in os.scandir(d):
                    if e.is_dir(follow_symlinks=False):
                        shutil.rmtree(e.path)
    else:
        sid = plan["segment"]
        seg_dir = lake.segments_dir / f"{catalog.SEGMENT_PREFIX}{sid}"
        staging = lake.staging_dir / plan.get("staging", "-")
        if not seg_dir.is_dir():
            if staging.is_dir():
                (staging / "_writer.json").unlink(missing_ok=True)
                seg_dir.parent.mkdir(exist_ok=True)
                os.rename(staging, seg_dir)
                _fsync(seg_dir.parent)
                _step("segment renamed into place")
            else:  # nothing to roll forward: the runs still hold their own files
                journal.unlink()
                lake._write_index()
                return
        first = True
        for rid, inode in runs.items():
            d = lake.runs_dir / f"{PARTITION_COLUMN}={rid}"
            if _inode(d) != inode:
                continue  # replaced or quarantined since: the segment's rows of it are left out
            if catalog.read_pointer(d) != sid:  # none yet, or a merged segment's: atomic rename
                _write_pointer(d, sid)
                if first:
                    _step("first run points at its segment")
            _move_own_tables(lake, d, sid)
            if first:
                _step("first run's own files moved")
                first = False
    lake._write_index()
    _step("index written")
    journal.unlink()
    lake._invalidate()



def _may_hold(stats, run_id: str) -> bool:
    """Whether a row group with these ``run_id`` statistics may hold rows of ``run_id``."""
    if stats is None or not stats.has_min_max:
        return True
    return stats.min <= run_id <= stats.max


def _inode(path: Path) -> int | None:
    try:
        return os.stat(path).st_ino
    except (FileNotFoundError, NotADirectoryError):
        return None


def _select_declared(schema: pa.Schema, present: set[str], table: str | None = None) -> str:
    """The declared columns; a nullable one no file holds (declared after they were written) as NULL;
    samples of lakes written before the one layout in it (:func:`pipelines.lake.layout.samples_select_sql`)."""
    types = {f.name: f.type for f in schema}
    if table == "samples":
        return ", ".join(layout.samples_select_sql(schema.names, present, _quote,
                                                   lambda n: f"CAST(NULL AS {_duck_type(types[n])}) AS {_quote(n)}"))
    return ", ".join(_quote(f.name) if f.name in present or not f.nullable
                     else f"CAST(NULL AS {_duck_type(f.type)}) AS {_quote(f.name)}" for f in schema)


@contextmanager
def _reading(path: Path):
    """Errors of reading one lake file as a one-line :class:`LakeError` naming it."""
    try:
        yield
    except (pa.ArrowException, OSError) as exc:
        run = next((q.name.split("=", 1)[1] for q in path.parents if q.name.startswith(PARTITION_COLUMN + "=")), "?")
        raise LakeError(f"{path}: unreadable file of run {run} ({_one_line(exc)}); "
                        "see `cyclo lake check`, and `cyclo lake repair` to quarantine the run") from exc


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= 200 else text[:197] + "..."


def damage(run_dir: Path) -> str | None:
    """What makes a committed run unreadable (cheap: the manifest row and every file's footer), or None."""
    manifest = run_dir / MANIFEST_FILE
    try:
        t = pq.read_table(manifest)
        if t.num_rows != 1:
            return f"{manifest}: {t.num_rows} manifest rows, expected 1"
    except (pa.ArrowException, OSError) as exc:
        return f"{manifest}: {_one_line(exc)}"
    for f in sorted(run_dir.glob("*/part-*.parquet")):
        try:
            pq.read_metadata(f)
        except (pa.ArrowException, OSError) as exc:
            return f"{f}: {_one_line(exc)}"
    return None


def staging_is_dead(d: Path) -> bool:
    """True for a staging directory whose writer is gone (or, without a writer record, older than 10 min)."""
    try:
        info = json.loads((d / "_writer.json").read_text())
    except (OSError, ValueError):  # not yet written, or torn by a crash: judge by age
        try:
            return time.time() - d.stat().st_mtime > 600
        except FileNotFoundError:
            return False
    return not _process_alive(info)


def _sql_string(s: str) -> str:
    return "'" + s.replace("'", "''") + "'"


def _quote(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


def _duck_type(t: pa.DataType) -> str:
    if pa.types.is_list(t) or pa.types.is_large_list(t):
        return _duck_type(t.value_type) + "[]"
    if pa.types.is_timestamp(t):
        return "TIMESTAMPTZ" if t.tz else "TIMESTAMP"
    simple = {pa.string(): "VARCHAR", pa.int64(): "BIGINT", pa.int32(): "INTEGER", pa.float64(): "DOUBLE",
              pa.bool_(): "BOOLEAN", pa.float32(): "FLOAT", pa.int16(): "SMALLINT", pa.int8(): "TINYINT",
              pa.date32(): "DATE", pa.large_string(): "VARCHAR"}
    try:
        return simple[t]
    except KeyError:
        raise LakeError(f"no DuckDB type for {t}") from None
