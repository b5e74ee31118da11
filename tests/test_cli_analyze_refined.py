"""cyclo analyze prints the suprema over the continuous input angle beside the grid's maxima."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from engine.analysis import analyze, input_grid_deg
from engine.assembly import analyze_assembly
from engine.casefile import load_case
from pipelines.cli import app

CASES = Path(__file__).resolve().parents[1] / "data/examples/cases"
runner = CliRunner()


def records(*args):
    r = runner.invoke(app, ["analyze", *map(str, args), "--json"])
    assert r.exit_code == 0, r.output
    return [json.loads(line) for line in r.stdout.splitlines()]


@pytest.mark.parametrize("name", ["appendix1_set1", "table2-3_set1", "two_disk_output_pins"])
def test_refined_maxima_are_the_suprema_a_dense_scan_approaches(name):
    """Refined ≥ the case's 1° grid and ≥ a 0.01° scan (less 1e-4″), and above the scan by no more than
    the curve moves between two of its angles (the most a peak between them can rise)."""
    path = CASES / f"{name}.json"
    (rec,) = records("--case", path)
    ref = rec["refined"]
    assert ref["max_ke_arcsec"] >= rec["max_ke_arcsec"] - 1e-9
    assert ref["max_backlash_arcsec"] >= rec["max_backlash_arcsec"] - 1e-9
    case = load_case(path)
    dense = input_grid_deg(0.0, 360.0, 0.01)
    a = analyze(case.geometry, dense) if case.assembly is None else analyze_assembly(case.assembly, dense)
    slack = {"max_ke_arcsec": 2 * np.nanmax(np.abs(np.diff(a.lag_arcsec))),
             "max_backlash_arcsec": np.nanmax(np.abs(np.diff(a.backlash_arcsec)))}
    for key in ("max_ke_arcsec", "max_backlash_arcsec"):
        assert getattr(a, key) - 1e-4 <= ref[key] <= getattr(a, key) + slack[key], (key, slack[key])
    assert ref["min_clearance_mm"] <= float(np.nanmin(a.min_clearance_mm)) + 1e-7  # the stated tolerance, mm


def test_maxima_grid_leaves_the_suprema_out_and_a_bad_value_is_exit_2():
    (rec,) = records("--case", CASES / "appendix1_set1.json", "--maxima", "grid")
    assert "refined" not in rec and rec["max_ke_arcsec"] > 0
    text = runner.invoke(app, ["analyze", "--case", str(CASES / "appendix1_set1.json")]).stdout
    assert "over every angle    : max KE 273.380 arcsec" in text
    bad = runner.invoke(app, ["analyze", "--case", str(CASES / "appendix1_set1.json"), "--maxima", "dense"])
    assert bad.exit_code == 2 and "--maxima" in bad.output
