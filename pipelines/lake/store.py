"""The parquet lake: staged writes, atomic commit, committed-only reads, DuckDB views.

Layout (one directory per committed run, so a run appears or disappears with one rename)::

    <root>/runs/run_id=<id>/manifest.parquet          the run's row of the ``runs`` table
    <root>/runs/run_id=<id>/<table>/part-00000.parquet  its rows of <table> (no run_id column)
    <root>/_staging/<id>.<pid>.<nonce>/               a run being written (invisible)
    <root>/_staging/<id>.<pid>.<nonce>.commit         commit journal while it is renamed in
    <root>/_trash/                                    replaced runs, deleted after the commit

Commit protocol: every table is written into the staging directory, files are fsynced, the
manifest row (status ``committed``) is written next to them, a journal file is written, the
previous run of the same id (if any) is renamed into ``_trash`` and the staging directory is
renamed to ``runs/run_id=<id>``. A crash before the journal leaves only staging (removed by the
next writer once the writing process is dead); a crash after it is rolled forward by the next
writer. Readers see ``runs/*`` only, so plain DuckDB and polars see committed runs only::

    SELECT * FROM read_parquet('data/lake/runs/*/results/*.parquet', hive_partitioning = true)
    pl.scan_parquet('data/lake/runs/*/results/*.parquet', hive_partitioning=True)
"""
from __future__ import annotations

import fcntl
import hashlib
import json
import os
import re
import shutil
import socket
import subprocess
import time
import uuid
from contextlib import contextmanager
from datetime import datetime, timezone
from functools import lru_cache
from pathlib import Path
from typing import Iterator

import polars as pl
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from .schema import PARTITION_COLUMN, TABLES, file_schema, table_schema

ROW_GROUP_ROWS = 65_536
FILE_ROWS = 16 * ROW_GROUP_ROWS
MANIFEST_FILE = "manifest.parquet"
_RUN_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,127}$")
_PART = "part-{:05d}.parquet"


