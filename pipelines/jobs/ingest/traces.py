"""Reader of disk profile traces: ``disk_serial, tooth, x_<len>, y_<len>`` (docs/inspection-format.md).

One row per measured point, in the disk frame (DESIGN.md §8); a tooth's rows are its points in order
along the profile (increasing φ). Every problem is collected with its file, line and field; a set
with any problem is refused whole (:class:`IngestError`), so nothing is written.
"""
from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path

import polars as pl

from engine.geometry import Design, Modification
from engine.measured_profile import MAX_DEVIATION_MM, MeasuredProfile, ProfileError, measured_profile
from engine.userfiles import UserFileError, read_user_bytes

from .csv_reader import _cells, _lines, _rows, _serial
from .problems import IngestError, Loc, Problems
from .source import INTEGER, number_problem, parse_number, utf16_problem
from .units import check_unit, normalise_unit, to_canonical

TRACE_COLUMNS = ("disk_serial", "tooth")
_POINT_FIELD = re.compile(r"^profile\.teeth\[(\d+)\](?:\[(\d+)\])?$")


def is_trace_header(columns) -> bool:
    """True for the header of a trace file: disk_serial, tooth and x_/y_ value columns."""
    cols = [c.lower() for c in columns]
    return "disk_serial" in cols and "tooth" in cols and any(c.startswith("x_") for c in cols)


@dataclass
class Traces:
    """Points read from trace files: serial -> tooth (1-based) -> [(x_mm, y_mm)], and their locations."""

    points: dict = field(default_factory=dict)
    locs: dict = field(default_factory=dict)  # (serial, tooth) -> [Loc of each point]
    first_loc: dict = field(default_factory=dict)  # serial -> Loc of its first row


def read_trace_csv(path: str, data: bytes, traces: Traces, problems: Problems) -> None:
    """Add the points of one trace CSV file to ``traces``; problems are collected, never raised."""
    encoding = utf16_problem(data)
    if encoding:  # one problem, not what its bytes would look like as UTF-8 lines
        problems.add(Loc(path), encoding)
        return
    lines = _lines(path, data, problems)
    first = next(lines, None)
    if first is None:
        problems.add(Loc(path), "empty: no header line")
        return
    header_line, header_text = first
    written = _cells(path, header_line, header_text, problems) or []
    columns = [c.lower() for c in written]
    units = {}
    for j, c in enumerate(columns):
        if c in TRACE_COLUMNS:
            continue
        axis, _, unit_text = c.partition("_")
        if axis not in ("x", "y"):
            problems.add(Loc(path, header_line, written[j]),
                         f"unknown column {written[j]!r} (a trace file has: disk_serial, tooth, x_<unit>, y_<unit>)")
            continue
        if axis in units:
            problems.add(Loc(path, header_line, written[j]), "duplicated column")
            continue
        unit = normalise_unit(unit_text) if unit_text else ""
        msg = check_unit(unit, "length") if unit else f"column {written[j]!r} states no unit: name it {axis}_mm"
        if msg:
            problems.add(Loc(path, header_line, written[j]), msg)
            units[axis] = None
        else:
            units[axis] = unit
    missing = [c for c in (*TRACE_COLUMNS, "x", "y") if c not in columns and c not in units]
    if missing:
        problems.add(Loc(path, header_line), "missing column" + ("s " if len(missing) > 1 else " ") + ", ".join(
            f"{c}_<unit>" if c in ("x", "y") else c for c in missing))
        return
    if None in units.values():
        return
    pos = {c: j for j, c in enumerate(columns)}
    xj = next(j for j, c in enumerate(columns) if c.startswith("x_"))
    yj = next(j for j, c in enumerate(columns) if c.startswith("y_"))
    rows = 0
    for number, cells in _rows(path, lines, header_line, columns, problems):
        rows += 1
        serial = _serial(path, number, cells, written, pos["disk_serial"], problems)
        if serial is None:
            continue
        raw_tooth = cells[pos["tooth"]]
        if not INTEGER.fullmatch(raw_tooth):
            problems.add(Loc(path, number, written[pos["tooth"]]), f"must be a tooth number (integer from 1), got {raw_tooth!r}")
            continue
        xy = []
        for j, axis in ((xj, "x"), (yj, "y")):
            value = parse_number(cells[j])
            if value is None:
                problems.add(Loc(path, number, written[j]), number_problem(cells[j]))
            else:
                xy.append(to_canonical(value, units[axis], "length"))
        if len(xy) < 2:
            continue
        tooth = int(raw_tooth)
        traces.first_loc.setdefault(serial, Loc(path, number))
        traces.points.setdefault(serial, {}).setdefault(tooth, []).append(tuple(xy))
        traces.locs.setdefault((serial, tooth), []).append(Loc(path, number, written[xj]))
    if rows == 0:
        problems.add(Loc(path, header_line), "a header and no points: nothing to read")


