"""Malformed assembly lots (N disks, output flange): each problem is one line naming file, line and field,
exit 2, and nothing is written (docs/inspection-format.md, "Assemblies")."""
from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection"))
import make_assembly_example as ex  # noqa: E402

runner = CliRunner()


@pytest.fixture
def lot(tmp_path):
    """Three two-disk reducers with output flanges, all CSV: G-M001..3, disks D-M01..06, flanges F-M01..3."""
    d = tmp_path / "lot"
    ex.csv_lot(ex.draw_errors(5, 3), "M", d, quiet=True)
    return d


def line_of(path: Path, prefix: str, occurrence: int = 1) -> int:
    hits = [i for i, line in enumerate(path.read_text().splitlines(), start=1) if line.startswith(prefix)]
    return hits[occurrence - 1]


def edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


def drop_lines(path: Path, prefix: str) -> int:
    """Remove the lines starting with ``prefix``; the line number of the first one."""
    first = line_of(path, prefix)
    path.write_text("\n".join(l for l in path.read_text().splitlines() if not l.startswith(prefix)) + "\n")
    return first


def drop_column(path: Path, column: str) -> None:
    out, j = [], None
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            out.append(line)
            continue
        cells = line.split(",")
        j = cells.index(column) if j is None else j
        out.append(",".join(cells[:j] + cells[j + 1:]))
    path.write_text("\n".join(out) + "\n")


def expect_problems(d: Path, lake: Path, patterns: list[str], *extra) -> None:
    result = runner.invoke(app, ["ingest", str(d), "-c", str(d / "cyclo.toml"), "--lake", str(lake), *extra])
    assert result.exit_code == 2, result.output
    for pattern in patterns:
        assert re.search(pattern, result.output, re.M), f"{pattern!r} not in:\n{result.output}"
    count = int(re.search(r"(\d+) problems? in the inspection files", result.output).group(1))
    assert count == len(patterns), result.output  # one line per problem, no follow-on problems
    assert Lake(lake).runs().height == 0
    assert not (lake / "runs").exists() or not any((lake / "runs").iterdir())


def test_a_reducer_with_the_wrong_number_of_disks(lot, tmp_path):
    a = lot / "assemblies.csv"
    edit(a, "D-M01;D-M02", "D-M01")
    expect_problems(lot, tmp_path / "lake", [
        rf"assemblies\.csv, line {line_of(a, 'G-M001')}, field disk_serials: lists 1 disk serial, expected "
        r"\[assembly\] disks = 2 \(disk 1 first\)$"])


def test_a_disk_missing_a_hole_and_a_flange_missing_a_pin(lot, tmp_path):
    holes, flanges = lot / "disk_holes.csv", lot / "flanges.csv"
    first_hole = line_of(holes, "D-M02,")
    drop_lines(holes, "D-M02,3,")
    first_pin = line_of(flanges, "F-M01,")
    drop_lines(flanges, "F-M01,5,")
    expect_problems(lot, tmp_path / "lake", [
        rf"disk_holes\.csv, line {first_hole}, field hole: disk D-M02: has 7 holes, expected nw = 8 \(\[assembly\]; "
        r"missing hole 3\)$",
        rf"flanges\.csv, line {first_pin}, field pin: flange F-M01: has 7 pins, expected nw = 8 \(\[assembly\]; "
        r"missing pin 5\)$"])


def test_a_hole_that_does_not_exist(lot, tmp_path):
    holes = lot / "disk_holes.csv"
    holes.write_text(holes.read_text() + "D-M01,9,0.0,0.0,8.22\n")
    expect_problems(lot, tmp_path / "lake", [
        rf"disk_holes\.csv, line {line_of(holes, 'D-M01,9,')}, field hole: hole 9 does not exist: holes are numbered "
        r"1\.\.8 \(nw, \[assembly\]\)$"])


def test_units_are_checked(lot, tmp_path):
    holes, a = lot / "disk_holes.csv", lot / "assemblies.csv"
    edit(holes, "diameter_mm", "diameter_deg")
    edit(a, "phase_deviations_arcsec", "phase_deviations_mm")
    header = line_of(holes, "disk_serial")
    expect_problems(lot, tmp_path / "lake", [
        rf"disk_holes\.csv, line {header}, field diameter_deg: unit 'deg' is an angle unit, but this value is a length",
        rf"assemblies\.csv, line {line_of(a, 'reducer_serial')}, field phase_deviations_mm: unit 'mm' is a length "
        r"unit, but this value is an angle \(use deg, arcmin, arcsec, rad\)$"])


