"""Grid-free maxima (engine.maxima) against grids, dense scans and the limit decision."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from engine.analysis import input_grid_deg
from engine.batch import evaluate
from engine.geometry import Design, Modification, geometry_from_errors
from engine.maxima import maxima

DESIGN = Design(10, 30.0, 3.0, 1.1)
MODIFICATION = Modification(0.02, 0.03)
#: thesis Table 4-3 zones (class 1 set 1), mm: A_Rrp, A_Rp, Re, D_A, Fp, A_A
THESIS_ZONES_MM = (0.0025, 0.0015, 0.0015, 0.0122, 0.0167, 0.0043)
TOL_ARCSEC = 1e-4
SETTINGS = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def random_reducers(seed: int, scale: float, n: int):
    """n reducers with errors ~ Normal(0, scale·TZ/6) (Re = |·|, direction uniform), as the sampler draws."""
    rng = np.random.default_rng(seed)
    a_rrp, a_rp, re, d_a, fp, a_a = (scale * z / 6.0 for z in THESIS_ZONES_MM)
    np_ = DESIGN.np
    return geometry_from_errors(
        DESIGN, MODIFICATION, n=n,
        A_Rrp=rng.normal(0, a_rrp, (n, np_)), A_Rp=rng.normal(0, a_rp, (n, np_)),
        Re=np.abs(rng.normal(0, re, (n, np_))), Re_theta=rng.uniform(0, 2 * np.pi, (n, np_)),
        D_A=rng.normal(0, d_a, n), Fp=rng.normal(0, fp, n), A_A=rng.normal(0, a_a, n),
    )


@SETTINGS
@given(seed=st.integers(0, 2**31), scale=st.sampled_from([1.0, 3.0]))
def test_refined_maxima_are_at_least_every_grid_value(seed, scale):
    g = random_reducers(seed, scale, 3)
    r = maxima(g)
    e = evaluate(g, input_grid_deg(0.0, 360.0, 1.0))
    assert not r["is_bounded_only"].any()
    ok = ~e["is_interfering"]
    assert np.all(r["max_ke_arcsec"][ok] >= e["max_ke_arcsec"][ok] - TOL_ARCSEC)
    assert np.all(r["max_backlash_arcsec"][ok] >= e["max_backlash_arcsec"][ok] - TOL_ARCSEC)
    assert np.all(r["min_clearance_mm"] <= e["min_clearance_mm"] + 1e-7)
    # every interference a grid finds is found; the bounds bracket the values
    assert np.all(r["is_interfering"][e["is_interfering"]])
    assert np.all(r["max_ke_bound_arcsec"][ok] >= r["max_ke_arcsec"][ok])
    assert np.all(np.isinf(r["max_backlash_bound_arcsec"][r["is_interfering"]]))
    assert np.all(r["min_clearance_bound_mm"] <= r["min_clearance_mm"])


@pytest.mark.parametrize("scale", [1.0, 3.0])
def test_refined_maxima_equal_a_dense_scan(scale):
    start, stop = 10.0, 60.0  # spans a contact change of both lag and lead pins
    g = random_reducers(11 + int(scale), scale, 4)
    r = maxima(g, start, stop)
    e = evaluate(g, input_grid_deg(start, stop, 0.01))
    for key in ("max_ke_arcsec", "max_backlash_arcsec"):
        ok = np.isfinite(e[key])
        diff = r[key][ok] - e[key][ok]
        assert np.all(diff >= -TOL_ARCSEC), key  # a supremum is never below a scan
        # where interference begins δ− runs to 0 at ~10″/°, so a scan there is off by more
        clean = ok & ~e["is_interfering"]
        assert clean.any()
        assert np.all(r[key][clean] - e[key][clean] <= 0.01), key
    assert np.allclose(r["min_clearance_mm"], e["min_clearance_mm"], atol=1e-6)
    assert np.array_equal(r["is_interfering"], e["is_interfering"])
    # the argmax angles reproduce the maxima
    bl_at = evaluate(g[0], [r["backlash_argmax_deg"][0]])["max_backlash_arcsec"][0]
    assert bl_at == pytest.approx(r["max_backlash_arcsec"][0], abs=1e-9)


def _between(values) -> float:
    """A limit midway between the two middle values (none within tolerance of it)."""
    v = np.sort(values[np.isfinite(values)])
    if v.size < 2:
        return float(v[0]) + 1.0 if v.size else 100.0
    k = v.size // 2
    return float(0.5 * (v[k - 1] + v[k])) if v[k] - v[k - 1] > 0.01 else float(v[k]) + 0.005


@SETTINGS
@given(seed=st.integers(0, 2**31), scale=st.sampled_from([1.0, 3.0]))
def test_early_exit_decides_like_the_full_computation(seed, scale):
    g = random_reducers(seed, scale, 6)
    full = maxima(g)
    # limits between the values, so that some reducers are decided by bounds and some need refining
    ke_lim, bl_lim = _between(full["max_ke_arcsec"]), _between(full["max_backlash_arcsec"])
    quick = maxima(g, ke_limit_arcsec=ke_lim, backlash_limit_arcsec=bl_lim)
    fails = full["is_interfering"] | (full["max_ke_arcsec"] > ke_lim) | (full["max_backlash_arcsec"] > bl_lim)
    decided = quick["passes_limits"] >= 0
    assert np.array_equal(quick["passes_limits"][decided] == 0, fails[decided])
    undecided = ~decided
    assert not quick["is_bounded_only"][undecided].any()
    quick_fails = quick["is_interfering"] | (quick["max_ke_arcsec"] > ke_lim) | (quick["max_backlash_arcsec"] > bl_lim)
    assert np.array_equal(quick_fails[undecided], fails[undecided])
    assert np.array_equal(quick["is_bounded_only"], decided)
    # generous limits: only interference fails; a reducer proven clear of it needs no refinement
    easy = maxima(g, ke_limit_arcsec=1e4, backlash_limit_arcsec=1e4)
    assert np.all(easy["passes_limits"][full["is_interfering"]] != 1)
    assert np.all(easy["passes_limits"][~full["is_interfering"]] != 0)
    proven = easy["passes_limits"] == 1
    assert np.all(easy["min_clearance_bound_mm"][proven] >= -1e-12)
    assert np.all(easy["n_evaluations"][proven] < full["n_evaluations"][proven])


def test_reducer_without_errors_gives_the_periodic_curves_maxima():
    g = geometry_from_errors(DESIGN, MODIFICATION)
    period_deg = 360.0 / DESIGN.np
    whole = maxima(g)
    one_period = maxima(g, 7.0, 7.0 + period_deg, grid_step_deg=0.5)
    dense = evaluate(g, input_grid_deg(7.0, 7.0 + period_deg, 0.001))
    for key in ("max_ke_arcsec", "max_backlash_arcsec"):
        assert whole[key][0] == pytest.approx(one_period[key][0], abs=2 * TOL_ARCSEC), key
        assert 0.0 <= whole[key][0] - dense[key][0] <= 1e-3, key
    assert whole["min_clearance_mm"][0] == pytest.approx(dense["min_clearance_mm"][0], abs=1e-9)
    assert not whole["is_interfering"][0]
    # the backlash peak repeats every 360°/np
    phase = np.mod(whole["backlash_argmax_deg"][0] - one_period["backlash_argmax_deg"][0], period_deg)
    assert min(phase, period_deg - phase) < 1e-3


def test_full_cycle_covers_the_thesis_range():
    g = random_reducers(5, 1.0, 2)
    thesis = maxima(g)
    full = maxima(g, full_cycle=True)
    assert np.all(full["max_ke_arcsec"] >= thesis["max_ke_arcsec"] - TOL_ARCSEC)
    assert np.all(full["max_backlash_arcsec"] >= thesis["max_backlash_arcsec"] - TOL_ARCSEC)
    assert np.all(full["lag_max_deg"] <= 360.0 * DESIGN.nc)
    assert full["method"] == "refined"


def test_bad_range_is_refused():
    g = random_reducers(1, 1.0, 1)
    with pytest.raises(ValueError, match="stop_deg"):
        maxima(g, 10.0, 5.0)
    with pytest.raises(ValueError, match="grid_step_deg"):
        maxima(g, grid_step_deg=0.0)


def test_plain_python_kernel_matches_compiled():
    script = (
        "import json, numba, sys; sys.path.insert(0, 'tests')\n"
        "from test_engine_maxima import random_reducers\n"
        "from engine.maxima import maxima\n"
        "assert numba.config.DISABLE_JIT\n"
        "r = maxima(random_reducers(3, 3.0, 1), 0.0, 40.0)\n"
        "print(json.dumps([float(r[k][0]) for k in ('max_ke_arcsec', 'max_backlash_arcsec', 'min_clearance_mm')]))\n"
    )
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[1])
    r = maxima(random_reducers(3, 3.0, 1), 0.0, 40.0)
    compiled = [float(r[k][0]) for k in ("max_ke_arcsec", "max_backlash_arcsec", "min_clearance_mm")]
    np.testing.assert_allclose(json.loads(out.stdout), compiled, atol=1e-9)
