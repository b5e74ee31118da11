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
INDEX_FORMAT = "cyclo-lake-index/2"  # /2: segments (compacted runs, compact.py)
_MANIFEST = "manifest.parquet"
_PREFIX = "run_id="
SEGMENTS_DIR = "segments"
SEGMENT_PREFIX = "segment="
POINTER_FILE = "_segment"  # in a compacted run's directory: the id of the segment holding its rows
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
    ("segment", pa.string()),  # compacted: the segment holding its rows (its own table dirs are then ignored)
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
                 "segment": read_pointer(run_dir), **{c: None for c in MANIFEST_COLUMNS}}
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
    if row["segment"] is not None:  # compacted: its rows are checked with its segment's (verify)
        row["problem"] = problems[0] if problems else None
        return row
    found = _scan_tables(run_dir, row, problems, "the manifest", part_files_only=True)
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


def _scan_tables(folder: Path, record: dict, problems: list, listed_by: str, *, part_files_only: bool) -> dict:
    """Rows per table folder of a run or segment ``folder``, reading each file's footer only: appends to
    ``record["table_dirs"]`` and ``record["files"]`` and names what is wrong in ``problems`` (a stray file;
    with ``part_files_only`` also one inside a table folder that is no ``part-*.parquet``)."""
    found: dict[str, int] = {}
    try:
        entries = sorted(os.scandir(folder), key=lambda e: e.name)
    except OSError as exc:
        entries = []
        problems.append(f"{folder}: {_one_line(exc)}")
    for entry in entries:
        if entry.name == _MANIFEST:
            continue
        if not entry.is_dir(follow_symlinks=False):
            problems.append(f"{entry.path}: a file {listed_by} does not list")
            continue
        table = entry.name
        record["table_dirs"].append({"table": table, "mtime_ns": os.stat(entry.path).st_mtime_ns})
        total = 0
        for f in sorted(os.scandir(entry.path), key=lambda e: e.name):
            if part_files_only and (not (f.name.startswith("part-") and f.name.endswith(".parquet")) or not f.is_file()):
                problems.append(f"{f.path}: a file {listed_by} does not list")
                continue
            fst = os.stat(f.path)
            try:
                meta = pq.read_metadata(f.path)
                rows, names = meta.num_rows, meta.schema.to_arrow_schema().names
            except (pa.ArrowException, OSError) as exc:
                problems.append(f"{f.path}: {_one_line(exc)}")
                rows, names = -1, []
            total += max(rows, 0)
            record["files"].append({"table": table, "name": f.name, "size": fst.st_size, "mtime_ns": fst.st_mtime_ns,
                                    "rows": rows, "columns": ",".join(names)})
        found[table] = total
    return found


def read_pointer(run_dir: Path) -> str | None:
    """The segment id a compacted run's directory points at, or None (its rows are its own files)."""
    try:
        text = (Path(run_dir) / POINTER_FILE).read_text()
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError:
        return "?"  # unreadable: no segment of that name, so the run is reported damaged
    return text.strip() or "?"


