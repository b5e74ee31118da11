"""An inspection set: files → checked measurements, parts and reducer geometry (pure, no lake).

``load_inspection(paths, design, modification)`` reads every file (CSV, AQDEF .dfq, .dfd + .dfx),
collects every problem of every file, and raises one :class:`IngestError` listing them all, or
returns an :class:`Inspection` whose reducers are ready for the engine.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import polars as pl

from engine.geometry import Design, Modification
from engine.userfiles import MAX_CSV_BYTES, UserFileError, read_user_bytes

from .aqdef_map import read_aqdef_file
from .assemble import Reducers, assemble
from .csv_reader import read_csv
from .features import OUTPUT_INDEXES, Layout, Measurement, feature, nominal
from .parts import PartSet, build_parts
from .budget import memory_problem
from .problems import IngestError, Loc, Problem, Problems
from .source import AssemblyRow, ParsedFile, utf16_problem
from .traces import TraceSet, is_trace_file, read_trace_set

#: a value further than this from its nominal is reported (wrong unit, numbering or frame)
DEFAULT_MAX_DEVIATION_MM = 0.2
CSV_SUFFIXES = (".csv",)
AQDEF_SUFFIXES = (".dfq", ".dfd")


@dataclass(frozen=True)
class Source:
    """One input: a CSV or .dfq file, or a .dfd with its .dfx."""

    paths: tuple[Path, ...]
    format: str  # csv | aqdef


def _suffix(p: Path) -> str:
    return p.suffix.lower()


def _dfx_of(dfd: Path) -> Path | None:
    for candidate in (dfd.with_suffix(".dfx"), dfd.with_suffix(".DFX")):
        if candidate.is_file():
            return candidate
    return None


def discover(paths: list[str | Path], problems: Problems) -> list[Source]:
    """The inputs named by ``paths`` (files, or directories read non-recursively), deduplicated.

    In a directory, files other than .csv, .dfq, .dfd and .dfx (a README, a script) are skipped.
    """
    out: list[Source] = []
    seen: set = set()

    def add(p: Path, explicit: bool) -> None:
        s = _suffix(p)
        if s in CSV_SUFFIXES:
            src = Source((p,), "csv")
        elif s == ".dfq":
            src = Source((p,), "aqdef")
        elif s == ".dfd":
            dfx = _dfx_of(p)
            if dfx is None:
                problems.add(Loc(str(p)), f"AQDEF header file without its values file {p.with_suffix('.dfx').name}")
                return
            src = Source((p, dfx), "aqdef")
        elif s == ".dfx":
            if explicit or not any(p.with_suffix(x).is_file() for x in (".dfd", ".DFD")):
                problems.add(Loc(str(p)), f"AQDEF values file without its header: give {p.with_suffix('.dfd').name}")
            return
        else:
            if explicit:
                problems.add(Loc(str(p)), "not an inspection file: expected .csv, .dfq, or .dfd (+ .dfx)")
            return
        key = tuple(q.resolve() for q in src.paths)
        if key not in seen:
            seen.add(key)
            out.append(src)

    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            before = len(out)
            for child in sorted(p.iterdir()):
                if child.is_file() and not child.name.startswith("."):
                    add(child, explicit=False)
            if len(out) == before:
                problems.add(Loc(str(p)), "directory holds no inspection files (.csv, .dfq, .dfd + .dfx)")
        elif p.is_file():
            add(p, explicit=True)
        else:  # a FIFO, device, socket or link loop is not "not found" (issue 23 leftover)
            problems.add(Loc(str(p)), _unreadable(p))
    return out


def _unreadable(p: Path) -> str:
    """Why ``p``, neither a directory nor a regular file, cannot be an inspection file."""
    try:
        read_user_bytes(p, "inspection file", 0)
    except UserFileError as exc:
        return exc.message
    return "not found"


def read_source(src: Source) -> ParsedFile:
    try:  # the one guarded reader of user files: regular files only, never blocking, at most MAX_CSV_BYTES
        blobs = [(str(p), read_user_bytes(p, "inspection file", MAX_CSV_BYTES)) for p in src.paths]
    except UserFileError as exc:
        out = ParsedFile(path=str(src.paths[0]), sha256="", format=src.format, incomplete=True)
        out.problems.add(Loc(exc.path), exc.message)
        return out
    digest = "+".join(hashlib.sha256(b).hexdigest() for _, b in blobs)
    for path, data in blobs:
        encoding = utf16_problem(data)
        if encoding:  # one problem, not what its bytes would look like as UTF-8 lines
            out = ParsedFile(path=blobs[0][0], sha256=digest, format=src.format, incomplete=True)
            out.problems.add(Loc(path), encoding)
            return out
    if src.format == "csv":
        return read_csv(blobs[0][0], blobs[0][1], digest)
    return read_aqdef_file(blobs, digest)


#: canonical values are compared to this many decimals of mm or deg (1 nm): a lot saved in inches
#: with enough digits is the same lot as in mm
IDENTITY_DECIMALS = 6


def content_sha256(measurements: list[Measurement], rows: list[AssemblyRow]) -> str:
    """Identity of a lot: what the readers make of its files, not how the files are written.

    Canonical values rounded to ``IDENTITY_DECIMALS`` (as integers), serials as trimmed, hole and
    tooth numbers as integers, and the assembly rows, all sorted: line endings, a byte-order mark,
    ``01`` for ``1``, spaces around cells, units, file names, row order and the split into files
    do not change it. Hashed in slices, so a large lot is never held as text.
    """
    scale = 10 ** IDENTITY_DECIMALS
    frame = pl.DataFrame({
        "part_kind": [m.part_kind for m in measurements],
        "part_serial": [m.part_serial for m in measurements],
        "feature": [m.feature for m in measurements],
        "feature_index": [m.feature_index or 0 for m in measurements],
        "value": [m.value for m in measurements],
        "unit": [m.unit for m in measurements],
        "measured_at": [m.measured_at for m in measurements],
    }, schema={"part_kind": pl.String, "part_serial": pl.String, "feature": pl.String, "feature_index": pl.Int64,
               "value": pl.Float64, "unit": pl.String, "measured_at": pl.Datetime("us", "UTC")})
    frame = frame.with_columns((pl.col("value") * scale).round(0).cast(pl.Int64),
                               pl.col("measured_at").dt.epoch("us").fill_null(-1)).sort(frame.columns)
    digest = hashlib.sha256()
    for chunk in frame.iter_slices(65_536):
        digest.update(chunk.write_csv(include_header=False).encode())
    del frame
    reducers = sorted(_row_identity(r) for r in rows)
    digest.update(json.dumps(reducers, separators=(",", ":")).encode())
    return digest.hexdigest()


def _row_identity(r: AssemblyRow) -> list:
    """An assembly row as plain values; a one-disk, ideal-output row as it always was."""
    key = [r.reducer_serial, r.ring_serial, r.disk_serial, r.crank_serial, list(r.pin_serials)]
    if r.is_assembly:
        phases = None if r.phases is None else [r.phases[0], [round(v * 10 ** 9) for v in r.phases[1] or ()]]
        key += [list(r.disk_serials), r.flange_serial or "", phases]
    return key


def input_sha256(content: str, design: Design, modification: Modification, layout: Layout = Layout()) -> str:
    """Identity of an ingest: the lot's :func:`content_sha256`, the design, the modification (and the
    ``[assembly]`` disks and output mechanism, for assemblies)."""
    ident = {
        "content_sha256": content,
        "design": {"nc": design.nc, "Rp": design.Rp, "Rrp": design.Rrp, "e": design.e},
        "modification": {"dRp": modification.dRp, "dRrp": modification.dRrp},
    }
    if layout.is_assembly:
        o = layout.output
        ident["assembly"] = {"disks": layout.disks,
                             "output": None if o is None else {"nw": o.nw, "Rw": o.Rw, "rw": o.rw, "rh": o.rh}}
    return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()


@dataclass(frozen=True)
class Inspection:
    design: Design
    modification: Modification
    files: tuple[ParsedFile, ...]
    measurements: tuple[Measurement, ...]
    parts: PartSet
    reducers: Reducers
    input_sha256: str
    ignored: tuple[str, ...] = field(default=())
    content_sha256: str = ""
    #: the measured disk profile traces of the lot (docs/measured-profiles.md), None without trace files
    traces: TraceSet | None = None
    #: ``[assembly]``: disks and output mechanism (a one-disk, ideal-output reducer by default)
    layout: Layout = field(default=Layout())
    #: what the user should know though nothing is wrong (a traced assembly disk turned from its datum)
    warnings: tuple[str, ...] = field(default=())

    @property
    def geometry(self):
        return self.reducers.geometry

    @property
    def serials(self) -> list[str]:
        return self.reducers.serials

    def part_counts(self) -> dict:
        out = {"rings": len(self.parts.rings), "pins": len(self.parts.pin_radius_mm),
               "disks": len(self.parts.disks),
               "cranks": len(self.parts.crank_eccentricity_mm) + len(self.parts.crank_eccentrics_mm)}
        if self.parts.flanges:
            out["flanges"] = len(self.parts.flanges)
        return out

    def unassembled(self) -> dict:
        """Measured parts that are in no reducer, by kind."""
        used = {("ring", r.ring_serial) for r in self.reducers.rows}
        used |= {("disk", s) for r in self.reducers.rows for s in r.disk_serials}
        used |= {("crank", r.crank_serial) for r in self.reducers.rows}
        used |= {("flange", r.flange_serial) for r in self.reducers.rows if r.flange_serial is not None}
        used |= {("pin", s) for r in self.reducers.rows for s in r.pin_serials}
        out: dict = {}
        for kind, serial in self.parts.seen:
            if (kind, serial) not in used:
                out.setdefault(kind, []).append(serial)
        return {k: sorted(v) for k, v in sorted(out.items())}

    def inspections_frame(self) -> pl.DataFrame:
        """The long ``inspections`` rows (lake file schema, no run_id), sorted by part and feature."""
        sha = {}
        for f in self.files:
            for path, digest in zip(f.path.split(" + "), f.sha256.split("+")):
                sha[path] = digest
        if self.traces is not None:  # disk values registered from a trace name the trace file
            sha.update(self.traces.sha256)
        ms, design, layout = self.measurements, self.design, self.layout
        schema = {"part_kind": pl.String, "part_serial": pl.String, "feature": pl.String, "feature_index": pl.Int32,
                  "value": pl.Float64, "unit": pl.String, "nominal": pl.Float64,
                  "measured_at_utc": pl.Datetime("us", "UTC"), "source_file": pl.String, "source_line": pl.Int64,
                  "source_sha256": pl.String}
        values = {  # one column at a time: a large lot never holds every column as Python lists at once
            "part_kind": lambda: [m.part_kind for m in ms],
            "part_serial": lambda: [m.part_serial for m in ms],
            "feature": lambda: [m.feature for m in ms],
            "feature_index": lambda: [m.feature_index for m in ms],
            "value": lambda: [m.value for m in ms],
            "unit": lambda: [m.unit for m in ms],
            "nominal": lambda: [nominal(design, m.feature, m.feature_index, layout) for m in ms],
            "measured_at_utc": lambda: [m.measured_at for m in ms],
            "source_file": lambda: [m.loc.file for m in ms],
            "source_line": lambda: [m.loc.line for m in ms],
            "source_sha256": lambda: [sha[m.loc.file] for m in ms],
        }
        frame = pl.DataFrame([pl.Series(name, values[name](), dtype=dtype) for name, dtype in schema.items()])
        order = ["part_kind", "part_serial", "feature", pl.col("feature_index").fill_null(0)]
        return frame.sort(order, maintain_order=True)

    def assemblies_frame(self) -> pl.DataFrame:
        """The ``assemblies`` rows: one per part of each reducer (pins with their hole number)."""
        rows = []
        for i, r in enumerate(self.reducers.rows):
            rows.append((r.reducer_serial, i, "ring", r.ring_serial, None))
            rows += [(r.reducer_serial, i, "pin", s, k) for k, s in enumerate(r.pin_serials, start=1)]
            if self.layout.is_assembly:  # disks with their number d = 1..N, and the output flange
                rows += [(r.reducer_serial, i, "disk", s, d) for d, s in enumerate(r.disk_serials, start=1)]
            else:
                rows.append((r.reducer_serial, i, "disk", r.disk_serial, None))
            rows.append((r.reducer_serial, i, "crank", r.crank_serial, None))
            if r.flange_serial is not None:
                rows.append((r.reducer_serial, i, "flange", r.flange_serial, None))
        return pl.DataFrame(rows, orient="row", schema={"serial": pl.String, "sample_index": pl.Int64,
                                                        "part_kind": pl.String, "part_serial": pl.String,
                                                        "position": pl.Int32})


def _output_without_mechanism(files: list[ParsedFile], layout: Layout, problems: Problems) -> None:
    """Output pin and disk hole files need ``[assembly]``'s nominal nw, Rw, rw, rh: one problem per file
    without them (and the file is not read further)."""
    if layout.output is not None:
        return
    for f in files:
        if any(m.feature_index is not None and feature(m.feature, True).index in OUTPUT_INDEXES for m in f.measurements):
            problems.add(Loc(f.path), "output flange pins or disk holes, but the config has no output-pin mechanism: "
                         "set [assembly] nw, Rw, rw, rh (docs/assemblies.md)")
            f.incomplete = True


#: a disk with one of these in a disks row keeps them for its parametric model; a traced disk without gets
#: them from its trace's registration (its hole measurements do not count)
PROFILE_FEATURES = ("profile_form_deviation", "cumulative_pitch_deviation")


def load_inspection(paths: list[str | Path], design: Design, modification: Modification,
                    max_deviation_mm: float = DEFAULT_MAX_DEVIATION_MM, require_assemblies: bool = True,
                    layout: Layout = Layout()) -> Inspection:
    """Read and check an inspection set; :class:`IngestError` lists every problem of every file.

    ``require_assemblies=False`` checks part files alone (no reducers, no geometry). ``layout``: the
    disks and output mechanism of ``[assembly]`` (docs/assemblies.md); by default one disk, ideal output.
    """
    problems = Problems()
    sources = discover(paths, problems)
    need = memory_problem([p for s in sources for p in s.paths], assembly=layout.is_assembly)
    if need:
        raise IngestError([Problem(Loc(", ".join(str(s.paths[0]) for s in sources)), need)])
    trace_paths = [s.paths[0] for s in sources if s.format == "csv" and is_trace_file(s.paths[0])]
    sources = [s for s in sources if not (s.format == "csv" and s.paths[0] in trace_paths)]
    files = [read_source(s) for s in sources]
    for f in files:
        problems.extend(f.problems)
    _output_without_mechanism(files, layout, problems)
    measurements = [m for f in files if not f.incomplete for m in f.measurements]
    seen = {}
    for f in files:
        for kind, serial, loc in f.serials:
            seen.setdefault((kind, serial), loc)
    profiled = {m.part_serial for m in measurements if m.part_kind == "disk" and m.feature in PROFILE_FEATURES}
    traces = read_trace_set(trace_paths, design, modification, problems, profiled, max_deviation_mm)
    if traces is not None:
        measurements += traces.measurements
        for serial, loc in traces.locs.items():
            seen.setdefault(("disk", serial), loc)
    skip = {(kind, serial) for f in files if f.incomplete for kind, serial, _ in f.serials}
    skip |= {key for f in files for key in f.flawed}
    parts = build_parts(measurements, design, max_deviation_mm, problems, seen, skip, layout)
    rows = [row for f in files for row in f.assemblies]
    assembly_files = [f for f in files if f.table == "assemblies"]
    if files and not assembly_files and require_assemblies:
        problems.add(Loc(", ".join(map(str, paths))),
                     "no assembly table among these files: add a CSV with reducer_serial, ring_serial, disk_serial, "
                     "crank_serial, pin_serials saying which parts make each reducer")
    # a file that could not be read names its own problem; its parts would only be "in no file"
    check_references = all(f.table is not None and not f.incomplete for f in files)
    reducers = assemble(rows, parts, design, modification, problems, check_references, layout, max_deviation_mm)
    if assembly_files and not rows and not any(f.problems for f in assembly_files):
        problems.add(Loc(assembly_files[0].path), "the assembly table lists no reducer")
    if not files and not problems:
        problems.add(Loc("(no input)"), "no inspection files given")
    if problems:
        raise IngestError(problems)
    content = content_sha256(measurements, rows)
    if traces is not None:
        content = hashlib.sha256(f"{content}+traces:{traces.content_sha256()}".encode()).hexdigest()
    warnings = ()
    if traces is not None and layout.is_assembly:
        from .traces import rotation_warnings

        warnings = tuple(rotation_warnings(traces, design, {s for r in rows for s in r.disk_serials}))
    return Inspection(design, modification, tuple(files), tuple(measurements), parts, reducers,
                      input_sha256(content, design, modification, layout), tuple(i for f in files for i in f.ignored),
                      content, traces, layout, warnings)
