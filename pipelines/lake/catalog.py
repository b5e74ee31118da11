"""The lake's index of committed runs: one parquet file read instead of one manifest per run.

``<root>/_index.parquet`` holds one row per committed run: its manifest row, the inode and mtime of
its directory, and every file the run holds (table, name, size, mtime, rows, column names) with the
mtime of each table directory. It is rewritten whole (temporary file, fsync, ``os.replace``)
under the lake's lock by every commit, restore, repair and gc, and by a reader that found it
missing or stale when the lock is free. The schema metadata records the inode and mtime of ``runs/``
after the writer's last rename.

Opening reads the index, stats ``runs/`` and lists ``_staging`` (O(1) in the number of runs). When
``runs/`` changed since the index was written, or a commit journal names a run, ``runs/`` is listed
and each directory the index does not know (new inode) is read from disk: a crash between a run's
rename and the index update never hides the run. Damage is found by comparing each indexed file's
size and mtime, and each table directory's mtime, with one ``stat`` (in threads); only a file or
directory that differs is opened (footer rows, directory listing). A run whose files do not match
its manifest is left out of every table with a warning naming the file (:class:`Snapshot`).
"""
from __future__ import annotations

import json
import os
import uuid
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

INDEX_FILE = "_index.parquet"
INDEX_FORMAT = "cyclo-lake-index/1"
_MANIFEST = "manifest.parquet"
_PREFIX = "run_id="
_STAT_THREADS = 8

_FILE = pa.struct([("table", pa.string()), ("name", pa.string()), ("size", pa.int64()), ("mtime_ns", pa.int64()),
                   ("rows", pa.int64()), ("columns", pa.string())])
_DIR = pa.struct([("table", pa.string()), ("mtime_ns", pa.int64())])
_TS = pa.timestamp("us", tz="UTC")
MANIFEST_COLUMNS = ["kind", "status", "created_at_utc", "committed_at_utc", "seed", "parameters_json",
                    "code_version", "tables_json"]
INDEX_SCHEMA = pa.schema([
    ("run_id", pa.string()), ("inode", pa.int64()),
    ("kind", pa.string()), ("status", pa.string()), ("created_at_utc", _TS), ("committed_at_utc", _TS),
    ("seed", pa.int64()), ("parameters_json", pa.string()), ("code_version", pa.string()),
    ("tables_json", pa.string()),
    ("manifest_size", pa.int64()), ("manifest_mtime_ns", pa.int64()),
    ("table_dirs", pa.list_(_DIR)), ("files", pa.list_(_FILE)),
    ("problem", pa.string()),  # what was wrong when the run was indexed (null: consistent)
])


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= 200 else text[:197] + "..."


