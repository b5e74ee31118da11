"""Malformed inspection files (issue 3 item 8): each gives its named error, exit 2, and writes nothing."""
from __future__ import annotations

import re

import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake
from test_ingest_sets import known_errors, replace_cell, write_set

runner = CliRunner()


def ingest(directory, lake_root, *extra):
    return runner.invoke(app, ["ingest", str(directory), "-c", str(directory / "cyclo.toml"), "--lake", str(lake_root),
                               *extra])


def assert_nothing_written(lake_root):
    lake = Lake(lake_root)
    assert lake.runs().height == 0
    assert not (lake_root / "runs").exists() or not any((lake_root / "runs").iterdir())


def drop_column(path, column):
    lines = path.read_text().splitlines()
    out = []
    j = None
    for line in lines:
        if line.startswith("#"):
            out.append(line)
            continue
        cells = line.split(",")
        if j is None:
            j = cells.index(column)
        out.append(",".join(cells[:j] + cells[j + 1:]))
    path.write_text("\n".join(out) + "\n")


def append_row(path, row):
    path.write_text(path.read_text() + row + "\n")


def missing_column(d, files):
    drop_column(files["pins"], "diameter_mm")
    return [r"pins\.csv, line 2, field diameter_<unit>: missing value column"]


def text_in_numeric_field(d, files):
    line = replace_cell(files["rings"], "R-001", "x_mm", "twelve", occurrence=3)
    return [rf"rings\.csv, line {line}, field x_mm: must be a number, got 'twelve'"]


def wrong_pin_count(d, files):
    text = files["assemblies"].read_text()
    files["assemblies"].write_text(text.replace(";P-000-11", ""))
    return [r"assemblies\.csv, line 3, field pin_serials: lists 10 pin serials, expected np = nc \+ 1 = 11"]


def wrong_hole_count(d, files):
    lines = files["rings"].read_text().splitlines()
    files["rings"].write_text("\n".join(l for l in lines if not l.startswith("R-000,7,")) + "\n")
    return [r"rings\.csv, line 3, field hole: ring R-000: has 10 holes, expected np = nc \+ 1 = 11 \(missing hole 7\)"]


def nan_value(d, files):
    line = replace_cell(files["pins"], "P-000-04", "diameter_mm", "NaN")
    return [rf"pins\.csv, line {line}, field diameter_mm: 'NaN' is not a measured value"]


def duplicated_serial(d, files):
    append_row(files["pins"], "P-001-03,6.001")  # line 1 comment, 2 header, 11 pins of G-000, 3rd of G-001
    text = files["assemblies"].read_text().splitlines()
    append_row(files["assemblies"], text[-1])
    first, again = 2 + 11 + 3, 2 + 2 * 11 + 1
    return [rf"pins\.csv, line {again}, field diameter_mm: duplicated: pin P-001-03 pin_diameter is already given at "
            rf".*pins\.csv, line {first}$",
            r"assemblies\.csv, line 5, field reducer_serial: duplicated reducer serial 'G-001' \(already at .*line 4\)"]


def negative_diameter(d, files):
    line = replace_cell(files["pins"], "P-001-09", "diameter_mm", "-6.001")
    return [rf"pins\.csv, line {line}, field diameter_mm: pin diameter must be positive, got -6.001 mm"]


def unknown_unit(d, files):
    text = files["cranks"].read_text().replace("eccentricity_mm", "eccentricity_furlong")
    files["cranks"].write_text(text)
    return [r"cranks\.csv, line 2, field eccentricity_furlong: unknown unit 'furlong' \(a length: use mm, um, in\)"]


CASES = [missing_column, text_in_numeric_field, wrong_pin_count, wrong_hole_count, nan_value, duplicated_serial,
         negative_diameter, unknown_unit]


@pytest.mark.parametrize("corrupt", CASES, ids=[c.__name__ for c in CASES])
def test_malformed_file_is_named_and_nothing_is_written(tmp_path, corrupt):
    d = tmp_path / "lot"
    files = write_set(d, known_errors(2))
    expected = corrupt(d, files)
    result = ingest(d, tmp_path / "lake")
    assert result.exit_code == 2, result.output
    for pattern in expected:
        assert re.search(pattern, result.output, re.M), f"{pattern!r} not in:\n{result.output}"
    assert "nothing was ingested" in result.output
    assert "Traceback" not in result.output
    assert_nothing_written(tmp_path / "lake")


