"""Sensitivity sweeps of the assembly errors (docs/assemblies.md): slopes against `cyclo analyze`,
the one-disk twin and its verdicts, bad assembly sweeps, the bundled two-disk sweep file."""
from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake
from pipelines.jobs.sensitivity.points import expand
from pipelines.jobs.sensitivity.queries import run_query
from pipelines.jobs.sensitivity.run import run_sweeps
from pipelines.jobs.sensitivity.spec import SweepError, load_sweep_files, parse_sweep, parse_sweeps

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "data" / "examples" / "cases" / "two_disk_output_pins.json"
BUNDLED = ROOT / "data" / "examples" / "sweeps" / "two_disk_new_errors.toml"
ARCSEC = 180 / math.pi * 3600
runner = CliRunner()


def _analyze(case: dict, path: Path) -> dict:
    path.write_text(json.dumps(case))
    result = runner.invoke(app, ["analyze", "--case", str(path), "--json", "--step-deg", "2"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def _moved(case: dict, parameter: str, disks, pins, h: float) -> dict:
    """The case with ``h`` added to the error on the disks / output pins / holes given (1-based)."""
    c = copy.deepcopy(case)
    if parameter in ("D_A", "Fp", "A_A", "crank_phase_error_rad"):
        for d in disks:
            entry = c["errors"]["disk"][d - 1]
            entry[parameter] = entry.get(parameter, 0.0) + h
    elif parameter in ("A_Rw", "A_Tw", "A_rw"):
        for m in pins:
            c["output"]["errors"][parameter][m - 1] += h
    else:
        for d in disks:
            for m in pins:
                c["output"]["errors"][parameter][d - 1][m - 1] += h
    return c


@pytest.mark.parametrize("parameter, disks, pins, h, per", [
    ("A_Th", [2], None, 0.001, 1e-3),                 # ″/µm
    ("crank_phase_error_rad", [2], None, 0.0002, 1e-3),  # ″/mrad
    ("A_rw", None, [3], 0.002, 1e-3),
    ("A_Rh", [1], [2, 5], -0.001, 1e-3),
    ("A_A", [1], None, 0.001, 1e-3),
])
def test_a_sweep_of_an_assembly_error_is_the_finite_difference_of_cyclo_analyze(tmp_path, parameter, disks, pins, h,
                                                                                 per):
    axis = {"parameter": parameter, "add": True, "start": 0.0, "stop": h, "step": h}
    if disks is not None:
        axis["disks"] = disks
    if pins is not None:
        axis["pins"] = pins
    spec = parse_sweep({"name": "fd", "base": {"case": str(CASE), "input": {"step_deg": 2.0}}, "axis": [axis]})
    lake = Lake(tmp_path / "lake")
    rid = run_sweeps(lake, [spec], progress=False, threads=1)
    fit = run_query(lake, "sensitivity", run_id=rid).filter(side="all").row(0, named=True)
    case = json.loads(CASE.read_text())
    n_disks, nw = case["design"]["disks"], case["output"]["nw"]
    base = _analyze(case, tmp_path / "base.json")
    moved = _analyze(_moved(case, parameter, disks or range(1, n_disks + 1), pins or range(1, nw + 1), h),
                     tmp_path / "moved.json")
    suffix = "mrad" if parameter == "crank_phase_error_rad" else "um"
    for key, response in (("ke", "max_ke_arcsec"), ("backlash", "max_backlash_arcsec")):
        expected = (moved[response] - base[response]) / (h / per)
        assert fit[f"slope_{key}_arcsec_per_{suffix}"] == pytest.approx(expected, abs=1e-6), key
    assert fit["n_points"] == 2 and fit["n_interfering"] == 0


def _one_disk_rows(tmp_path, names):
    specs = [s for s in load_sweep_files(BUNDLED) if s.name in names]
    assert len(specs) == len(names)
    lake = Lake(tmp_path / "lake")
    rid = run_sweeps(lake, specs, progress=False, threads=1)
    return lake, rid, {r["sweep_name"]: r for r in run_query(lake, "sensitivity_one_disk", run_id=rid).iter_rows(named=True)}


def test_disk_2_sets_both_ends_so_disk_1_backlash_slopes_vanish_and_relative_rotations_add(tmp_path):
    _, _, rows = _one_disk_rows(tmp_path, ["A_A_disk1", "A_Th_disk1", "crank_phase_disk2"])
    a = rows["A_A_disk1"]
    assert a["one_disk_sweep"] == "A_A_disk1-one-disk" and a["slope_unit"] == "″/µm"
    assert a["slope_backlash"] == 0.0 and abs(a["slope_backlash_one_disk"]) > 5  # disk 2 sets both ends
    assert a["verdict_backlash"] == "cancels"
    th = rows["A_Th_disk1"]  # a tangential hole shift turns disk 1 against disk 2: 1 µm / Rw of KE
    assert abs(th["slope_ke"]) == pytest.approx(1e-3 / 18.0 * ARCSEC, rel=1e-3)
    assert abs(th["slope_ke_one_disk"]) < 0.1 and th["verdict_ke"] == "adds"
    ph = rows["crank_phase_disk2"]  # a phase error shifts disk 2 by ε/nc against disk 1
    assert ph["slope_unit"] == "″/mrad"
    assert abs(ph["slope_ke"]) == pytest.approx(1e-3 / 10 * ARCSEC, rel=0.05)
    assert abs(ph["slope_ke_one_disk"]) < 0.5 and ph["verdict_ke"] == "adds"


def test_the_twin_is_disk_1_alone_with_the_same_output_pins(tmp_path):
    spec = next(s for s in load_sweep_files(BUNDLED) if s.name == "A_rh_disk2")
    from pipelines.jobs.sensitivity.spec import one_disk_twin

    twin = one_disk_twin(spec)
    assert twin.assembly.disks == 1 and twin.one_disk_of == "A_rh_disk2"
    np.testing.assert_array_equal(twin.assembly.errors["A_rh"], spec.assembly.errors["A_rh"][:1])
    np.testing.assert_array_equal(twin.assembly.errors["A_rw"], spec.assembly.errors["A_rw"])
    g = expand(twin).geometry
    assert g.disks == 1 and g.n == 5
    # the twin's base point is the example's disk 1 alone: the same as cyclo analyze of that case
    case = json.loads(CASE.read_text())
    case["design"]["disks"] = 1
    case["errors"]["disk"] = case["errors"]["disk"][:1]
    for k in ("A_Rh", "A_Th", "A_rh"):
        case["output"]["errors"][k] = case["output"]["errors"][k][:1]
    from engine.assembly_batch import evaluate_assemblies
    from engine.casefile import parse_case
    from pipelines.jobs.sensitivity.assembly import take

    grid = np.arange(0.0, 361.0)
    mid = evaluate_assemblies(take(g, slice(2, 3)), grid)
    ref = evaluate_assemblies(parse_case(case).assembly, grid)
    assert mid["max_backlash_arcsec"][0] == ref["max_backlash_arcsec"][0]


def test_the_bundled_file_sweeps_every_new_error():
    specs = load_sweep_files(BUNDLED)
    from engine.errors import ASSEMBLY_ERRORS

    swept = {(t.parameter, t.disks) for s in specs for a in s.axes for t in a.targets}
    for name, e in ASSEMBLY_ERRORS.items():
        if e.scope == "disk":
            assert {(name, (1,)), (name, (2,))} <= swept, name
        elif e.scope == "hole":
            assert {(name, (1,)), (name, (2,))} <= swept, name
        elif e.scope == "output_pin":
            assert (name, None) in swept, name
    assert all(s.compare_one_disk and s.assembly.disks == 2 and s.assembly.nw == 8 for s in specs)


GOOD_AXIS = {"parameter": "A_Th", "disks": [1], "start": 0.0, "stop": 0.001, "step": 0.001}


@pytest.mark.parametrize("sweep, key, words", [
    ({"name": "x", "axis": [GOOD_AXIS]}, "axis[1].parameter", "assembly error"),
    ({"name": "x", "base": {"case": str(CASE), "output": None}, "axis": [GOOD_AXIS]}, "", ""),
    ({"name": "x", "base": {"case": str(CASE)}, "axis": [{**GOOD_AXIS, "disks": [3]}]}, "axis[1].disks", "not in 1..2"),
    ({"name": "x", "base": {"case": str(CASE)}, "axis": [{**GOOD_AXIS, "pins": [9]}]}, "axis[1].pins", "hole 9"),
    ({"name": "x", "base": {"case": str(CASE)}, "axis": [{**GOOD_AXIS, "parameter": "A_rw"}]}, "axis[1].disks",
     "not set per disk"),
    ({"name": "x", "base": {"case": str(CASE)}, "axis": [{**GOOD_AXIS, "add": "yes"}]}, "axis[1].add", "true or false"),
    ({"name": "x", "base": {"case": "nowhere.json"}, "axis": [GOOD_AXIS]}, "base.case", "not found"),
    ({"name": "x", "compare_one_disk": True, "axis": [{"parameter": "Fp", "start": 0, "stop": 1e-3, "step": 1e-3}]},
     "compare_one_disk", "assembly base"),
    ({"name": "x", "base": {"case": str(CASE)}, "axis": [GOOD_AXIS, {**GOOD_AXIS, "pins": [1]}]}, "axis[2]",
     "A_Th of disk 1 of hole 1, already set by axis[1]"),
])
def test_bad_assembly_sweeps_name_the_key(sweep, key, words):
    if not key:  # an inline `output = ...` that is not a table
        sweep = {**sweep, "base": {"case": str(CASE), "output": 3}}
        key, words = "base.output", "must be a table"
    with pytest.raises(SweepError) as info:
        parse_sweep(sweep)
    assert info.value.key.startswith(key), str(info.value)
    assert words in str(info.value)


def test_errors_inside_a_sweep_table_name_the_table():
    raw = {"base": {"case": str(CASE)}, "sweep": [{"name": "a", "axis": [GOOD_AXIS]},
                                                  {"name": "b", "axis": [{**GOOD_AXIS, "step": 0}]}]}
    with pytest.raises(SweepError) as info:
        parse_sweeps(raw)
    assert info.value.key == "sweep[2].axis[1].step"
    with pytest.raises(SweepError, match="used twice"):
        parse_sweeps({**raw, "sweep": [raw["sweep"][0], raw["sweep"][0]]})


def test_cli_prints_the_two_disks_vs_one_disk_table(tmp_path):
    text = BUNDLED.read_text().replace('case = "../cases/two_disk_output_pins.json"',
                                       f'case = "{CASE}"\ninput = {{ step_deg = 5.0 }}')
    sweeps = text.split("\n[[sweep]]")
    path = tmp_path / "two.toml"
    path.write_text(sweeps[0] + "\n[[sweep]]" + sweeps[1])
    result = runner.invoke(app, ["sensitivity", "--sweep", str(path), "--lake", str(tmp_path / "lake"),
                                 "--report", str(tmp_path / "report")])
    assert result.exit_code == 0, result.output
    assert "Two disks vs disk 1 alone" in result.output and "ΔD_A[disk 1]" in result.output
    page = (tmp_path / "report" / "sensitivity.html").read_text()
    assert "Two disks against disk 1 alone" in page and "<td>ΔD_A[disk 1]</td>" in page
    out = runner.invoke(app, ["sensitivity", "--sweep", str(path), "--lake", str(tmp_path / "lake"), "--json"])
    row = json.loads(out.stdout)["runs"][0]["one_disk"][0]
    assert row["sweep_name"] == "D_A_disk1" and row["one_disk_sweep"] == "D_A_disk1-one-disk"
    assert row["slope_backlash"] == 0.0 and row["verdict_backlash"] == "cancels"


def test_added_values_keep_each_pins_own_base_and_re_stays_nonnegative():
    base = [0.001 * (i + 1) for i in range(11)]
    added = expand(parse_sweep({"name": "x", "base": {"errors": {"A_Rrp": base}},
                                "axis": [{"parameter": "A_Rrp", "add": True, "start": -0.001, "stop": 0.001,
                                          "step": 0.001}]}))
    set_ = expand(parse_sweep({"name": "x", "base": {"errors": {"A_Rrp": base}},
                               "axis": [{"parameter": "A_Rrp", "start": -0.001, "stop": 0.001, "step": 0.001}]}))
    np.testing.assert_allclose(added.geometry.pin_radius_mm[0], 3.0 + np.array(base) - 0.001, atol=1e-15)
    np.testing.assert_allclose(set_.geometry.pin_radius_mm[0], np.full(11, 3.0 - 0.001), atol=1e-15)
    assert added.table.column("target")[0].as_py() == "ΔA_Rrp" and added.table.column("base_value")[0].as_py() == 0.0
    bad = parse_sweep({"name": "x", "base": {"errors": {"Re": [0.001] * 11}},
                       "axis": [{"parameter": "Re", "add": True, "start": -0.002, "stop": 0.0, "step": 0.001}]})
    with pytest.raises(SweepError, match=r"axis\[1\]\.start: .*Re \(base \+ added value\) must stay >= 0"):
        expand(bad)


@given(parameter=st.sampled_from(["A_rh", "A_rw", "crank_phase_error_rad", "A_A"]),
       disks=st.one_of(st.none(), st.lists(st.integers(1, 2), min_size=1, max_size=2, unique=True)),
       pins=st.one_of(st.none(), st.lists(st.integers(1, 8), min_size=1, max_size=8, unique=True)),
       add=st.booleans(), value=st.floats(-0.002, 0.002))
@settings(max_examples=40, deadline=None)
def test_an_axis_sets_exactly_the_disks_and_pins_it_names(parameter, disks, pins, add, value):
    raw = json.loads(CASE.read_text())
    axis = {"parameter": parameter, "add": add, "start": value, "stop": value, "step": 0.001}
    per_disk, per_pin = parameter in ("A_rh", "crank_phase_error_rad", "A_A"), parameter in ("A_rh", "A_rw")
    if disks is not None and per_disk:
        axis["disks"] = disks
    if pins is not None and per_pin:
        axis["pins"] = pins
    g = expand(parse_sweep({"name": "x", "base": {"case": str(CASE)}, "axis": [axis]})).geometry
    d_sel = [d - 1 for d in (axis.get("disks") or [1, 2])]
    m_sel = [m - 1 for m in (axis.get("pins") or range(1, 9))]
    if parameter == "A_rh":
        base, got = np.asarray(raw["output"]["errors"]["A_rh"]), g.hole_radius_mm[0] - 4.11
        mask = np.zeros((2, 8), bool)
        mask[np.ix_(d_sel, m_sel)] = True
    elif parameter == "A_rw":
        base, got = np.asarray(raw["output"]["errors"]["A_rw"]), g.output_pin_radius_mm[0] - 3.0
        mask = np.isin(np.arange(8), m_sel)
    elif parameter == "A_A":
        base, got = np.array([d["A_A"] for d in raw["errors"]["disk"]]), g.crank_eccentricity_mm[0] - 1.1
        mask = np.isin(np.arange(2), d_sel)
    else:
        base = np.array([d["crank_phase_error_rad"] for d in raw["errors"]["disk"]])
        got = g.crank_offset_rad[0] - np.array([0.0, math.pi])
        mask = np.isin(np.arange(2), d_sel)
    expected = np.where(mask, base + value if add else value, base)
    np.testing.assert_allclose(got, expected, atol=1e-12)