def check_traces(traces: Traces, design: Design, modification: Modification | None, problems: Problems,
                 max_deviation_mm: float = MAX_DEVIATION_MM) -> dict[str, MeasuredProfile]:
    """Each disk's teeth 1..nc complete and each tooth's points valid (engine.measured_profile):
    the measured profile of every disk without problems; problems name the point's file and line."""
    nc = design.nc
    profiles = {}
    for serial, teeth in traces.points.items():
        extra = sorted(k for k in teeth if not 1 <= k <= nc)
        missing = [k for k in range(1, nc + 1) if k not in teeth]
        if extra:
            problems.add(traces.locs[(serial, extra[0])][0], f"disk {serial}: tooth {extra[0]}, the design has nc = {nc} teeth")
        if missing:
            problems.add(traces.first_loc[serial], f"disk {serial}: tooth {missing[0]} has no points"
                         + (f" (missing: {', '.join(map(str, missing))})" if len(missing) > 1 else ""))
        if extra or missing:
            continue
        try:
            profiles[serial] = measured_profile([teeth[k] for k in range(1, nc + 1)], design, modification,
                                                max_deviation_mm)
        except ProfileError as exc:
            m = _POINT_FIELD.match(exc.field)
            tooth = int(m.group(1)) if m else 1
            locs = traces.locs[(serial, tooth)]
            loc = locs[int(m.group(2)) - 1] if m and m.group(2) else Loc(locs[0].file, locs[0].line)
            problems.add(loc, f"disk {serial}, tooth {tooth}: {exc.message}")
    return profiles


def load_traces(paths, design: Design, modification: Modification | None = None,
                max_deviation_mm: float = MAX_DEVIATION_MM) -> tuple[pl.DataFrame, dict[str, MeasuredProfile]]:
    """Read and check trace files; the long table of their points and each disk's measured profile.

    Raises :class:`IngestError` listing every problem (nothing is returned, so nothing is written).
    """
    problems = Problems()
    traces = Traces()
    for p in paths:
        p = Path(p)
        try:
            data = read_user_bytes(p, "trace CSV file")
        except UserFileError as exc:
            problems.add(Loc(str(p)), exc.message)
            continue
        read_trace_csv(str(p), data, traces, problems)
    profiles = check_traces(traces, design, modification, problems, max_deviation_mm) if not problems else {}
    if problems:
        raise IngestError(list(problems))
    return traces_frame(traces), profiles


def traces_frame(traces: Traces) -> pl.DataFrame:
    """The lake's ``disk_traces`` rows: one per point (disk_serial, tooth 1-based, point 1-based, x_mm, y_mm)."""
    rows = {"disk_serial": [], "tooth": [], "point": [], "x_mm": [], "y_mm": []}
    for serial in sorted(traces.points):
        for tooth in sorted(traces.points[serial]):
            for i, (x, y) in enumerate(traces.points[serial][tooth], start=1):
                rows["disk_serial"].append(serial)
                rows["tooth"].append(tooth)
                rows["point"].append(i)
                rows["x_mm"].append(x)
                rows["y_mm"].append(y)
    return pl.DataFrame(rows, schema={"disk_serial": pl.String, "tooth": pl.Int32, "point": pl.Int32,
                                      "x_mm": pl.Float64, "y_mm": pl.Float64})


def write_trace_csv(path, teeth_by_serial: dict, unit: str = "mm") -> Path:
    """Write traces (serial -> nc arrays of points, mm) in the trace CSV layout (``unit``: mm or um)."""
    scale = {"mm": 1.0, "um": 1e3}[unit]
    path = Path(path)
    with path.open("w") as f:
        f.write(f"disk_serial,tooth,x_{unit},y_{unit}\n")
        for serial, teeth in teeth_by_serial.items():
            for k, pts in enumerate(teeth, start=1):
                for x, y in pts:
                    f.write(f"{serial},{k},{x * scale:.6f},{y * scale:.6f}\n")
    return path