def scan_segment(seg_dir: Path) -> dict | None:
    """The index entry of one segment directory read from disk (its manifest of member runs, every
    file's footer), or None if it holds no manifest. ``problem`` names the first mismatch: each
    table's rows must be the sum of its members' rows (their ``tables_json``)."""
    try:
        st = os.stat(seg_dir)
        mst = os.stat(seg_dir / _MANIFEST)
    except FileNotFoundError:
        return None
    entry: dict = {"segment": seg_dir.name[len(SEGMENT_PREFIX):], "inode": st.st_ino,
                   "manifest_size": mst.st_size, "manifest_mtime_ns": mst.st_mtime_ns,
                   "members": [], "tables": {}, "table_dirs": [], "files": [], "problem": None}
    problems: list[str] = []
    declared: dict[str, int] = {}
    try:
        t = pq.read_table(seg_dir / _MANIFEST, columns=["run_id", "tables_json"])
        entry["members"] = t.column("run_id").to_pylist()
        for text in t.column("tables_json").to_pylist():
            for table, rows in json.loads(text).items():
                declared[table] = declared.get(table, 0) + int(rows)
    except (pa.ArrowException, OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        problems.append(f"{seg_dir / _MANIFEST}: {_one_line(exc)}")
        declared = None
    entry["tables"] = declared or {}
    found = _scan_tables(seg_dir, entry, problems, "the segment's manifest", part_files_only=False)
    if declared is not None:
        for table in sorted(set(declared) | set(found)):
            if declared.get(table, 0) != found.get(table, 0) or (table in declared) != (table in found):
                problems.append(f"{seg_dir / table}: the segment's runs list {declared.get(table, 0)} rows of {table}, "
                                f"the files hold {found.get(table, 0)}")
    entry["problem"] = problems[0] if problems else None
    return entry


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
    if meta.get("format") == "cyclo-lake-index/1" and "segment" not in t.column_names:
        # the previous version's index (no segments yet): its rows as they are, not every run read again
        t = t.append_column(INDEX_SCHEMA.field("segment"), pa.nulls(t.num_rows, pa.string()))
        meta["format"] = INDEX_FORMAT
    if meta.get("format") != INDEX_FORMAT or not t.schema.remove_metadata().equals(INDEX_SCHEMA):
        return None
    try:
        meta["segments"] = json.loads(meta.get("segments") or "[]")
    except ValueError:
        return None
    return t, meta


def write_index(root: Path, rows: pa.Table, runs_key: str, segments: list[dict] | None = None,
                segments_key: str = "-") -> None:
    """Replace the index atomically (call under the lake's lock). ``segments``: the entries of
    :func:`scan_segment` (a few per lake), kept in the file's metadata."""
    table = rows.select(INDEX_SCHEMA.names).cast(INDEX_SCHEMA).replace_schema_metadata(
        {"format": INDEX_FORMAT, "runs_key": runs_key, "segments_key": segments_key,
         "segments": json.dumps(segments or [], separators=(",", ":"))})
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


COMPACT_JOURNAL = ".compact"


def journaled_runs(staging: Path) -> set[str]:
    """Run ids named by unfinished commit journals (their directories may be mid-swap) and by
    unfinished compactions (``*.compact``: JSON with the ``runs`` being moved into or out of a segment)."""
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
        elif n.endswith(COMPACT_JOURNAL):
            try:
                out |= set(json.loads((staging / n).read_text()).get("runs", {}))
            except (OSError, ValueError, AttributeError):
                out.add("?")  # torn: still a journal (recovery removes it)
    return out


@dataclass
class Reconciled:
    """The index as it stands on disk: ``table`` (rows of every committed run directory), ``segments``
    (entries of every segment directory), whether they differ from the stored ones (``changed``),
    and the keys of ``runs/`` and ``segments/`` they were checked against."""

    table: pa.Table
    changed: bool
    runs_key: str
    segments: list = field(default_factory=list)
    segments_key: str = "-"


def reconcile(root: Path, *, force_listing: bool = False) -> Reconciled:
    """The stored index brought up to date with ``runs/`` and ``segments/`` (new or renamed-in
    directories read from disk, vanished ones dropped). Lists them only if their mtime moved, a
    journal is pending, the index is missing, or ``force_listing`` (writers, under the lock)."""
    runs_dir = root / "runs"
    runs_key = _runs_key(runs_dir)
    segments_key = _runs_key(root / SEGMENTS_DIR)
    stored = read_index(root)
    journaled = journaled_runs(root / "_staging")
    if (stored is not None and not force_listing and not journaled and stored[1].get("runs_key") == runs_key
            and stored[1].get("segments_key", "-") == segments_key):
        return Reconciled(stored[0], False, runs_key, stored[1]["segments"], segments_key)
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
    old_segments = {e["segment"]: e for e in (stored[1]["segments"] if stored is not None else [])}
    try:
        seg_listing = {e.name[len(SEGMENT_PREFIX):]: e.inode() for e in os.scandir(root / SEGMENTS_DIR)
                       if e.name.startswith(SEGMENT_PREFIX) and e.is_dir(follow_symlinks=False)}
    except (FileNotFoundError, NotADirectoryError):
        seg_listing = {}
    segments, seg_changed = [], len(old_segments) != len(seg_listing)
    for sid in sorted(seg_listing):
        old = old_segments.get(sid)
        if old is not None and old.get("inode") == seg_listing[sid]:
            segments.append(old)
            continue
        entry = scan_segment(root / SEGMENTS_DIR / f"{SEGMENT_PREFIX}{sid}")
        seg_changed = True
        if entry is not None:
            segments.append(entry)
    changed = (stored is None or len(keep) != table.num_rows or bool(fresh) or stored[1].get("runs_key") != runs_key
               or seg_changed or stored[1].get("segments_key", "-") != segments_key)
    return Reconciled(out, changed, runs_key, segments, segments_key)


@dataclass
class Snapshot:
    """The committed runs as verified now: ``healthy`` index rows, ``damaged`` run -> the problem,
    ``segments`` the healthy segments' entries (compacted runs' rows; see :mod:`.compact`)."""

    index: pa.Table
    healthy: pa.Table
    damaged: dict[str, str] = field(default_factory=dict)
    segments: list = field(default_factory=list)

    def __post_init__(self):
        seg = self.healthy.column("segment")
        self.classic = self.healthy.filter(pc.is_null(seg)) if seg.null_count != len(seg) else self.healthy
        live: dict[str, set] = {}
        if seg.null_count != len(seg):
            for rid, sid in zip(self.healthy.column("run_id").to_pylist(), seg.to_pylist()):
                if sid is not None:
                    live.setdefault(sid, set()).add(rid)
        self.segments = [e for e in self.segments if e["segment"] in live]
        #: rows of a healthy segment that belong to no healthy run pointing at it (replaced, quarantined)
        self.excluded = {e["segment"]: sorted(set(e["members"]) - live[e["segment"]]) for e in self.segments}

    def files(self, runs_dir: Path, table: str) -> list[Path]:
        """Files of ``table`` over the healthy runs that hold their own files, run by run, in part order."""
        return [Path(f) for f in self.file_names(runs_dir, table)]

    def file_names(self, runs_dir: Path, table: str) -> list[str]:
        """:meth:`files` as absolute path strings (no Path object per file)."""
        base = f"{os.path.abspath(runs_dir)}{os.sep}{_PREFIX}"
        out = []
        for rid, files in zip(self.classic.column("run_id").to_pylist(), _files_of(self.classic, table)):
            out += [f"{base}{rid}{os.sep}{table}{os.sep}{n}" for n in files]
        return out

    def segment_files(self, root: Path, table: str) -> list[tuple[str, str, list[str]]]:
        """(segment, absolute path, run ids whose rows must be left out) of every file of ``table``
        in the healthy segments."""
        base = f"{os.path.abspath(root)}{os.sep}{SEGMENTS_DIR}{os.sep}{SEGMENT_PREFIX}"
        return [(e["segment"], f"{base}{e['segment']}{os.sep}{table}{os.sep}{f['name']}", self.excluded[e["segment"]])
                for e in self.segments for f in e["files"] if f["table"] == table]

    def tables(self) -> set[str]:
        out = {f["table"] for e in self.segments for f in e["files"]}
        flat = pc.list_flatten(self.classic.column("files"))
        if len(flat):
            out |= set(pc.unique(flat.combine_chunks().field("table")).to_pylist())
        return out

    def columns(self, table: str) -> list[set[str]]:
        """The distinct column sets of the files of ``table`` (healthy runs; a segment's run_id column left out)."""
        out = []
        flat = pc.list_flatten(self.classic.column("files")).combine_chunks()
        if len(flat):
            mask = pc.equal(flat.field("table"), table)
            out = [set(c.split(",")) if c else set() for c in pc.unique(pc.filter(flat.field("columns"), mask)).to_pylist()]
        for e in self.segments:
            for f in e["files"]:
                if f["table"] == table:
                    cols = set(f["columns"].split(",")) - {"run_id"} if f["columns"] else set()
                    if cols not in out:
                        out.append(cols)
        return out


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


def verify_segment(seg_dir: Path, entry: dict) -> tuple[str | None, bool]:
    """(the problem of one indexed segment, whether it is consistent but its stats moved: to re-index).
    One ``stat`` per manifest, table directory and file; footers and listings only where one differs."""
    if entry.get("problem"):
        return entry["problem"], False
    stale = False
    checks = [(seg_dir / _MANIFEST, entry["manifest_size"], entry["manifest_mtime_ns"], "manifest")]
    checks += [(seg_dir / d["table"], None, d["mtime_ns"], d["table"]) for d in entry["table_dirs"]]
    checks += [(seg_dir / f["table"] / f["name"], f["size"], f["mtime_ns"], f["rows"]) for f in entry["files"]]
    for path, size, mtime, extra in checks:
        try:
            st = os.stat(path)
        except OSError:
            return f"{path}: missing (the segment's manifest lists it)", False
        if st.st_mtime_ns == mtime and (size is None or st.st_size == size):
            continue
        if extra == "manifest":
            fresh = scan_segment(seg_dir)
            if fresh is None or fresh["members"] != entry["members"] or fresh["tables"] != entry["tables"]:
                return f"{path}: the segment's manifest changed since it was written", False
        elif size is None:
            want = {f["name"] for f in entry["files"] if f["table"] == extra}
            try:
                have = set(os.listdir(path))
            except OSError as exc:
                return f"{path}: {_one_line(exc)}", False
            if have - want:
                return f"{path / sorted(have - want)[0]}: a file the segment's manifest does not list", False
            if want - have:
                return f"{path / sorted(want - have)[0]}: missing (the segment's manifest lists it)", False
        else:
            try:
                rows = pq.read_metadata(path).num_rows
            except (pa.ArrowException, OSError) as exc:
                return f"{path}: {_one_line(exc)}", False
            if rows != extra:
                return f"{path}: {rows} rows, the segment committed {extra}", False
        stale = True
    return None, stale


def verify(runs_dir: Path, index: pa.Table, segments: list | None = None,
           stale: list | None = None) -> dict[str, str]:
    """Run id -> problem for every indexed run whose files differ from the index (one stat per file,
    manifest and table directory of each run holding its own files, and of each segment; footers
    and listings only where a stat differs). A compacted run is damaged when its segment is.
    ``stale`` (a list) receives the run ids and ``segment=<id>`` names whose files changed on disk
    but still match (a file rewritten in place with the same rows): their index entries are to be
    read again."""
    n = index.num_rows
    damaged: dict[str, str] = {}
    if n == 0:
        return damaged
    run_ids = index.column("run_id").to_pylist()
    for rid, problem in zip(run_ids, index.column("problem").to_pylist()):
        if problem is not None:
            damaged[rid] = problem
    seg_col = index.column("segment")
    if seg_col.null_count != n:
        by_id = {e["segment"]: e for e in (segments or [])}
        root = runs_dir.parent
        seg_problem: dict[str, str | None] = {}
        for sid, e in by_id.items():
            problem, moved = verify_segment(root / SEGMENTS_DIR / f"{SEGMENT_PREFIX}{sid}", e)
            seg_problem[sid] = problem
            if moved and stale is not None:
                stale.append(f"{SEGMENT_PREFIX}{sid}")
        members = {sid: set(e["members"]) for sid, e in by_id.items()}
        for rid, sid in zip(run_ids, seg_col.to_pylist()):
            if sid is None or rid in damaged:
                continue
            if sid not in by_id:
                damaged[rid] = f"{runs_dir / (_PREFIX + rid)}: its rows are in segment {sid}, which is not in {root / SEGMENTS_DIR}"
            elif rid not in members[sid]:
                damaged[rid] = f"{runs_dir / (_PREFIX + rid)}: segment {sid} does not hold its rows"
            elif seg_problem[sid] is not None:
                damaged[rid] = f"{seg_problem[sid]} (segment {sid} holds the rows of this run)"
        sub = index.filter(pc.is_null(seg_col))
    else:
        sub = index
    n = sub.num_rows
    if n == 0:
        return damaged
    sub_ids = sub.column("run_id").to_pylist()
    bases = [f"{runs_dir}{os.sep}{_PREFIX}{rid}{os.sep}" for rid in sub_ids]
    checks: list[tuple] = []  # (run index, path, expected size or None for a dir, expected mtime, extra)
    msize = sub.column("manifest_size").to_pylist()
    mmtime = sub.column("manifest_mtime_ns").to_pylist()
    for i in range(n):
        checks.append((i, bases[i] + _MANIFEST, msize[i], mmtime[i], "manifest"))
    dirs = sub.column("table_dirs").combine_chunks()
    d_off = dirs.offsets.to_pylist()
    d_table = dirs.values.field("table").to_pylist()
    d_mtime = dirs.values.field("mtime_ns").to_pylist()
    files = sub.column("files").combine_chunks()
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
    moved = set()
    for (i, path, size_, _, extra), s in differing:
        rid = sub_ids[i]
        if rid in damaged:
            continue
        problem = _explain(path, size_, extra, s, sub, i, f_off, f_table, f_name)
        if problem is not None:
            damaged[rid] = problem
        else:
            moved.add(rid)
    if stale is not None:
        stale += sorted(moved - set(damaged))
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