def test_a_phase_column_without_unit(lot, tmp_path):
    a = lot / "assemblies.csv"
    edit(a, "phase_deviations_arcsec", "phase_deviations")
    expect_problems(lot, tmp_path / "lake", [
        rf"assemblies\.csv, line {line_of(a, 'reducer_serial')}, field phase_deviations: column 'phase_deviations' "
        r"states no unit: name it phase_deviations_<unit> with an angle unit"])


def test_a_disk_and_a_flange_in_two_reducers_and_a_disk_twice_in_one(lot, tmp_path):
    a = lot / "assemblies.csv"
    edit(a, "D-M03;D-M04,C-M02,F-M02", "D-M01;D-M04,C-M02,F-M01")
    edit(a, "D-M05;D-M06", "D-M05;D-M05")
    first, second, third = (line_of(a, f"G-M00{k}") for k in (1, 2, 3))
    expect_problems(lot, tmp_path / "lake", [
        rf"assemblies\.csv, line {second}, field disk_serials: disk 'D-M01' is already in reducer 'G-M001' "
        rf"\(.*line {first}\): a part can be in one reducer only$",
        rf"assemblies\.csv, line {second}, field flange_serial: flange 'F-M01' is already in reducer 'G-M001' "
        rf"\(.*line {first}\): a part can be in one reducer only$",
        rf"assemblies\.csv, line {third}, field disk_serials: disk 'D-M05' is twice in this reducer: a part can be in "
        r"one reducer only$"])


def test_a_hole_measured_twice(lot, tmp_path):
    holes = lot / "disk_holes.csv"
    row = next(l for l in holes.read_text().splitlines() if l.startswith("D-M01,1,"))
    first = line_of(holes, "D-M01,1,")
    holes.write_text(holes.read_text() + row + "\n")
    again = line_of(holes, "D-M01,1,", 2)
    expect_problems(lot, tmp_path / "lake", [
        rf"disk_holes\.csv, line {again}, field {field}: duplicated: disk D-M01 hole 1 {feature} is already given at "
        rf".*disk_holes\.csv, line {first}$"
        for field, feature in (("radial_deviation_mm", "disk_hole_radial_deviation"),
                               ("tangential_deviation_mm", "disk_hole_tangential_deviation"),
                               ("diameter_mm", "disk_hole_diameter"))])


def test_missing_parts_are_named(lot, tmp_path):
    """A flange in no file, a disk without holes, a crank with one eccentric for two disks."""
    a, holes, cranks = lot / "assemblies.csv", lot / "disk_holes.csv", lot / "cranks.csv"
    edit(a, ",F-M01,", ",F-M99,")
    drop_lines(holes, "D-M04,")
    drop_lines(cranks, "C-M03,2,")
    expect_problems(lot, tmp_path / "lake", [
        rf"assemblies\.csv, line {line_of(a, 'G-M001')}, field flange_serial: flange 'F-M99' is in no flanges file$",
        rf"assemblies\.csv, line {line_of(a, 'G-M002')}, field disk_serials: disk 'D-M04' \(disk 2\) has no holes: "
        r"give its nw = 8 holes",
        rf"assemblies\.csv, line {line_of(a, 'G-M003')}, field crank_serial: crank 'C-M03' has 1 eccentric, the "
        r"reducer has \[assembly\] disks = 2"])


def test_bad_numbers(lot, tmp_path):
    holes, a = lot / "disk_holes.csv", lot / "assemblies.csv"
    line = line_of(holes, "D-M02,4,")
    row = holes.read_text().splitlines()[line - 1]
    edit(holes, row, ",".join(row.split(",")[:4] + ["NaN"]))
    cells = a.read_text().splitlines()[line_of(a, "G-M002") - 1].split(",")
    edit(a, cells[5], cells[5].split(";")[0] + ";abc")
    expect_problems(lot, tmp_path / "lake", [
        rf"disk_holes\.csv, line {line}, field diameter_mm: 'NaN' is not a measured value",
        rf"assemblies\.csv, line {line_of(a, 'G-M002')}, field phase_deviations_arcsec: must be a number, got 'abc' "
        r"\(one angle per disk, separated by ';'\)$"])