def is_trace_file(path: Path) -> bool:
    """True for a CSV file whose header (first line that is not blank or a comment) is a trace header."""
    try:
        with Path(path).open("r", encoding="utf-8-sig", errors="replace") as f:
            for line in f:
                if line.strip() and not line.lstrip().startswith("#"):
                    return is_trace_header([c.strip() for c in line.split(",")])
    except OSError:
        return False
    return False


@dataclass(frozen=True)
class TraceSet:
    """The checked traces of an ingest: the long table, each disk's profile and the disk measurements
    its registration gives (D_A and per-tooth pitch) for disks without a disks row."""

    frame: pl.DataFrame
    profiles: dict
    measurements: list
    locs: dict  # serial -> Loc of its first row
    sha256: dict  # file path -> sha256 of its bytes
    #: serial -> the disk rotation its registration fits (rad; tooth 1 against the nominal datum)
    rotations_rad: dict = field(default_factory=dict)

    def content_sha256(self) -> str:
        """Identity of the traces: serials, teeth, points and coordinates to 1 nm, sorted."""
        f = self.frame.with_columns((pl.col("x_mm", "y_mm") * 1e6).round(0).cast(pl.Int64)).sort(
            ["disk_serial", "tooth", "point"])
        return hashlib.sha256(f.write_csv(include_header=False).encode()).hexdigest()


def read_trace_set(paths, design: Design, modification: Modification | None, problems: Problems,
                   measured_disks: set, max_deviation_mm: float = MAX_DEVIATION_MM) -> TraceSet | None:
    """Read and check ``paths`` (problems added to ``problems``); None when no trace file is given.

    A traced disk listed in ``measured_disks`` (it has a disks row) keeps that row's D_A and pitch
    for the parametric model; any other gets them from the registration of its trace.
    """
    from engine.registration import register

    from .features import Measurement

    if not paths:
        return None
    traces = Traces()
    local = Problems()
    sha = {}
    for p in paths:
        try:
            data = read_user_bytes(p, "trace CSV file")
        except UserFileError as exc:
            local.add(Loc(str(p)), exc.message)
            continue
        sha[str(p)] = hashlib.sha256(data).hexdigest()
        read_trace_csv(str(p), data, traces, local)
    profiles = check_traces(traces, design, modification, local, max_deviation_mm) if not local else {}
    problems.extend(local)
    measurements = []
    rotations = {}
    for serial in sorted(profiles):
        teeth = [traces.points[serial][k] for k in range(1, design.nc + 1)]
        fit = register(teeth, design, modification)
        rotations[serial] = float(fit.rotation_rad)
        if serial in measured_disks:
            continue
        loc = traces.first_loc[serial]
        measurements.append(Measurement("disk", serial, "profile_form_deviation", None, fit.D_A_mm, "mm", loc))
        measurements += [Measurement("disk", serial, "cumulative_pitch_deviation", k, float(v), "mm", loc)
                         for k, v in enumerate(fit.pitch_deviation_mm, start=1)]
    return TraceSet(traces_frame(traces), profiles, measurements, dict(traces.first_loc), sha, rotations)


#: an assembly's trace turned more than this arc at Rp (µm) from the nominal datum is said (issue 23.7)
ROTATION_WARNING_UM = 2.0


def rotation_warnings(traces: TraceSet, design: Design, serials_in_assemblies: set | None = None) -> list[str]:
    """One line per traced disk of an assembly whose trace's fitted rotation, as an arc at Rp, exceeds
    :data:`ROTATION_WARNING_UM`: an assembly keeps its traces' frame (the holes fix each disk's angle),
    so a datum error of the measuring frame enters its KE and backlash (0.001 rad, 30 µm at Rp 30,
    turns a passing reducer into an interfering one). A single disk with the ideal output is evaluated
    in the registered frame and needs no such word."""
    out = []
    for serial, rho in sorted(traces.rotations_rad.items()):
        arc_um = abs(rho) * design.Rp * 1e3
        if arc_um > ROTATION_WARNING_UM and (serials_in_assemblies is None or serial in serials_in_assemblies):
            out.append(f"disk {serial}: its trace is turned {rho:+.2e} rad ({arc_um:.1f} µm at Rp) from the nominal "
                       "datum (tooth 1); an assembly keeps its traces' frame, so a datum error of the measuring "
                       "frame enters its KE and backlash: check the trace's tooth-1 reference")
    return out
