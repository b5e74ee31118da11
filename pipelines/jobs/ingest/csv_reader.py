"""Reader of the inspection CSV layout (docs/inspection-format.md).

One file holds one table; the table is told by its serial column (``reducer_serial`` → the
assembly table, else ``ring_serial``, ``pin_serial``, ``disk_serial`` (+ ``tooth`` → per-tooth
pitch, + ``hole`` → output-pin holes), ``crank_serial`` (+ ``eccentric`` → per eccentric),
``flange_serial`` + ``pin`` → output flange pins). Value columns are ``<quantity>_<unit>``; ``#`` lines are comments.
Every bad cell is added to the file's problems with its physical line and column; reading goes on.
"""
from __future__ import annotations

import csv
import itertools
from dataclasses import dataclass
from typing import Iterator

from .features import Measurement, feature
from .problems import Loc
from .assembly_table import read_assemblies
from .source import INTEGER, ParsedFile, iter_physical_lines, number_problem, parse_number, parse_timestamp, serial_problem
from .units import CANONICAL, check_unit, normalise_unit, to_canonical, unit_names


@dataclass(frozen=True)
class TableSpec:
    """A part table: serial column, optional index column, alternative sets of value columns."""

    name: str
    part_kind: str
    serial: str
    index: str | None
    forms: tuple[dict, ...]  # each: quantity -> feature name; exactly one form per file
    optional: tuple[str, ...] = ()  # quantities whose cells may be empty
    common: tuple[str, ...] = ()  # quantities of every form (not what tells the forms apart)

    @property
    def quantities(self) -> dict:
        out = {}
        for form in self.forms:
            out.update(form)
        return out


PART_TABLES = {
    t.name: t
    for t in (
        TableSpec("rings", "ring", "ring_serial", "hole",
                  ({"x": "hole_x", "y": "hole_y"},
                   {"radial_deviation": "hole_radial_deviation", "angular_deviation": "hole_angular_deviation"})),
        TableSpec("pins", "pin", "pin_serial", None, ({"diameter": "pin_diameter"},)),
        TableSpec("disks", "disk", "disk_serial", None,
                  ({"profile_form_deviation": "profile_form_deviation",
                    "cumulative_pitch_deviation": "cumulative_pitch_deviation"},),
                  optional=("cumulative_pitch_deviation",)),
        TableSpec("disk_teeth", "disk", "disk_serial", "tooth",
                  ({"cumulative_pitch_deviation": "cumulative_pitch_deviation"},)),
        TableSpec("cranks", "crank", "crank_serial", None,
                  ({"eccentricity": "eccentricity"}, {"eccentricity_deviation": "eccentricity_deviation"})),
        TableSpec("crank_eccentrics", "crank", "crank_serial", "eccentric",
                  ({"eccentricity": "eccentricity"}, {"eccentricity_deviation": "eccentricity_deviation"})),
        TableSpec("flange_pins", "flange", "flange_serial", "pin",
                  ({"x": "output_pin_x", "y": "output_pin_y", "diameter": "output_pin_diameter"},
                   {"radial_deviation": "output_pin_radial_deviation",
                    "tangential_deviation": "output_pin_tangential_deviation", "diameter": "output_pin_diameter"}),
                  common=("diameter",)),
        TableSpec("disk_holes", "disk", "disk_serial", "hole",
                  ({"x": "disk_hole_x", "y": "disk_hole_y", "diameter": "disk_hole_diameter"},
                   {"radial_deviation": "disk_hole_radial_deviation",
                    "tangential_deviation": "disk_hole_tangential_deviation", "diameter": "disk_hole_diameter"}),
                  common=("diameter",)),
    )
}
TEXT_COLUMNS = ("measured_at", "note")
TABLE_NAMES = ("assemblies",) + tuple(PART_TABLES)


