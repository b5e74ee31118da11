"""pipelines.model.reducer.Reducer: the one dispatch over the reducer kind answers as the engine's own
function of that kind does (bit for bit), for one disk and for an assembly with output pins."""
from pathlib import Path

import numpy as np
import pytest

from engine.analysis import analyze
from engine.assembly import analyze_assembly
from engine.casefile import load_case
from pipelines.model.reducer import Reducer

CASES = Path(__file__).resolve().parents[1] / "data" / "examples" / "cases"


def _reducer(name: str) -> tuple:
    c = load_case(CASES / name)
    return c, Reducer.of(c.geometry, c.assembly, c.profiles if c.assembly is not None else c.profile)


def test_one_disk_is_the_engine_single_disk():
    c, r = _reducer("appendix1_set1.json")
    grid = np.arange(0.0, 361.0, 5.0)
    got, want = r.analyze(grid, "exact"), analyze(c.geometry, grid, "exact")
    assert got.lag_arcsec.tobytes() == want.lag_arcsec.tobytes()
    assert (r.is_one_disk, r.disks, r.profile_model) == (True, 1, "parametric")
    assert r.summary() is None and r.limits(got) is None
    assert r.disk_geometries() == [c.geometry] and r.case_profiles() == {}
    case = {"errors": {"D_A": 0.01}}
    assert r.case_disk_errors(case) == [case["errors"]]


def test_an_assembly_is_the_engine_assembly():
    c, r = _reducer("two_disk_output_pins.json")
    grid = np.arange(0.0, 361.0, 10.0)
    got, want = r.analyze(grid, "exact"), analyze_assembly(c.assembly, grid, "exact")
    assert got.lag_arcsec.tobytes() == want.lag_arcsec.tobytes()
    assert (r.is_one_disk, r.disks) == (False, c.assembly.disks)
    summary = r.summary(r.limits(got))
    assert summary["disks"] == c.assembly.disks and summary["nw"] == c.assembly.nw
    assert set(summary["limits"]) >= {"backlash", "ke"}
    assert len(r.disk_geometries()) == c.assembly.disks
    sup = r.suprema(0.0, 360.0, 10.0, "exact")
    assert sup["max_backlash_arcsec"] >= got.max_backlash_arcsec - 1e-9  # a supremum is at least the grid's


def test_traced_disks_and_their_case_keys():
    c, r = _reducer("two_disk_output_pins.json")
    teeth = [np.zeros((3, 2)) for _ in range(c.design.nc)]
    traced = Reducer.of(c.geometry, c.assembly, None, {2: teeth})
    assert traced.trace_of(1) is None and traced.trace_of(2) is teeth
    assert traced.case_profiles()["profiles"][0] is None and len(traced.case_profiles()["profiles"][1]["teeth"]) == 10
    one = Reducer.of(c.geometry, None, None, {1: teeth})
    assert set(one.case_profiles()) == {"profile"}
    with pytest.raises(ValueError, match="one per disk"):
        Reducer.of(c.geometry, c.assembly, [None])
