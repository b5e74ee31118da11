"""Trace CSV files: read, checked point by point, refused whole on any problem."""
import numpy as np
import pytest

from engine import Design, Modification
from engine.measured_profile import synthetic_trace
from engine.registration import register
from pipelines.jobs.ingest.problems import IngestError
from pipelines.jobs.ingest.traces import is_trace_header, load_traces, write_trace_csv

DESIGN, MOD = Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1), Modification(0.01, 0.03)


def _write(tmp_path, unit="mm", points=40, damage=None):
    teeth = synthetic_trace(DESIGN, MOD, D_A=0.008, Fp=0.01, points_per_tooth=points)
    path = write_trace_csv(tmp_path / "traces.csv", {"D-1": teeth, "D-2": teeth}, unit)
    if damage:
        lines = path.read_text().splitlines()
        path.write_text("\n".join(damage(lines)) + "\n")
    return path


def test_a_good_file_gives_the_long_table_and_profiles_that_register(tmp_path):
    path = _write(tmp_path, unit="um", points=60)
    assert is_trace_header(path.read_text().splitlines()[0].split(","))
    frame, profiles = load_traces([path], DESIGN, MOD)
    assert frame.columns == ["disk_serial", "tooth", "point", "x_mm", "y_mm"]
    assert frame.height == 2 * 10 * 60 and sorted(profiles) == ["D-1", "D-2"]
    d1 = frame.filter(frame["disk_serial"] == "D-1").sort(["tooth", "point"])
    teeth = [d1.filter(d1["tooth"] == k).select("x_mm", "y_mm").to_numpy() for k in range(1, 11)]
    assert abs(register(teeth, DESIGN, MOD).D_A_mm - 0.008) < 1e-6


def _line_of(lines, serial, tooth, point):
    rows = [i for i, ln in enumerate(lines) if ln.startswith(f"{serial},{tooth},")]
    return rows[point - 1]


def _replace(lines, i, text):
    return lines[:i] + [text] + lines[i + 1:]


def _swap(lines, i, j):
    lines = list(lines)
    lines[i], lines[j] = lines[j], lines[i]
    return lines


def _off_by_1mm(lines):
    i = _line_of(lines, "D-2", 6, 20)
    s, k, x, y = lines[i].split(",")
    r = np.hypot(float(x), float(y))
    return _replace(lines, i, f"{s},{k},{float(x) * (r + 1) / r:.6f},{float(y) * (r + 1) / r:.6f}")


CASES = {
    "tooth missing": (lambda ls: [ln for ln in ls if not ln.startswith("D-1,4,")], 2, "tooth 4 has no points"),
    "extra tooth": (lambda ls: ls + ["D-1,11,1.0,2.0"], None, "the design has nc = 10"),
    "out of order": (lambda ls: _swap(ls, _line_of(ls, "D-1", 3, 10), _line_of(ls, "D-1", 3, 11)),
                     "D-1,3,11", "out of order"),  # p10 after p11: the 11th row of tooth 3
    "1 mm off": (_off_by_1mm, "D-2,6,20", "from the nominal profile"),
    "NaN": (lambda ls: _replace(ls, 5, ls[5].rsplit(",", 1)[0] + ",NaN"), 6, "not a measured value"),
    "angle unit": (lambda ls: ["disk_serial,tooth,x_deg,y_deg"] + ls[1:], 1, "angle unit"),
    "no unit": (lambda ls: ["disk_serial,tooth,x,y_mm"] + ls[1:], 1, "states no unit"),
}


@pytest.mark.parametrize("name", CASES)
def test_malformed_trace_files_are_refused_naming_file_line_and_field(tmp_path, name):
    damage, where, words = CASES[name]
    path = _write(tmp_path, damage=damage)
    lines = path.read_text().splitlines()
    with pytest.raises(IngestError) as info:
        load_traces([path], DESIGN, MOD)
    text = str(info.value)
    assert "nothing was ingested" in text and words in text and "traces.csv" in text
    if isinstance(where, str):  # the line of that point (after the damage), 1-based
        serial, tooth, point = where.split(",")
        expected = _line_of(lines, serial, int(tooth), int(point)) + 1
        assert f"line {expected}" in text
    elif where is not None:
        assert f"line {where}" in text


def test_wrong_scale_unit_shows_as_points_far_from_the_profile(tmp_path):
    path = _write(tmp_path)
    path.write_text(path.read_text().replace("x_mm,y_mm", "x_um,y_um"))
    with pytest.raises(IngestError, match="from the nominal profile"):
        load_traces([path], DESIGN, MOD)


def test_too_few_points(tmp_path):
    with pytest.raises(IngestError, match="at least 30 points"):
        load_traces([_write(tmp_path, points=20)], DESIGN, MOD)


def test_cyclo_register_prints_the_fit_and_plots(tmp_path):
    import json

    from typer.testing import CliRunner

    from pipelines.cli import app

    path = _write(tmp_path, points=60)
    cfg = tmp_path / "cyclo.toml"
    cfg.write_text("[design]\nnc = 10\nRp = 30.0\nRrp = 3.0\ne = 1.1\n[modification]\ndRp = 0.01\ndRrp = 0.03\n")
    result = CliRunner().invoke(app, ["register", str(path), "-c", str(cfg), "--json", "--plot", str(tmp_path / "p")])
    assert result.exit_code == 0, result.output
    records = [json.loads(line) for line in result.stdout.splitlines()]
    assert [r["disk_serial"] for r in records] == ["D-1", "D-2"]
    assert abs(records[0]["D_A_mm"] - 0.008) < 1e-6 and abs(records[0]["Fp_mm"] - 0.01) < 1e-6
    assert (tmp_path / "p" / "D-1.png").stat().st_size > 1000
    bad = CliRunner().invoke(app, ["register", str(path), "-c", str(cfg), "--filter-cutoff-mm", "-1"])
    assert bad.exit_code == 2
