"""The inspection CSV reader: property tests (round trip, one corrupted cell) and header errors."""
from __future__ import annotations

import csv
import io
import math
import string

import hypothesis.strategies as st
from hypothesis import given, settings

from pipelines.jobs.ingest.csv_reader import read_csv

UNITS = {"mm": 1.0, "um": 1e-3, "µm": 1e-3, "in": 25.4}
serials = st.text(alphabet=string.ascii_letters + string.digits + "-_./ ", min_size=1, max_size=12) \
    .map(str.strip).filter(bool)
values = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)
notes = st.text(alphabet=st.characters(blacklist_categories=("Cs", "Cc")), max_size=20) \
    .filter(lambda s: not s.lstrip().startswith("#"))  # a line starting with # is a comment (documented)


@st.composite
def ring_files(draw):
    """A valid rings CSV: rows (serial, hole, x, y) in some unit, shuffled columns, comments, notes."""
    parts = draw(st.lists(serials, min_size=1, max_size=5, unique=True))
    unit = draw(st.sampled_from(sorted(UNITS)))
    rows = []
    for s in parts:
        holes = draw(st.lists(st.integers(1, 40), min_size=1, max_size=4, unique=True))
        rows += [{"ring_serial": s, "hole": h, "x": draw(values), "y": draw(values), "note": draw(notes)} for h in holes]
    columns = draw(st.permutations(["ring_serial", "hole", "x", "y", "note"]))
    header = {c: (f"{c}_{unit}" if c in ("x", "y") else c) for c in columns}
    header = {c: draw(st.sampled_from([h, h.upper()])) if c != "note" else h for c, h in header.items()}
    lines, line_of_row = [], []
    for k, row in enumerate([None] + rows):
        for _ in range(draw(st.integers(0, 2))):
            lines.append(draw(st.sampled_from(["# a comment, with commas", "", "   ", "  # indented comment"])))
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="")
        w.writerow([header[c] for c in columns] if row is None else
                   [repr(row[c]) if c in ("x", "y") else row[c] for c in columns])
        lines.append(buf.getvalue())
        if row is not None:
            line_of_row.append(len(lines))
    return {"text": "\n".join(lines) + "\n", "rows": rows, "unit": unit, "columns": columns, "header": header,
            "line_of_row": line_of_row}


@settings(max_examples=60, deadline=None)
@given(ring_files())
def test_valid_files_round_trip(f):
    parsed = read_csv("rings.csv", f["text"].encode())
    assert not parsed.problems, parsed.problems
    assert parsed.table == "rings" and not parsed.incomplete
    factor = UNITS[f["unit"]]
    expected = [(r["ring_serial"], feat, r["hole"], r[q] * factor, line)
                for r, line in zip(f["rows"], f["line_of_row"]) for q, feat in (("x", "hole_x"), ("y", "hole_y"))]
    got = [(m.part_serial, m.feature, m.feature_index, m.value, m.loc.line) for m in parsed.measurements]
    assert sorted(got, key=str) == sorted(expected, key=str)
    assert all(m.unit == "mm" and m.part_kind == "ring" for m in parsed.measurements)


BAD_VALUES = ["abc", "nan", "NaN", "inf", "-Infinity", "", "1,5", "1.2.3", "--1", "1e", "0x1A", "½", "１", "3 mm"]
BAD_HOLES = ["abc", "", "1.5", "-1", "x1", "２"]


@settings(max_examples=60, deadline=None)
@given(ring_files(), st.data())
def test_one_corrupted_cell_is_reported_with_its_line_and_field(f, data):
    k = data.draw(st.integers(0, len(f["rows"]) - 1), label="row")
    column = data.draw(st.sampled_from(["x", "y", "hole", "ring_serial"]), label="column")
    bad = data.draw(st.sampled_from(BAD_VALUES if column in ("x", "y") else BAD_HOLES if column == "hole" else [""]))
    lines = f["text"].split("\n")
    line = f["line_of_row"][k]
    cells = next(csv.reader([lines[line - 1]]))
    cells[f["columns"].index(column)] = bad
    buf = io.StringIO()
    csv.writer(buf, lineterminator="").writerow(cells)
    lines[line - 1] = buf.getvalue()
    parsed = read_csv("rings.csv", "\n".join(lines).encode())
    assert len(parsed.problems) == 1, parsed.problems
    p = parsed.problems[0]
    assert (p.loc.file, p.loc.line, p.loc.field) == ("rings.csv", line, f["header"][column])
    if column == "ring_serial":
        assert "serial" in p.message
    assert str(p).startswith(f"rings.csv, line {line}, field {f['header'][column]}: ")