def scan_run(run_dir: Path) -> dict | None:
    """The index row of one run directory read from disk (manifest, every footer), or None when it
    holds no manifest (not a committed run). ``problem`` names the first mismatch with the manifest."""
    try:
        st = os.stat(run_dir)
        mst = os.stat(run_dir / _MANIFEST)
    except FileNotFoundError:
        return None
    row: dict = {"run_id": run_dir.name[len(_PREFIX):], "inode": st.st_ino, "manifest_size": mst.st_size,
                 "manifest_mtime_ns": mst.st_mtime_ns, "table_dirs": [], "files": [], "problem": None,
                 **{c: None for c in MANIFEST_COLUMNS}}
    problems: list[str] = []
    declared = None
    manifest = run_dir / _MANIFEST
    try:
        t = pq.read_table(manifest)
        if t.num_rows != 1:
            raise ValueError(f"{t.num_rows} manifest rows, expected 1")
        values = t.to_pylist()[0]
        for c in MANIFEST_COLUMNS:
            row[c] = values.get(c)
        declared = json.loads(values["tables_json"])
        if not isinstance(declared, dict):
            raise ValueError("tables_json is not an object")
    except (pa.ArrowException, OSError, ValueError, KeyError, TypeError) as exc:
        problems.append(f"{manifest}: {_one_line(exc)}")
    found: dict[str, int] = {}
    try:
        entries = sorted(os.scandir(run_dir), key=lambda e: e.name)
    except OSError as exc:
        entries = []
        problems.append(f"{run_dir}: {_one_line(exc)}")
    for entry in entries:
        if entry.name == _MANIFEST:
            continue
        if not entry.is_dir(follow_symlinks=False):
            problems.append(f"{entry.path}: a file the manifest does not list")
            continue
        table = entry.name
        row["table_dirs"].append({"table": table, "mtime_ns": os.stat(entry.path).st_mtime_ns})
        total = 0
        for f in sorted(os.scandir(entry.path), key=lambda e: e.name):
            if not (f.name.startswith("part-") and f.name.endswith(".parquet")) or not f.is_file():
                problems.append(f"{f.path}: a file the manifest does not list")
                continue
            fst = os.stat(f.path)
            try:
                meta = pq.read_metadata(f.path)
                rows, names = meta.num_rows, meta.schema.to_arrow_schema().names
            except (pa.ArrowException, OSError) as exc:
                problems.append(f"{f.path}: {_one_line(exc)}")
                rows, names = -1, []
            total += max(rows, 0)
            row["files"].append({"table": table, "name": f.name, "size": fst.st_size, "mtime_ns": fst.st_mtime_ns,
                                 "rows": rows, "columns": ",".join(names)})
        found[table] = total
    if declared is not None:
        for table in sorted(set(declared) | set(found)):
            want, have = declared.get(table), found.get(table)
            if want is None:
                problems.append(f"{run_dir / table}: table {table} ({have} rows) is not in the manifest")
            elif have is None:
                problems.append(f"{run_dir / table}: missing (the manifest lists {want} rows of {table})")
            elif want != have:
                problems.append(f"{run_dir / table}: the manifest lists {want} rows of {table}, the files hold {have}")
    row["problem"] = problems[0] if problems else None
    return row


def read_index(root: Path) -> tuple[pa.Table, dict] | None:
    """The stored index and its metadata, or None if missing, unreadable or of another format."""
    path = root / INDEX_FILE
    try:
        t = pq.read_table(path)
    except (FileNotFoundError, NotADirectoryError):
        return None
    except (pa.ArrowException, OSError):
        return None  # torn by hand or a foreign file: rebuilt from the runs
    meta = {k.decode(): v.decode() for k, v in (t.schema.metadata or {}).items()}
    if meta.get("format") != INDEX_FORMAT or not t.schema.remove_metadata().equals(INDEX_SCHEMA):
        return None
    return t, meta


def write_index(root: Path, rows: pa.Table, runs_key: str) -> None:
    """Replace the index atomically (call under the lake's lock)."""
    table = rows.select(INDEX_SCHEMA.names).cast(INDEX_SCHEMA).replace_schema_metadata(
        {"format": INDEX_FORMAT, "runs_key": runs_key})
    tmp = root / f"{INDEX_FILE}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp"
    try:
        pq.write_table(table, tmp, compression="zstd")
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, root / INDEX_FILE)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def rows_table(rows: list[dict]) -> pa.Table:
    return pa.Table.from_pylist(rows, schema=INDEX_SCHEMA) if rows else INDEX_SCHEMA.empty_table()


def _mtime(path: Path) -> int | None:
    try:
        return os.stat(path).st_mtime_ns
    except FileNotFoundError:
        return None


def _runs_key(path: Path) -> str:
    """Inode and mtime of ``runs/`` (a copied lake has another inode: its index is re-checked)."""
    try:
        st = os.stat(path)
        return f"{st.st_ino}:{st.st_mtime_ns}"
    except FileNotFoundError:
        return "-"


def journaled_runs(staging: Path) -> set[str]:
    """Run ids named by unfinished commit journals (their directories may be mid-swap)."""
    out = set()
    try:
        names = os.listdir(staging)
    except (FileNotFoundError, NotADirectoryError):
        return out
    for n in names:
        if n.endswith(".commit"):
            try:
                out.add((staging / n).read_text())
            except OSError:
                continue
    return out


@dataclass
class Reconciled:
    """The index as it stands on disk: ``table`` (rows of every committed run directory), whether it
    differs from the stored one (``changed``), and the mtime of ``runs/`` it was checked against."""

    table: pa.Table
    changed: bool
    runs_key: str