def _lines(path: str, data: bytes, problems) -> Iterator[tuple[int, str]]:
    """(line number, text) of the non-comment, non-blank lines, one at a time."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        problems.add(Loc(path, line), f"not UTF-8 text (byte {exc.start}): save the file as UTF-8")
        text = data.decode("utf-8-sig", errors="replace")
    for number, line in enumerate(iter_physical_lines(text), start=1):
        if line.strip() and not line.lstrip().startswith("#"):
            yield number, line


def _rows(path: str, lines, header_line: int, columns: list, problems):
    """(line number, cells) of each data line that splits into as many fields as the header."""
    for number, text in lines:
        cells = _cells(path, number, text, problems)
        if cells is None:
            continue
        if len(cells) != len(columns):
            problems.add(Loc(path, number), f"has {len(cells)} fields, the header (line {header_line}) has {len(columns)}")
            continue
        yield number, cells


def _serial(path: str, number: int, cells: list, written: list, j: int, problems) -> str | None:
    """The serial in field ``j``, or None (reported) when it is not a valid serial."""
    msg = serial_problem(cells[j])
    if msg:
        problems.add(Loc(path, number, written[j]), msg)
        return None
    return cells[j]


def _cells(path: str, number: int, line: str, problems) -> list[str] | None:
    try:
        rows = list(csv.reader([line], strict=True))
    except csv.Error as exc:
        problems.add(Loc(path, number), f"not a valid CSV line ({exc}); quoted fields may not span lines")
        return None
    return [c.strip() for c in rows[0]] if rows else []


def table_of(columns: list[str]) -> str | None:
    """The table a header belongs to, from its serial column (None: not an inspection table)."""
    cols = set(columns)
    if "reducer_serial" in cols:
        return "assemblies"
    for name, spec in PART_TABLES.items():  # an index column (hole, tooth, ...) tells the per-index tables
        if spec.index is not None and spec.serial in cols and spec.index in cols:
            return name
    for name, spec in PART_TABLES.items():
        if spec.index is None and spec.serial in cols:
            return name
    return None


def _split_quantity(column: str, spec: TableSpec) -> tuple[str, str] | None:
    """('diameter', 'mm') for 'diameter_mm'; the longest matching quantity wins."""
    for q in sorted(spec.quantities, key=len, reverse=True):
        if column == q:
            return q, ""
        if column.startswith(q + "_"):
            return q, column[len(q) + 1:]
    return None


def read_csv(path: str, data: bytes, sha256: str = "") -> ParsedFile:
    """Parse one inspection CSV file; problems are collected in the result, never raised."""
    out = ParsedFile(path=path, sha256=sha256, format="csv")
    p = out.problems
    lines = _lines(path, data, p)
    first = next(lines, None)
    if first is None:
        p.add(Loc(path), "empty: no header line")
        out.incomplete = True
        return out
    header_line, header_text = first
    written = _cells(path, header_line, header_text, p) or []
    columns = [c.lower() for c in written]
    if len(columns) == 1 and ";" in header_text:
        p.add(Loc(path, header_line), "columns are separated by ';': use commas")
    out.table = table_of(columns)
    if out.table is None:
        p.add(Loc(path, header_line),
              "cannot tell which table this is: the header needs one of the columns reducer_serial (assemblies), "
              "ring_serial + hole (rings), pin_serial (pins), disk_serial (disks), disk_serial + tooth "
              "(per-tooth pitch), crank_serial (cranks), crank_serial + eccentric (crank eccentrics), flange_serial + pin "
              "(output flange pins), disk_serial + hole (disk holes)")
        out.incomplete = True
        return out
    seen = {}
    for j, c in enumerate(columns):
        if c in seen:
            p.add(Loc(path, header_line, written[j]), f"duplicated column (also column {seen[c] + 1})")
        else:
            seen[c] = j
    second = next(lines, None)
    if second is None:
        p.add(Loc(path, header_line), f"has a header ({out.table} table) and no rows: add one row per "
              + ("reducer" if out.table == "assemblies" else "measured part") + ", or leave the file out")
        out.incomplete = True
        return out
    lines = itertools.chain([second], lines)
    if out.table == "assemblies":
        read_assemblies(out, lines, header_line, columns, written, _cells)
    else:
        _read_parts(out, PART_TABLES[out.table], lines, header_line, columns, written)
    return out


def _header_problem(out: ParsedFile, line: int, column: str, message: str) -> None:
    out.problems.add(Loc(out.path, line, column), message)
    out.incomplete = True


def _read_parts(out: ParsedFile, spec: TableSpec, rows, header_line, columns, written) -> None:
    """Measurements of a part table: its header checked, then row by row."""
    value_cols = _value_columns(out, spec, header_line, columns, written)
    _read_part_rows(out, spec, rows, header_line, columns, written, value_cols)


def _value_columns(out: ParsedFile, spec: TableSpec, header_line, columns, written) -> dict:
    """Column position -> (quantity, unit or None) of the value columns; header problems are collected."""
    fixed = {spec.serial, *([spec.index] if spec.index else []), *TEXT_COLUMNS}
    value_cols = {}  # column position -> (quantity, unit or None)
    for j, c in enumerate(columns):
        if c in fixed:
            continue
        split = _split_quantity(c, spec)
        if split is None:
            allowed = [spec.serial] + ([spec.index] if spec.index else []) + [f"{q}_<unit>" for q in spec.quantities]
            _header_problem(out, header_line, written[j],
                            f"unknown column {written[j]!r} (a {spec.name} file has: {', '.join(allowed + list(TEXT_COLUMNS))})")
            continue
        q, unit_text = split
        dim = feature(spec.quantities[q], indexed=spec.index is not None).dimension
        if not unit_text:
            _header_problem(out, header_line, written[j],
                            f"column {written[j]!r} states no unit: name it {q}_<unit> with a {dim} unit ({unit_names(dim)})")
            value_cols[j] = (q, None)
            continue
        unit = normalise_unit(unit_text)
        msg = check_unit(unit, dim)
        if msg:
            _header_problem(out, header_line, written[j], msg)
            unit = None
        value_cols[j] = (q, unit)
    present = {q for q, _ in value_cols.values()}
    used_forms = [f for f in spec.forms if present & (set(f) - set(spec.common))]
    alternatives = " or ".join(", ".join(f"{q}_<unit>" for q in f) for f in spec.forms)
    if not used_forms:
        _header_problem(out, header_line, ", ".join(f"{q}_<unit>" for q in spec.forms[0]),
                        f"missing value column{'s' if len(spec.forms[0]) > 1 else ''}: give {alternatives}")
    elif len(used_forms) > 1:
        _header_problem(out, header_line, ", ".join(written[j] for j in value_cols),
                        f"give one set of value columns, not several: {alternatives}")
    else:
        for q in used_forms[0]:
            if q not in present and q not in spec.optional:
                dim = feature(spec.quantities[q], indexed=spec.index is not None).dimension
                _header_problem(out, header_line, f"{q}_<unit>", f"missing column (e.g. {q}_{CANONICAL[dim]})")
    return value_cols


def _read_part_rows(out: ParsedFile, spec: TableSpec, rows, header_line, columns, written, value_cols) -> None:
    path, p = out.path, out.problems
    position = {c: j for j, c in reversed(list(enumerate(columns)))}
    for number, cells in _rows(path, rows, header_line, columns, p):
        serial = _serial(path, number, cells, written, position[spec.serial], p)
        if serial is None:
            continue
        out.serials.append((spec.part_kind, serial, Loc(path, number)))
        index = None
        if spec.index:
            raw = cells[position[spec.index]]
            if INTEGER.fullmatch(raw):
                index = int(raw)
            else:
                p.add(Loc(path, number, written[position[spec.index]]),
                      f"must be a {spec.index} number (integer from 1), got {raw!r}")
                out.flawed.add((spec.part_kind, serial))
        measured_at = None
        if "measured_at" in position and cells[position["measured_at"]]:
            raw = cells[position["measured_at"]]
            measured_at = parse_timestamp(raw)
            if measured_at is None:
                p.add(Loc(path, number, written[position["measured_at"]]),
                      f"must be a date and time (ISO 8601, e.g. 2024-03-15T10:21:05Z), got {raw!r}")
                out.flawed.add((spec.part_kind, serial))
        for j, (q, unit) in value_cols.items():
            loc = Loc(path, number, written[j])
            raw = cells[j]
            if not raw and q in spec.optional:
                continue
            value = parse_number(raw)
            if value is None:
                p.add(loc, number_problem(raw))
                out.flawed.add((spec.part_kind, serial))
                continue
            if unit is None or (spec.index and index is None):
                continue
            f = feature(spec.quantities[q], indexed=spec.index is not None)
            out.measurements.append(Measurement(
                spec.part_kind, serial, f.name, index, to_canonical(value, unit, f.dimension),
                CANONICAL[f.dimension], loc, measured_at, written[position[spec.index]] if spec.index else None,
            ))
