"""Sweep files: the thesis grids, the example files, and clear errors naming the file and key."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake
from pipelines.jobs.sensitivity.points import expand
from pipelines.jobs.sensitivity.spec import SweepError, load_sweep_file, load_sweep_files, parse_sweep
from pipelines.jobs.sensitivity.thesis import POSITION_DEGREE_CLASSES, THESIS_DEFINITIONS, thesis_sweep

EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples" / "sweeps"
GOOD = """
name = "fp"
[[axis]]
parameter = "Fp"
start = -0.002
stop = 0.002
step = 0.001
"""


def _write(tmp_path, text, name="sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_thesis_grids_follow_the_tables():
    """Tables 3-5…3-10: inclusive start → stop by step; Table 3-7: 19 angle steps × 6 radii."""
    for name, d in THESIS_DEFINITIONS.items():
        spec = thesis_sweep(name)
        expected = 1
        for axis in d["axis"]:
            if "count" in axis:
                expected *= axis["count"]
            else:
                expected *= round((axis["stop"] - axis["start"]) / axis["step"]) + 1
        assert spec.n_points == expected, name
    values = thesis_sweep("pin_radius").axes[0].targets[0].values(51)
    assert values[0] == 3.0 and values[-1] == 2.95 and np.all(np.diff(values) < 0)


def test_position_degree_classes_end_where_table_3_7_says():
    ends = {1: (180.0, 0.0), 2: (180.0, 360.0), 3: (180.0, 360.0), 4: (180.0, 0.0)}
    for k in POSITION_DEGREE_CLASSES:
        axis = thesis_sweep(f"position_degree_{k}").axes[0]
        pin1, pin2 = (t.values(axis.count)[-1] for t in axis.targets)
        assert (pin1, pin2) == ends[k]
        assert [t.pins for t in axis.targets] == [(1,), (2,)]


def test_position_degree_moves_only_pins_one_and_two():
    p = expand(thesis_sweep("position_degree_3"))
    nominal = expand(thesis_sweep("profile_eccentricity")).geometry[10]  # e + D_A = e: nominal modified
    moved = np.any(np.abs(p.geometry.pin_x_mm - nominal.pin_x_mm) > 1e-15, axis=0)
    assert moved.tolist() == [True, True] + [False] * 9
    # pin shift = Re in the direction ψ + π/2 + θ (DESIGN.md §3)
    last = p.geometry[p.geometry.n - 1]
    psi = 2 * math.pi / 11
    theta = math.radians(180.0)
    assert last.pin_x_mm[0, 0] == pytest.approx(30 * math.cos(psi) + 0.005 * math.cos(psi + math.pi / 2 + theta))


def test_every_example_file_parses_and_expands():
    files = sorted(EXAMPLES.glob("*.toml"))
    assert len(files) >= 4
    for f in files:
        for spec in load_sweep_files(f):
            assert 1 <= len(spec.axes) <= 2
            assert expand(spec).geometry.n == spec.n_points


@pytest.mark.parametrize("text, key, words", [
    ('name = "x"\nbogus = 1\n[[axis]]\nparameter = "Fp"\nstart = 0\nstop = 1\nstep = 1\n', "bogus", "unknown key"),
    ('name = "x"\n', "axis", "one or two"),
    (GOOD.replace('"Fp"', '"Fq"'), "axis[1].parameter", "unknown parameter"),
    (GOOD.replace("step = 0.001", "step = -0.001"), "axis[1].step", "flip its sign"),
    (GOOD.replace("step = 0.001", "step = 0"), "axis[1].step", "must not be 0"),
    (GOOD.replace("start = -0.002", 'start = "a"'), "axis[1].start", "must be a number"),
    (GOOD.replace("stop = 0.002\n", ""), "axis[1].stop", "missing"),
    (GOOD + "pins = [1]\n", "axis[1].pins", "not per pin"),
    (GOOD.replace('"Fp"', '"A_Rrp"') + "pins = [12]\n", "axis[1].pins", "not in 1..11"),
    (GOOD.replace('"Fp"', '"Re"'), "axis[1].start", ">= 0"),
    (GOOD + GOOD.split('name = "fp"')[1] + GOOD.split('name = "fp"')[1], "axis", "one or two"),
    (GOOD + GOOD.split('name = "fp"')[1], "axis[2]", "already set by axis[1]"),
    ('name = "x"\n[base]\ndesign = { nc = 10, Rp = 30.0, Rrp = 3.0, e = -1.1 }\n' + GOOD.split('name = "fp"')[1],
     "base.design", "positive"),
    ('name = "x"\n[base]\nmodification = { dRp = 0.0, dRrp = 8.0 }\n' + GOOD.split('name = "fp"')[1],
     "base.modification", "undercut"),
    ('name = "x"\n[base]\nerrors = { A_Rrp = [0.0, 0.0] }\n' + GOOD.split('name = "fp"')[1],
     "base.errors.A_Rrp", "11 entries"),
    ('name = "x y"\n' + GOOD.split('name = "fp"')[1], "name", "identifier"),
    (GOOD.split('name = "fp"')[1], "name", "missing: a sweep needs a name"),
    ('name = "x"\n[[axis]]\nname = "a"\ncount = 3\nset = [{ parameter = "Fp", start = 0.0, step = 0.001, stop = 0.004 }]\n',
     "axis[1].set[1].stop", "gives 5 points but the axis has 3"),
])
def test_bad_sweep_files_name_the_file_and_the_key(tmp_path, text, key, words):
    path = _write(tmp_path, text)
    with pytest.raises(SweepError) as info:
        load_sweep_file(path)
    assert info.value.source == str(path)
    assert info.value.key.startswith(key), str(info.value)
    assert words in str(info.value)


def test_unreadable_files_are_named(tmp_path):
    with pytest.raises(SweepError, match="not found"):
        load_sweep_file(tmp_path / "missing.toml")
    with pytest.raises(SweepError, match=r"\(syntax\): invalid TOML"):
        load_sweep_file(_write(tmp_path, "name = \n"))


def test_a_point_that_is_not_a_reducer_is_refused_before_any_work(tmp_path):
    text = GOOD.replace('"Fp"', '"dRrp"').replace("start = -0.002", "start = 0.0").replace(
        "stop = 0.002", "stop = 9.0").replace("step = 0.001", "step = 3.0")
    spec = load_sweep_file(_write(tmp_path, text))
    with pytest.raises(SweepError, match="undercut"):
        expand(spec)


def test_cli_bad_file_exits_2_and_writes_nothing(tmp_path):
    path = _write(tmp_path, GOOD.replace("step = 0.001", "step = -0.001"))
    lake_dir = tmp_path / "lake"
    result = CliRunner().invoke(app, ["sensitivity", "--sweep", str(path), "--lake", str(lake_dir)])
    assert result.exit_code == 2
    assert str(path) in result.output and "axis[1].step" in result.output
    assert Lake(lake_dir).runs().height == 0


def test_cli_rejects_bad_options_with_their_names(tmp_path):
    runner = CliRunner()
    lake = ["--lake", str(tmp_path / "lake")]
    cases = [
        (["sensitivity", *lake], "nothing to do"),
        (["sensitivity", "--thesis", "nope", *lake], "--thesis"),
        (["sensitivity", "--thesis", "pitch_error", "--step-deg", "0", *lake], "--step-deg"),
        (["sensitivity", "--thesis", "pitch_error", "--solver", "fsolve", *lake], "--solver"),
        (["sensitivity", "--run", "no-such-run", *lake], "no-such-run"),
        (["sensitivity", "--contribution", "no-such-run", *lake], "no-such-run"),
    ]
    for args, words in cases:
        result = runner.invoke(app, args)
        assert result.exit_code == 2, (args, result.output)
        assert words in result.output
    assert Lake(tmp_path / "lake").runs().height == 0


def test_cli_list_names_every_sweep_and_parameter():
    result = CliRunner().invoke(app, ["sensitivity", "--list"])
    assert result.exit_code == 0
    for name in THESIS_DEFINITIONS:
        assert name in result.output
    assert "Re_theta_deg" in result.output and "Table 3-7" in result.output


def test_parse_sweep_accepts_a_dict_like_the_file():
    spec = parse_sweep({"name": "d", "axis": [{"parameter": "A_A", "start": 0.0, "stop": 0.002, "step": 0.001}]})
    assert spec.n_points == 3 and spec.base.modification.dRrp == 0.0 and spec.base.input["step_deg"] == 1.0


def test_cli_table_counts_the_interfering_points_it_leaves_out(tmp_path):
    """Pins larger than the nominal ones on an unmodified profile overlap the disk: every point but the base."""
    path = _write(tmp_path, 'name = "big_pins"\n[[axis]]\nparameter = "pin_radius"\nstart = 3.0\nstop = 3.003\n'
                            'step = 0.001\n')
    result = CliRunner().invoke(app, ["sensitivity", "--sweep", str(path), "--step-deg", "30",
                                      "--lake", str(tmp_path / "lake")])
    assert result.exit_code == 0, result.output
    assert "4 (3 interfering, left out)" in result.output