def reconcile(root: Path, *, force_listing: bool = False) -> Reconciled:
    """The stored index brought up to date with ``runs/`` (new or renamed-in directories read from disk,
    vanished ones dropped). Lists ``runs/`` only if its mtime moved, a journal is pending, the index is
    missing, or ``force_listing`` (writers, under the lock)."""
    runs_dir = root / "runs"
    runs_key = _runs_key(runs_dir)
    stored = read_index(root)
    journaled = journaled_runs(root / "_staging")
    if stored is not None and not force_listing and not journaled and stored[1].get("runs_key") == runs_key:
        return Reconciled(stored[0], False, runs_key)
    table = stored[0] if stored is not None else INDEX_SCHEMA.empty_table()
    known = dict(zip(table.column("run_id").to_pylist(), table.column("inode").to_pylist()))
    try:
        listing = {e.name[len(_PREFIX):]: e.inode() for e in os.scandir(runs_dir)
                   if e.name.startswith(_PREFIX) and e.is_dir(follow_symlinks=False)}
    except (FileNotFoundError, NotADirectoryError):
        listing = {}
    keep = [i for i, rid in enumerate(table.column("run_id").to_pylist())
            if listing.get(rid) == known[rid] and rid not in journaled]
    ids = table.column("run_id").to_pylist()
    kept_ids = {ids[i] for i in keep}
    todo = [runs_dir / f"{_PREFIX}{rid}" for rid in sorted(set(listing) - kept_ids)]
    if len(todo) > 16:  # a lake without an index (or copied): its runs read once, in threads
        with ThreadPoolExecutor(_STAT_THREADS) as ex:
            fresh = [row for row in ex.map(scan_run, todo) if row is not None]
    else:
        fresh = [row for row in map(scan_run, todo) if row is not None]
    out = table.take(pa.array(keep, pa.int64())) if len(keep) != table.num_rows else table
    if fresh:
        out = pa.concat_tables([out, rows_table(fresh)])
    changed = stored is None or len(keep) != table.num_rows or bool(fresh) or stored[1].get("runs_key") != runs_key
    return Reconciled(out, changed, runs_key)


@dataclass
class Snapshot:
    """The committed runs as verified now: ``healthy`` index rows, ``damaged`` run -> the problem."""

    index: pa.Table
    healthy: pa.Table
    damaged: dict[str, str] = field(default_factory=dict)

    def files(self, runs_dir: Path, table: str) -> list[Path]:
        """Files of ``table`` over the healthy runs, run by run, in part order."""
        return [Path(f) for f in self.file_names(runs_dir, table)]

    def file_names(self, runs_dir: Path, table: str) -> list[str]:
        """:meth:`files` as absolute path strings (no Path object per file)."""
        base = f"{os.path.abspath(runs_dir)}{os.sep}{_PREFIX}"
        out = []
        for rid, files in zip(self.healthy.column("run_id").to_pylist(), _files_of(self.healthy, table)):
            out += [f"{base}{rid}{os.sep}{table}{os.sep}{n}" for n in files]
        return out

    def tables(self) -> set[str]:
        flat = pc.list_flatten(self.healthy.column("files"))
        return set(pc.unique(flat.combine_chunks().field("table") if flat.num_chunks else
                                     pa.array([], pa.string())).to_pylist()) if len(flat) else set()

    def columns(self, table: str) -> list[set[str]]:
        """The distinct column sets of the files of ``table`` (healthy runs)."""
        flat = pc.list_flatten(self.healthy.column("files")).combine_chunks()
        if not len(flat):
            return []
        mask = pc.equal(flat.field("table"), table)
        cols = pc.unique(pc.filter(flat.field("columns"), mask)).to_pylist()
        return [set(c.split(",")) if c else set() for c in cols]


def _files_of(t: pa.Table, table: str) -> list[list[str]]:
    per_run = t.column("files").to_pylist() if t.num_rows < 64 else None
    if per_run is not None:
        return [[f["name"] for f in files if f["table"] == table] for files in per_run]
    col = t.column("files").combine_chunks()
    offsets = col.offsets.to_pylist()
    values = col.values
    tables = values.field("table").to_pylist()
    names = values.field("name").to_pylist()
    return [[names[j] for j in range(offsets[i], offsets[i + 1]) if tables[j] == table] for i in range(len(t))]