def problems_of(text: str, name: str = "x.csv"):
    parsed = read_csv(name, text.encode("utf-8"))
    return parsed, [str(p) for p in parsed.problems]


def test_header_problems_name_the_column():
    _, msgs = problems_of("pin_serial,diameter_cm\nP1,0.6\n")
    assert msgs == ["x.csv, line 1, field diameter_cm: unknown unit 'cm' (a length: use mm, um, in)"]
    _, msgs = problems_of("pin_serial,diameter_deg\nP1,0.6\n")
    assert msgs == ["x.csv, line 1, field diameter_deg: unit 'deg' is an angle unit, but this value is a length "
                    "(use mm, um, in)"]
    _, msgs = problems_of("pin_serial,diameter\nP1,6\n")
    assert msgs == ["x.csv, line 1, field diameter: column 'diameter' states no unit: name it diameter_<unit> "
                    "with a length unit (mm, um, in)"]
    _, msgs = problems_of("pin_serial,diameter_mm,diamter_mm\nP1,6,6\n")
    assert len(msgs) == 1 and msgs[0].startswith("x.csv, line 1, field diamter_mm: unknown column 'diamter_mm'")
    _, msgs = problems_of("ring_serial,hole,x_mm,radial_deviation_mm\nR,1,3,0\n")
    assert len(msgs) == 1 and "give one set of value columns, not several" in msgs[0]
    _, msgs = problems_of("ring_serial,hole,x_mm\nR,1,3\n")
    assert msgs == ["x.csv, line 1, field y_<unit>: missing column (e.g. y_mm)"]
    _, msgs = problems_of("pin_serial,diameter_mm,diameter_mm\nP,6,6\n")
    assert msgs == ["x.csv, line 1, field diameter_mm: duplicated column (also column 2)"]


def test_table_is_told_by_the_serial_column_and_unknown_tables_are_named():
    for header, table in (("reducer_serial,ring_serial,disk_serial,crank_serial,pin_serials", "assemblies"),
                          ("ring_serial,hole,x_mm,y_mm", "rings"), ("pin_serial,diameter_mm", "pins"),
                          ("disk_serial,profile_form_deviation_mm", "disks"),
                          ("disk_serial,tooth,cumulative_pitch_deviation_um", "disk_teeth"),
                          ("crank_serial,eccentricity_mm", "cranks")):
        parsed, msgs = problems_of(f"# comment\n{header}\n")
        assert parsed.table == table and len(msgs) == 1 and msgs[0].startswith(
            f"x.csv, line 2: has a header ({table} table) and no rows")
    parsed, msgs = problems_of("serial,diameter_mm\nP1,6\n")
    assert parsed.table is None and parsed.incomplete
    assert msgs[0].startswith("x.csv, line 1: cannot tell which table this is")
    _, msgs = problems_of("pin_serial;diameter_mm\nP1;6\n")
    assert "x.csv, line 1: columns are separated by ';': use commas" in msgs


def test_rows_with_the_wrong_field_count_and_bad_bytes():
    _, msgs = problems_of("pin_serial,diameter_mm\n\n# c\nP1,6,7\nP2,6\n")
    assert msgs == ["x.csv, line 4: has 3 fields, the header (line 1) has 2"]
    parsed = read_csv("x.csv", b"pin_serial,diameter_mm\nP1,6\nP\xff2,6\n")
    assert [str(p) for p in parsed.problems][0].startswith("x.csv, line 3: not UTF-8 text")
    parsed = read_csv("x.csv", "pin_serial,diameter_mm,note\r\nP1,6,line\u2028separator\x85and\u2029more\r\nP2,6,\r\n".encode())
    assert not parsed.problems and [m.loc.line for m in parsed.measurements] == [2, 3]
    parsed = read_csv("x.csv", "\ufeffpin_serial,diameter_µm\nP1,6000\n".encode())
    assert not parsed.problems and math.isclose(parsed.measurements[0].value, 6.0)


def test_optional_pitch_cell_and_timestamps():
    parsed, msgs = problems_of("disk_serial,profile_form_deviation_mm,cumulative_pitch_deviation_mm,measured_at\n"
                               "D1,0.001,,2024-03-15T10:21:05Z\nD2,0.002,0.003,15.03.2024/10:21:05\nD3,0.1,0.1,yesterday\n")
    assert msgs == ["x.csv, line 4, field measured_at: must be a date and time (ISO 8601, e.g. "
                    "2024-03-15T10:21:05Z), got 'yesterday'"]
    got = {(m.part_serial, m.feature): m for m in parsed.measurements}
    assert ("D1", "cumulative_pitch_deviation") not in got
    assert got[("D1", "profile_form_deviation")].measured_at == got[("D2", "cumulative_pitch_deviation")].measured_at