def test_phase_counts_and_a_wrong_angle_unit(lot, tmp_path):
    """One phase for two disks; eccentric angles written in degrees under a rad column."""
    a = lot / "assemblies.csv"
    rows = a.read_text().splitlines()
    out = []
    for line in rows:
        if line.startswith("reducer_serial"):
            line = line.replace("phase_deviations_arcsec", "eccentric_phases_rad")
        elif line.startswith("G-M001"):
            cells = line.split(",")
            line = ",".join(cells[:5] + ["0.0"] + cells[6:])
        elif line.startswith("G-"):
            cells = line.split(",")
            line = ",".join(cells[:5] + ["0.0;0.0" if line.startswith("G-M003") else "0.0;180.0"] + cells[6:])
        out.append(line)
    a.write_text("\n".join(out) + "\n")
    expect_problems(lot, tmp_path / "lake", [
        rf"assemblies\.csv, line {line_of(a, 'G-M001')}, field eccentric_phases_rad: lists 1 phases, expected "
        r"\[assembly\] disks = 2 \(eccentric 1 first\)$",
        rf"assemblies\.csv, line {line_of(a, 'G-M002')}, field eccentric_phases_rad: eccentric 2: phase deviation "
        r"53\.2\d* deg is 1\.02\d* mm of arc at e, more than --max-deviation-mm 0\.2",
        rf"assemblies\.csv, line {line_of(a, 'G-M003')}, field eccentric_phases_rad: eccentric 2: phase deviation "
        r"-180 deg is 3\.45\d* mm of arc at e"])


def test_columns_the_config_needs(lot, tmp_path):
    """No flange column with output pins configured; no phase column with two disks."""
    a = lot / "assemblies.csv"
    drop_column(a, "flange_serial")
    drop_column(a, "phase_deviations_arcsec")
    expect_problems(lot, tmp_path / "lake", [
        rf"assemblies\.csv, line {line_of(a, 'G-M001')}, field flange_serial: no flange_serial column: \[assembly\] "
        r"nw = 8 output pins need each reducer's output flange$",
        rf"assemblies\.csv, line {line_of(a, 'G-M001')}, field phase_deviations_<unit>: no eccentric phases: "
        r"\[assembly\] disks = 2 needs a column phase_deviations_<unit>"])


def test_output_parts_without_an_output_mechanism(lot, tmp_path):
    toml = lot / "cyclo.toml"
    edit(toml, "nw = 8", "nw = 0")
    a = lot / "assemblies.csv"
    expect_problems(lot, tmp_path / "lake", [
        r"flanges\.csv: output flange pins or disk holes, but the config has no output-pin mechanism: set "
        r"\[assembly\] nw, Rw, rw, rh",
        r"disk_holes\.csv: output flange pins or disk holes, but the config has no output-pin mechanism",
        rf"assemblies\.csv, line {line_of(a, 'G-M001')}, field flange_serial: output flanges given, but the config "
        r"has no output-pin mechanism"])


def test_an_implausible_hole_position_and_a_missing_diameter_column(lot, tmp_path):
    holes, flanges = lot / "disk_holes.csv", lot / "flanges.csv"
    line = line_of(holes, "D-M03,2,")
    row = holes.read_text().splitlines()[line - 1]
    cells = row.split(",")
    edit(holes, row, ",".join(cells[:2] + ["0.5"] + cells[3:]))
    drop_column(flanges, "diameter_mm")
    expect_problems(lot, tmp_path / "lake", [
        rf"disk_holes\.csv, line {line}, field radial_deviation_mm: disk D-M03 hole 2 disk_hole_radial_deviation = "
        r"0\.5 mm is 0\.5 mm from nominal, more than --max-deviation-mm 0\.2",
        rf"flanges\.csv, line {line_of(flanges, 'flange_serial')}, field diameter_<unit>: missing column "
        r"\(e\.g\. diameter_mm\)$"])


def test_aqdef_flange_values_are_checked(tmp_path):
    """A decimal comma in a coded flange value, and a pin beyond nw, in the AQDEF lot's flanges.dfq."""
    d = tmp_path / "lot"
    ex.aqdef_lot(ex.draw_errors(6, 2), "N", d, quiet=True)
    dfq = d / "flanges.dfq"
    lines = dfq.read_text().splitlines()
    k = next(i for i, l in enumerate(lines) if l.startswith("K0001/3 "))
    lines[k] = "K0001/3 6,0021"
    lines[lines.index("K2002/24 pin_08_diameter")] = "K2002/24 pin_09_diameter"
    dfq.write_text("\n".join(lines) + "\n")
    values = [i for i, l in enumerate(lines, start=1) if l.startswith("K0001/24 ")]  # one per flange
    expect_problems(d, tmp_path / "lake", [
        rf"flanges\.dfq, line {k + 1}, field K0001/3 \(pin_01_diameter\): '6,0021': use a point as the decimal mark$",
        *(rf"flanges\.dfq, line {line}, field K0001/24 \(pin_09_diameter\): pin 9 does not exist: pins are "
          r"numbered 1\.\.8 \(nw, \[assembly\]\)$" for line in values)])
