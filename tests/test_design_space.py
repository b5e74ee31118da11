"""The design space: impossible disks (looped trochoid, no material, undercut) are refused by every command,
with the condition and the field named, and the valid set is monotone in e, Rrp (rg) and nc."""
from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from conftest import REFERENCE
from engine.geometry import (Design, GeometryError, Modification, check_design_space, geometry_from_errors,
                             min_convex_curvature_radius)
from engine.profile_numba import trochoid
from pipelines.cli import app
from pipelines.settings.config import ConfigError, load_config
from pipelines.jobs.optimize.config import load_optimize_config

runner = CliRunner()
MOD = Modification(0.02, 0.03)


def _valid(nc, Rp, Rrp, e, dRp=0.0, dRrp=0.0) -> bool:
    try:
        check_design_space(Design(nc, Rp, Rrp, e), Modification(dRp, dRrp))
    except GeometryError:
        return False
    return True


def _self_intersects(Rg: float, eg: float, nc: int, n: int = 4000) -> bool:
    """Independent of K1: the pin-centre curve, sampled over two teeth, crosses itself (a loop) or has a
    cusp (its tangent reverses)."""
    pts = np.array([trochoid(phi, Rg, eg, nc)[:4] for phi in np.linspace(-2 * np.pi, 2 * np.pi, n)])
    d = pts[:, 2:4]
    turn = np.sign(np.einsum("ij,ij->i", d[1:], d[:-1]))
    return bool((turn < 0).any()) or _polyline_crosses(pts[:, :2])