def verify(runs_dir: Path, index: pa.Table) -> dict[str, str]:
    """Run id -> problem for every indexed run whose files differ from the index (one stat per file,
    manifest and table directory; footers and listings only where a stat differs)."""
    n = index.num_rows
    damaged: dict[str, str] = {}
    if n == 0:
        return damaged
    run_ids = index.column("run_id").to_pylist()
    for rid, problem in zip(run_ids, index.column("problem").to_pylist()):
        if problem is not None:
            damaged[rid] = problem
    bases = [f"{runs_dir}{os.sep}{_PREFIX}{rid}{os.sep}" for rid in run_ids]
    checks: list[tuple] = []  # (run index, path, expected size or None for a dir, expected mtime, extra)
    msize = index.column("manifest_size").to_pylist()
    mmtime = index.column("manifest_mtime_ns").to_pylist()
    for i in range(n):
        checks.append((i, bases[i] + _MANIFEST, msize[i], mmtime[i], "manifest"))
    dirs = index.column("table_dirs").combine_chunks()
    d_off = dirs.offsets.to_pylist()
    d_table = dirs.values.field("table").to_pylist()
    d_mtime = dirs.values.field("mtime_ns").to_pylist()
    files = index.column("files").combine_chunks()
    f_off = files.offsets.to_pylist()
    fv = files.values
    f_table, f_name = fv.field("table").to_pylist(), fv.field("name").to_pylist()
    f_size, f_mtime, f_rows = fv.field("size").to_pylist(), fv.field("mtime_ns").to_pylist(), fv.field("rows").to_pylist()
    for i in range(n):
        for j in range(d_off[i], d_off[i + 1]):
            checks.append((i, bases[i] + d_table[j], None, d_mtime[j], d_table[j]))
        for j in range(f_off[i], f_off[i + 1]):
            checks.append((i, f"{bases[i]}{f_table[j]}{os.sep}{f_name[j]}", f_size[j], f_mtime[j], f_rows[j]))

    def stat_chunk(chunk):
        out = []
        st = os.stat
        for c in chunk:
            try:
                s = st(c[1])
            except OSError:
                out.append((c, None))
                continue
            if s.st_mtime_ns != c[3] or (c[2] is not None and s.st_size != c[2]):
                out.append((c, s))
        return out

    size = max(256, len(checks) // (_STAT_THREADS * 4) + 1)
    chunks = [checks[k:k + size] for k in range(0, len(checks), size)]
    if len(chunks) == 1:
        differing = stat_chunk(chunks[0])
    else:
        with ThreadPoolExecutor(_STAT_THREADS) as ex:
            differing = [d for part in ex.map(stat_chunk, chunks) for d in part]
    for (i, path, size_, _, extra), s in differing:
        rid = run_ids[i]
        if rid in damaged:
            continue
        problem = _explain(path, size_, extra, s, index, i, f_off, f_table, f_name)
        if problem is not None:
            damaged[rid] = problem
    return damaged


def _explain(path: str, size, extra, s, index: pa.Table, i: int, f_off, f_table, f_name) -> str | None:
    """Why a file or directory whose stat differs from the index damages its run (None: it does not)."""
    if s is None:
        return f"{path}: missing (the manifest lists it)"
    if extra == "manifest":
        try:
            t = pq.read_table(path)
            row = t.to_pylist()[0] if t.num_rows == 1 else None
        except (pa.ArrowException, OSError) as exc:
            return f"{path}: {_one_line(exc)}"
        if row is None or any(row.get(c) != index.column(c)[i].as_py() for c in ("kind", "parameters_json",
                                                                                 "tables_json", "seed")):
            return f"{path}: the manifest changed since the run was committed"
        return None
    if size is None:  # a table directory: compare its listing with the indexed files
        table = extra
        want = {f_name[j] for j in range(f_off[i], f_off[i + 1]) if f_table[j] == table}
        try:
            have = set(os.listdir(path))
        except OSError as exc:
            return f"{path}: {_one_line(exc)}"
        if have - want:
            return f"{Path(path) / sorted(have - want)[0]}: a file the manifest does not list"
        if want - have:
            return f"{Path(path) / sorted(want - have)[0]}: missing (the manifest lists it)"
        return None
    try:
        rows = pq.read_metadata(path).num_rows
    except (pa.ArrowException, OSError) as exc:
        return f"{path}: {_one_line(exc)}"
    if rows != extra:
        return f"{path}: {rows} rows, the run committed {extra}"
    return None