class LakeError(ValueError):
    """Bad use of the lake (unknown run or table, data not matching the declared schema)."""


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
    if not isinstance(run_id, str) or not _RUN_ID.match(run_id):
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
        for writer, _, _ in self._writers.values():
            writer.close()
        self._writers.clear()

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
    """A parquet lake rooted at ``root`` (argument > ``CYCLO_LAKE`` > ``data/lake``)."""

    def __init__(self, root: str | Path | None = None):
        self.root = Path(root) if root is not None else default_lake_root()

    # -- layout ---------------------------------------------------------------------------------
    @property
    def runs_dir(self) -> Path:
        return self.root / "runs"

    def run_dir(self, run_id: str) -> Path:
        return self.runs_dir / f"{PARTITION_COLUMN}={check_run_id(run_id)}"

    def _run_dirs(self) -> list[Path]:
        if not self.runs_dir.is_dir():
            return []
        return sorted(p for p in self.runs_dir.iterdir() if p.name.startswith(PARTITION_COLUMN + "=")
                      and (p / MANIFEST_FILE).is_file())

    @contextmanager
    def _lock(self):
        self.root.mkdir(parents=True, exist_ok=True)
        with open(self.root / "_lock", "a+") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)

    # -- writing --------------------------------------------------------------------------------
    @contextmanager
    def run(self, kind: str, parameters: dict, seed: int | None = None,
            run_id: str | None = None) -> Iterator[RunWriter]:
        """Stage a run; it becomes visible (atomically, replacing a run of the same id) on clean exit."""
        if not re.match(r"^[a-z][a-z0-9_]*$", kind or ""):
            raise LakeError(f"run kind {kind!r}: use lower-case letters, digits and '_'")
        canonical_json(parameters)  # fail early on NaN or unserialisable parameters
        created = datetime.now(timezone.utc)
        run_id = check_run_id(run_id or make_run_id(kind, parameters, seed, created))
        self.recover()
        staging_root = self.root / "_staging"
        staging_root.mkdir(parents=True, exist_ok=True)
        pid = os.getpid()
        staging = staging_root / f"{run_id}.{pid}.{uuid.uuid4().hex[:8]}"
        staging.mkdir()
        info = {"run_id": run_id, "kind": kind, "pid": pid, "host": socket.gethostname(),
                "start": _process_start(pid), "created_at_utc": created.isoformat()}
        (staging / "_writer.json").write_text(json.dumps(info))
        writer = RunWriter(self, run_id, kind, parameters, seed, staging, created)
        try:
            yield writer
            writer._close()
            self._commit(writer)
        except BaseException:
            writer._close()
            shutil.rmtree(staging, ignore_errors=True)
            raise

    def _commit(self, w: RunWriter) -> None:
        pq.write_table(w._manifest(), w.path / MANIFEST_FILE, compression="zstd")
        for path in [*w._files, w.path / MANIFEST_FILE]:
            _fsync(path)
        for d in {p.parent for p in w._files} | {w.path}:
            _fsync(d)
        journal = w.path.with_name(w.path.name + ".commit")
        journal.write_text(w.run_id)
        _fsync(journal)
        _fsync(journal.parent)
        with self._lock():
            self._roll_forward(journal)

    def _roll_forward(self, journal: Path) -> None:
        """Finish a journaled commit (idempotent): swap the staged run into place, drop the old."""
        try:
            run_id = journal.read_text().strip()
        except FileNotFoundError:
            return  # another process (recover) finished this commit already
        staging = journal.with_name(journal.name[: -len(".commit")])
        target = self.run_dir(run_id)
        if staging.is_dir():
            (staging / "_writer.json").unlink(missing_ok=True)
            target.parent.mkdir(parents=True, exist_ok=True)
            trash = self.root / "_trash" / f"{run_id}.{uuid.uuid4().hex[:8]}"
            if target.exists():
                trash.parent.mkdir(parents=True, exist_ok=True)
                os.rename(target, trash)
            os.rename(staging, target)
            _fsync(target.parent)
        journal.unlink()
        shutil.rmtree(self.root / "_trash", ignore_errors=True)

    def recover(self) -> None:
        """Roll journaled commits forward and delete staging left by dead writers."""
        staging_root = self.root / "_staging"
        if not staging_root.is_dir():
            return
        with self._lock():
            for journal in sorted(staging_root.glob("*.commit")):
                self._roll_forward(journal)
            for d in staging_root.iterdir():
                if not d.is_dir():
                    continue
                try:
                    info = json.loads((d / "_writer.json").read_text())
                except (OSError, ValueError):  # not yet written, or torn by a crash: judge by age
                    try:
                        info = {} if time.time() - d.stat().st_mtime > 600 else None
                    except FileNotFoundError:
                        continue
                if info is not None and (not info or not _process_alive(info)):
                    shutil.rmtree(d, ignore_errors=True)

    # -- reading --------------------------------------------------------------------------------
    def has_run(self, run_id: str) -> bool:
        return (self.run_dir(run_id) / MANIFEST_FILE).is_file()

    def files(self, table_name: str, run_id: str | None = None) -> list[Path]:
        """Parquet files of ``table_name`` in committed runs (one run if ``run_id``)."""
        table_schema(table_name)
        if run_id is not None:
            dirs = [self.run_dir(run_id)] if self.has_run(run_id) else []
        else:
            dirs = self._run_dirs()
        if table_name == "runs":
            return [d / MANIFEST_FILE for d in dirs]
        return [f for d in dirs for f in sorted((d / table_name).glob("part-*.parquet"))]

    def read(self, table_name: str, run_id: str | None = None, columns: list[str] | None = None) -> pl.DataFrame:
        """Rows of ``table_name`` from committed runs (all, or ``run_id``), declared column order."""
        schema = table_schema(table_name)
        if run_id is not None and not self.has_run(run_id):
            raise LakeError(f"run {run_id!r} is not in the lake at {self.root} (no committed run of that id)")
        names = columns or schema.names
        file_names = [n for n in names if n != PARTITION_COLUMN]
        parts = []
        for f in self.files(table_name, run_id):
            t = pq.read_table(f, columns=file_names)
            rid = f.parent.name if table_name == "runs" else f.parent.parent.name
            rid = rid.split("=", 1)[1]
            parts.append(t.append_column(PARTITION_COLUMN, pa.array([rid] * t.num_rows, pa.string())))
        if parts:
            table = pa.concat_tables(parts, promote_options="permissive")
        else:
            table = schema.empty_table()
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
        """Rows of ``table_name`` in ``run_id`` (from parquet metadata, reads no data)."""
        return sum(pq.ParquetFile(f).metadata.num_rows for f in self.files(table_name, run_id))

    def iter_batches(self, table_name: str, run_id: str, batch_rows: int = ROW_GROUP_ROWS,
                     columns: list[str] | None = None) -> Iterator[pa.Table]:
        """Stream ``table_name`` of ``run_id`` in tables of at most ``batch_rows`` rows (no run_id)."""
        if not self.has_run(run_id):
            raise LakeError(f"run {run_id!r} is not in the lake at {self.root} (no committed run of that id)")
        for f in self.files(table_name, run_id):
            # One row group at a time (iter_batches' read-ahead holds far more than one batch).
            with pq.ParquetFile(f, pre_buffer=False) as pf:
                for i in range(pf.num_row_groups):
                    group = pf.read_row_group(i, columns=columns, use_threads=False)
                    for start in range(0, group.num_rows, batch_rows):
                        yield group.slice(start, batch_rows)
                    del group

    def connect(self, database: str = ":memory:") -> "duckdb.DuckDBPyConnection":  # noqa: F821
        """DuckDB connection with one view per table over the committed parquet files, in place."""
        import duckdb

        con = duckdb.connect(database, config={"autoinstall_known_extensions": False,
                                               "autoload_known_extensions": False})
        run_dirs = self._run_dirs()
        found = {p.name for d in run_dirs for p in d.iterdir() if p.is_dir()}
        for name in [*TABLES, *sorted(found - set(TABLES))]:
            if name == "runs":
                files = [d / MANIFEST_FILE for d in run_dirs]
            else:
                files = [f for d in run_dirs for f in sorted((d / name).glob("part-*.parquet"))]
            schema = TABLES.get(name)
            if files:
                listing = ", ".join(_sql_string(str(f.resolve())) for f in files)
                source = (f"read_parquet([{listing}], hive_partitioning = true, "
                          f"hive_types = {{'run_id': VARCHAR}}, union_by_name = true)")
                select = ", ".join(_quote(n) for n in schema.names) if schema is not None \
                    else "run_id, * EXCLUDE (run_id)"  # a table no module registered: as stored
                con.execute(f"CREATE OR REPLACE TEMP VIEW {_quote(name)} AS SELECT {select} FROM {source}")
            elif schema is not None:
                cols = ", ".join(f"CAST(NULL AS {_duck_type(f.type)}) AS {_quote(f.name)}" for f in schema)
                con.execute(f"CREATE OR REPLACE TEMP VIEW {_quote(name)} AS SELECT {cols} LIMIT 0")
        return con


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