def test_every_problem_of_every_file_is_in_one_message(tmp_path):
    d = tmp_path / "lot"
    files = write_set(d, known_errors(3))
    expected = []
    for corrupt in (text_in_numeric_field, nan_value, negative_diameter, unknown_unit, wrong_pin_count):
        expected += corrupt(d, files)
    line = replace_cell(files["disks"], "D-002", "profile_form_deviation_mm", "")
    expected.append(rf"disks\.csv, line {line}, field profile_form_deviation_mm: empty")
    result = ingest(d, tmp_path / "lake")
    assert result.exit_code == 2
    for pattern in expected:
        assert re.search(pattern, result.output, re.M), f"{pattern!r} not in:\n{result.output}"
    assert re.search(rf"^error: {len(expected)} problems in the inspection files", result.output, re.M), result.output
    assert_nothing_written(tmp_path / "lake")


def test_a_value_far_from_nominal_names_the_likely_cause(tmp_path):
    """A diameter in inches under a _mm header, and holes numbered from the wrong origin."""
    d = tmp_path / "lot"
    files = write_set(d, known_errors(2))
    line = replace_cell(files["pins"], "P-000-01", "diameter_mm", "0.2362")
    result = ingest(d, tmp_path / "lake")
    assert result.exit_code == 2
    assert re.search(rf"pins\.csv, line {line}, field diameter_mm: pin P-000-01 pin_diameter = 0.2362 mm is 2.88\d* mm "
                     r"from nominal, more than --max-deviation-mm 0.2: check the unit", result.output), result.output
    assert_nothing_written(tmp_path / "lake")


def test_unknown_part_reference_and_a_part_in_two_reducers(tmp_path):
    d = tmp_path / "lot"
    files = write_set(d, known_errors(2))
    text = files["assemblies"].read_text()
    files["assemblies"].write_text(text.replace("G-001,R-001,D-001,C-001", "G-001,R-009,D-000,C-001"))
    result = ingest(d, tmp_path / "lake")
    assert result.exit_code == 2
    assert re.search(r"assemblies\.csv, line 4, field ring_serial: ring 'R-009' is in no rings file", result.output)
    assert re.search(r"assemblies\.csv, line 4, field disk_serial: disk 'D-000' is already in reducer 'G-000' "
                     r"\(.*line 3\): a part can be in one reducer only", result.output)
    assert_nothing_written(tmp_path / "lake")


def test_the_engine_rejects_an_undercut_profile_naming_the_key(tmp_path):
    d = tmp_path / "lot"
    write_set(d, known_errors(1))
    result = ingest(d, tmp_path / "lake", "--e", "2.7", "--max-deviation-mm", "10")
    assert result.exit_code == 2
    assert re.search(r"\[design\] Rrp: the profile is undercut: .* < rg = Rrp \+ dRrp = 3\.0300 mm$",
                     result.output, re.M), result.output
    assert_nothing_written(tmp_path / "lake")


def test_part_level_conflicts_are_each_named(tmp_path):
    """Fp and per-tooth pitch for one disk, both crank forms, a hole and a tooth that do not exist."""
    d = tmp_path / "lot"
    files = write_set(d, known_errors(2))
    (d / "teeth.csv").write_text("disk_serial,tooth,cumulative_pitch_deviation_mm\n"
                                 + "".join(f"D-000,{k},0.001\n" for k in range(1, 11)) + "D-001,11,0.001\n")
    (d / "more_cranks.csv").write_text("crank_serial,eccentricity_deviation_mm\nC-001,0.001\n")
    append_row(files["rings"], "R-000,12,1.0,2.0")
    result = ingest(d, tmp_path / "lake")
    assert result.exit_code == 2
    for pattern in (r"disks\.csv, line 3, field cumulative_pitch_deviation: disk D-000: gives both Fp "
                    r"\(cumulative_pitch_deviation\) and per-tooth pitch deviations \(.*teeth\.csv, line 2\): give one",
                    r"teeth\.csv, line 12, field tooth: tooth 11 does not exist: teeth are "
                    r"numbered 1\.\.10 \(nc\)",
                    r"cranks\.csv, line 4, field eccentricity: crank C-001: gives both eccentricity and "
                    r"eccentricity_deviation: give one",
                    rf"rings\.csv, line {2 + 2 * 11 + 1}, field hole: hole 12 does not exist: holes are numbered "
                    r"1\.\.11 \(np = nc \+ 1\)"):
        assert re.search(pattern, result.output, re.M), f"{pattern!r} not in:\n{result.output}"
    assert "error: 4 problems" in result.output  # the bad hole number once, not once per value of its row
    assert_nothing_written(tmp_path / "lake")
