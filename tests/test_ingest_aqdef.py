"""Q-DAS AQDEF input (.dfq, .dfd + .dfx): geometry from known errors, and every error located."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from engine.geometry import geometry_from_errors
from pipelines.cli import app
from pipelines.jobs.ingest import IngestError, load_inspection
from pipelines.jobs.ingest.aqdef_map import read_aqdef_file
from test_ingest_geometry import assert_same_geometry
from test_ingest_sets import DESIGN, MODIFICATION, hole_centres, known_errors, write_set

FS, CS = "\x14", "\x0f"


def rings_dfq(err: dict, unit_r: str = "µm", unit_a: str = "arcsec") -> str:
    """Ring holes as radial/angular deviation, one uncoded value line per ring, K0014/0 after it."""
    np_ = DESIGN.np
    scale_r = {"µm": 1e3, "mm": 1.0}[unit_r]
    scale_a = {"arcsec": 3600.0, "deg": 1.0}[unit_a]
    lines = [f"K0100 {2 * np_}", "K1001/1 RING", "K1002/1 pin ring, test"]
    for h in range(np_):
        for j, name in enumerate(("radial_deviation", "angular_deviation")):
            c = 2 * h + j + 1
            lines += [f"K2001/{c} {c}", f"K2002/{c} Hole {h + 1:02d} {name.replace('_', ' ')}",
                      f"K2142/{c} {unit_r if j == 0 else unit_a}"]
    for i in range(len(err["D_A"])):
        x, y, psi = hole_centres(DESIGN, err, i)
        chunks = []
        for h in range(np_):
            dr = (math.hypot(x[h], y[h]) - DESIGN.Rp) * scale_r
            da = math.degrees((math.atan2(y[h], x[h]) - psi[h] + math.pi) % (2 * math.pi) - math.pi) * scale_a
            chunks += [FS.join([repr(dr), "0", "15.03.2024/10:21:05"]), FS.join([repr(da), "0"])]
        lines += [CS.join(chunks), f"K0014/0 R-{i:03d}"]
    return "\n".join(lines) + "\n"


def pins_dfd_dfx(err: dict) -> tuple[str, str]:
    dfd = "K0100 1\nK1001/1 PIN\nK2001/1 D\nK2002/1 diameter\nK2142/1 mm\n"
    dfx = []
    for i in range(len(err["D_A"])):
        for h in range(DESIGN.np):
            dfx += [f"K0001/1 {float(2 * (DESIGN.Rrp + err['A_Rrp'][i][h]))!r}", f"K0014/1 P-{i:03d}-{h + 1:02d}"]
    return dfd, "\n".join(dfx) + "\n"


def aqdef_set(tmp_path, err):
    d = tmp_path / "lot"
    files = write_set(d, err)
    files["rings"].unlink()
    files["pins"].unlink()
    (d / "RINGS.DFQ").write_text(rings_dfq(err), encoding="utf-8")
    dfd, dfx = pins_dfd_dfx(err)
    (d / "pins.dfd").write_text(dfd)
    (d / "pins.dfx").write_text(dfx)
    return d


def test_aqdef_files_give_the_geometry_of_their_errors(tmp_path):
    err = known_errors(3, seed=21)
    d = aqdef_set(tmp_path, err)
    inspection = load_inspection([d], DESIGN, MODIFICATION)
    assert [f.format for f in inspection.files].count("aqdef") == 2
    assert_same_geometry(inspection.geometry, geometry_from_errors(DESIGN, MODIFICATION, **err), atol=1e-11)
    frame = inspection.inspections_frame()
    rings = frame.filter(frame["part_kind"] == "ring")
    assert rings.height == 3 * 11 * 2 and set(rings["unit"]) == {"mm", "deg"}
    assert rings["measured_at_utc"].null_count() == 3 * 11  # the angular values carry no time
    pins = frame.filter(frame["part_kind"] == "pin")
    assert pins["source_file"].str.ends_with("pins.dfx").all() and pins["source_line"].to_list()[:2] == [1, 3]


def test_latin1_file_with_a_micro_sign_unit(tmp_path):
    err = known_errors(1)
    text = rings_dfq(err)
    parsed = read_aqdef_file([("r.dfq", text.encode("latin-1"))])
    assert not parsed.problems and parsed.table == "rings" and len(parsed.measurements) == 22
    value_line = text.split("\n")[3 + 3 * 22]  # after K0100, K1001, K1002 and 3 fields of 22 characteristics
    assert math.isclose(parsed.measurements[0].value, float(value_line.split(FS)[0]) / 1e3)  # µm -> mm


def located(text: str, name: str = "p.dfq"):
    parsed = read_aqdef_file([(name, text.encode())])
    return parsed, [str(p) for p in parsed.problems]


PIN_HEAD = "K0100 1\nK1001/1 PIN\nK2001/1 1\nK2002/1 diameter\nK2142/1 mm\n"


def test_value_and_unit_errors_name_line_and_k_field():
    _, msgs = located(PIN_HEAD.replace("K2142/1 mm", "K2142/1 furlong") + "K0001/1 6.001\nK0014/1 P1\n")
    assert msgs == ["p.dfq, line 5, field K2142/1: characteristic 1 (diameter): unknown unit 'furlong' "
                    "(a length: use mm, um, in)"]
    _, msgs = located(PIN_HEAD + "K0001/1 6.001\nK0014/1 P1\nK0001/1 six\nK0014/1 P2\nK0001/1 NaN\nK0014/1 P3\n")
    assert msgs == ["p.dfq, line 8, field K0001/1 (diameter): must be a number, got 'six'",
                    "p.dfq, line 10, field K0001/1 (diameter): 'NaN' is not a measured value (leave out parts that "
                    "were not measured)"]
    _, msgs = located(PIN_HEAD + "K0001/1 6.001\nK0001/1 6.002\nK0014/1 P2\n")
    assert msgs == ["p.dfq, line 6: value record without a part ident (K0014): every measured part needs its serial number"]
    _, msgs = located(PIN_HEAD.replace("K2142/1 mm\n", "") + "K0001/1 6.001\nK0014/1 P1\n")
    assert msgs == ["p.dfq, line 3, field K2142/1: characteristic 1 (diameter) states no unit (K2142/1)"]  # its K2001/1


def test_uncoded_value_lines_locate_the_characteristic():
    head = "K0100 2\nK2001/1 a\nK2002/1 hole 1 x\nK2142/1 mm\nK2001/2 b\nK2002/2 hole 1 y\nK2142/2 mm\n"
    _, msgs = located(head + f"30{FS}0{CS}abc{FS}0\nK0014/0 R1\n")
    assert msgs == ["p.dfq, line 8, field K0001 of characteristic 2 (hole_1_y): must be a number, got 'abc'"]


def test_structure_errors():
    _, msgs = located(PIN_HEAD.replace("K0100 1", "K0100 3") + "K0001/1 6\nK0014/1 P1\n")
    assert msgs == ["p.dfq, line 1, field K0100: says 3 characteristics, the file defines 1"]
    _, msgs = located(PIN_HEAD + "K1001/2 OTHER\nK0001/1 6\nK0014/1 P1\n")
    assert msgs == ["p.dfq, line 6, field K1001/2: more than one part in one file: give each part type its own file"]
    _, msgs = located(PIN_HEAD + "K0001/2 6\nK0014/1 P1\n")
    assert any("value for characteristic 2, which the file does not define" in m for m in msgs)
    parsed, msgs = located("K0100 2\nK2002/1 diameter\nK2142/1 mm\nK2002/2 eccentricity\nK2142/2 mm\n")
    assert parsed.incomplete and "characteristics of several part kinds in one file: pin (characteristic 1), " \
        "crank (characteristic 2)" in msgs[0]
    parsed, msgs = located("K0100 1\nK2002/1 roundness\nK2142/1 mm\nK0001/1 0.001\nK0014/1 X\n")
    assert parsed.incomplete and "no characteristic follows the naming convention" in msgs[0]
    _, msgs = located(PIN_HEAD + "K0014/1 P0\nK0001/1 6\nK0014/1 P1\nK0014/1 P2\nK0001/1 6\n")
    assert msgs == ["p.dfq, line 6, field K0014/1: value field before the first measured value (K0001): value "
                    "fields follow their K0001",
                    "p.dfq, line 9, field K0014/1: K0014/1 given twice for one measured part (first at line 8); "
                    "value fields follow their K0001",
                    "p.dfq, line 10: value record without a part ident (K0014): every measured part needs its serial number"]
    _, msgs = located(PIN_HEAD + "K12 x\n")
    assert msgs == ["p.dfq, line 6: not a K-field line (expected 'Kdddd[/i] value'): 'K12 x'"]


def test_unknown_characteristics_are_listed_not_ingested():
    text = "K0100 2\nK2001/1 1\nK2002/1 diameter\nK2142/1 mm\nK2001/2 2\nK2002/2 roundness\nK2142/2 mm\n" \
           "K0001/1 6.001\nK0001/2 0.0004\nK0014/0 P1\n"
    parsed, msgs = located(text)
    assert msgs == [] and parsed.ignored == ["characteristic 2 (2 roundness)"]
    assert [(m.part_serial, m.feature, m.value) for m in parsed.measurements] == [("P1", "pin_diameter", 6.001)]


def test_dfd_without_dfx_and_dfx_alone(tmp_path):
    d = tmp_path / "lot"
    write_set(d, known_errors(1))
    (d / "extra.dfd").write_text(PIN_HEAD)
    with pytest.raises(IngestError, match=r"extra\.dfd: AQDEF header file without its values file extra\.dfx"):
        load_inspection([d], DESIGN, MODIFICATION)
    (d / "extra.dfd").unlink()
    (d / "lone.dfx").write_text("K0001/1 6\n")
    with pytest.raises(IngestError, match=r"lone\.dfx: AQDEF values file without its header: give lone\.dfd"):
        load_inspection([d], DESIGN, MODIFICATION)


def test_cli_ingests_the_bundled_aqdef_example(tmp_path):
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection" / "aqdef"
    result = CliRunner().invoke(app, ["ingest", str(example), "-c", str(example / "cyclo.toml"), "--check"])
    assert result.exit_code == 0, result.output
    assert re.search(r"checked, nothing written: 5 reducers from 5 files \(5 rings, 55 pins, 5 disks, 5 cranks\)",
                     result.output)
    parsed = read_aqdef_file([(str(example / "rings.dfq"), (example / "rings.dfq").read_bytes())])
    assert parsed.table == "rings" and len({m.part_serial for m in parsed.measurements}) == 5
    assert np.isfinite([m.value for m in parsed.measurements]).all()