def _polyline_crosses(p: np.ndarray) -> bool:
    a, b = p[:-1], p[1:]
    for i in range(len(a) - 2):
        c, d = a[i + 2:], b[i + 2:]
        r, s = b[i] - a[i], d - c
        den = r[0] * s[:, 1] - r[1] * s[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((c[:, 0] - a[i, 0]) * s[:, 1] - (c[:, 1] - a[i, 1]) * s[:, 0]) / den
            u = ((c[:, 0] - a[i, 0]) * r[1] - (c[:, 1] - a[i, 1]) * r[0]) / den
        if np.any((t > 0) & (t < 1) & (u > 0) & (u < 1)):
            return True
    return False


@pytest.mark.parametrize("e", [10.0, 15.0, 20.0, 29.0])
def test_looped_trochoid__sample_refuses_naming_design_e_and_k1(tmp_path, e):
    r = runner.invoke(app, ["sample", "--samples", "2", "--lake", str(tmp_path / "lake"), "--set", f"design.e={e}"])
    assert r.exit_code == 2
    msg = r.stderr.strip()
    assert msg.startswith("error: [design] e: K1 = ") and f"{e * 11 / 30.02:.4f} >= 1" in msg and "curtate" in msg
    assert not (tmp_path / "lake" / "runs").exists()


def test_looped_trochoid__analyze_refuses_the_case_file(tmp_path):
    case = json.loads((REFERENCE / "cases" / "table2-3_set1.json").read_text())
    case["design"]["e"] = 12.0
    f = tmp_path / "looped.json"
    f.write_text(json.dumps(case))
    r = runner.invoke(app, ["analyze", "--case", str(f)])
    assert r.exit_code == 2 and "design.e" in r.stderr and "K1" in r.stderr and str(f) in r.stderr


def test_looped_trochoid__evaluate_and_optimize_refuse(tmp_path):
    lake = tmp_path / "lake"
    r = runner.invoke(app, ["sample", "--samples", "2", "--lake", str(lake), "--json"])
    run = json.loads(r.stdout)["run_id"]
    r = runner.invoke(app, ["evaluate", run, "--lake", str(lake), "--set", "design.e=10"])
    assert r.exit_code == 2 and "[design] e: K1" in r.stderr
    cfg = tmp_path / "c.toml"
    cfg.write_text("[design]\ne = 10.0\n")
    with pytest.raises(ConfigError, match=r"c\.toml: \[design\] e: K1 = .* >= 1"):
        load_optimize_config(cfg)


def test_nc_200__blames_e_with_the_pin_count_and_names_the_file(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[design]\nnc = 200\n")
    with pytest.raises(ConfigError) as exc:
        load_config(cfg)
    assert str(exc.value).startswith(f"{cfg}: [design] e: K1 = ") and "np = nc + 1 = 201" in str(exc.value)


def test_no_material_and_undercut_name_their_field():
    with pytest.raises(GeometryError, match="no disk material") as exc:
        check_design_space(Design(10, 30.0, 29.0, 1.9))
    assert exc.value.field == "design.Rrp"
    rho = float(min_convex_curvature_radius(30.0, 1.1, 10)[0])
    with pytest.raises(GeometryError, match="undercut") as exc:
        check_design_space(Design(10, 30.0, rho - 0.01, 1.1), Modification(0.0, 0.02))
    assert exc.value.field == "modification.dRrp"
    with pytest.raises(GeometryError, match="undercut") as exc:
        check_design_space(Design(10, 30.0, rho + 0.01, 1.1))
    assert exc.value.field == "design.Rrp"


@pytest.mark.parametrize("nc", [6, 10, 24])
@pytest.mark.parametrize("k1", [0.5, 0.9, 0.99, 1.01, 1.5, 3.0])
def test_curtate_condition_agrees_with_a_self_intersection_test(nc, k1):
    """K1 < 1 exactly when the pin-centre curve neither loops nor has a cusp (sampled geometry)."""
    Rg = 30.0
    assert _self_intersects(Rg, k1 * Rg / (nc + 1), nc) == (k1 >= 1)


def test_the_thesis_design_and_the_old_refusals_stand():
    assert _valid(10, 30.0, 3.0, 1.1, 0.02, 0.03)
    for e in (4.0, 6.0):
        assert not _valid(10, 30.0, 3.0, e, 0.02, 0.03)
    for e in np.arange(10.0, 29.5, 1.0):  # accepted before: the looped trochoid
        assert not _valid(10, 30.0, 3.0, float(e), 0.02, 0.03)


_base = st.tuples(st.integers(3, 40), st.floats(10.0, 80.0), st.floats(0.01, 0.3), st.floats(0.001, 0.2),
                  st.floats(-0.05, 0.05), st.floats(-0.05, 0.05))


@settings(max_examples=150, deadline=None)
@given(_base, st.floats(0.05, 1.5), st.floats(1.0, 3.0))
def test_monotone_in_e(base, k1, grow):
    """Along e through undercut, K1 = 1 and beyond (the old check let e > Rg/np through again)."""
    nc, Rp, rrp, _, dRp, dRrp = base
    e1 = k1 * Rp / (nc + 1)
    if not _valid(nc, Rp, rrp * Rp, e1, dRp, dRrp):
        assert not _valid(nc, Rp, rrp * Rp, min(e1 * grow, 0.999 * Rp), dRp, dRrp)


@settings(max_examples=150, deadline=None)
@given(_base, st.floats(1.0, 3.0))
def test_monotone_in_pin_radius(base, grow):
    nc, Rp, rrp, ef, dRp, dRrp = base
    e = ef * Rp / (nc + 1) * 5
    if not _valid(nc, Rp, rrp * Rp, min(e, 0.999 * Rp), dRp, dRrp):
        assert not _valid(nc, Rp, min(rrp * grow, 0.999) * Rp, min(e, 0.999 * Rp), dRp, dRrp)


@settings(max_examples=100, deadline=None)
@given(_base, st.integers(1, 30))
def test_monotone_in_teeth(base, more):
    nc, Rp, rrp, ef, dRp, dRrp = base
    e = min(ef * Rp / (nc + 1) * 5, 0.999 * Rp)
    if not _valid(nc, Rp, rrp * Rp, e, dRp, dRrp):
        assert not _valid(nc + more, Rp, rrp * Rp, e, dRp, dRrp)


def test_measured_geometry_with_a_looped_profile_is_refused():
    g = geometry_from_errors(Design(10, 30.0, 3.0, 2.0), MOD, D_A=1.0)  # eg = 3.0: K1 = 1.1
    with pytest.raises(GeometryError, match="K1") as exc:
        g.validate()
    assert exc.value.field == "profile_eg_mm"
