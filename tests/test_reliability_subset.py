"""Subset simulation: the input mapping, the limit state, and agreement with plain Monte Carlo."""
import numpy as np
import pytest
from scipy.stats import norm

from engine.analysis import input_grid_deg
from engine.batch import evaluate
from engine.geometry import Design, Modification
from pipelines.model.bounds import clopper_pearson_interval
from pipelines.jobs.reliability.subset import (
    ReducerLimitState, draws_from_normals, input_dimension, lognormal_interval, monte_carlo_failure_rate,
    normals_from_draws, reducer_failure_rate, subset_failure_rate,
)
from pipelines.model.sampling import Tolerances, sample_geometry, standard_draws

DESIGN = Design(10, 30.0, 3.0, 1.1)
MOD = Modification(0.02, 0.03)
#: zones and limits with a failure rate of about 1e-3 at a 10° grid (mostly interference)
TOL_1E3 = Tolerances.from_vector(np.array([0.004, 0.004, 0.004, 0.02, 0.02, 0.002]) * 0.78)
BL_LIMIT_1E3 = 545.0
GRID = input_grid_deg(0.0, 360.0, 10.0)


def test_normals_map_to_the_monte_carlo_draws():
    draws = standard_draws(3, 10, 50, DESIGN.np)
    u = normals_from_draws(draws)
    assert u.shape == (50, input_dimension(DESIGN.np)) == (50, 47)
    back = draws_from_normals(u, DESIGN.np)
    for k, v in draws.items():
        np.testing.assert_allclose(back[k], v, rtol=1e-12, atol=1e-15)
    assert ((back["Re_theta"] > 0) & (back["Re_theta"] < 1)).all()


@pytest.mark.parametrize("mode", ["KE", "backlash", "any"])
def test_limit_state_sign_equals_the_failure_flags(mode):
    tol = Tolerances.from_vector(np.array([0.004, 0.004, 0.004, 0.02, 0.02, 0.002]))
    ls = ReducerLimitState(DESIGN, MOD, tol, 150.0, 500.0, GRID, mode=mode, threads=1)
    draws = standard_draws(9, 0, 3000, DESIGN.np)
    g = ls.g_from_draws(draws)
    r = evaluate(sample_geometry(DESIGN, MOD, tol, 9, draws=draws), GRID)
    ke = r["is_interfering"] | (r["max_ke_arcsec"] > 150.0)
    bl = r["is_interfering"] | (r["max_backlash_arcsec"] > 500.0)
    flags = {"KE": ke, "backlash": bl, "any": ke | bl}[mode]
    assert flags.sum() > 10 and (~flags).sum() > 10
    np.testing.assert_array_equal(g <= 0, flags)
    assert ls.evaluations == 3000


def test_linear_limit_state_in_47_dimensions():
    beta = norm.isf(1e-3)
    a = np.linspace(1.0, 2.0, 47)
    a /= np.linalg.norm(a)
    claim = subset_failure_rate(lambda u: beta - u @ a, 47, target=1e-3, samples_per_level=2000, seed=1,
                                replicates=3)
    assert claim.lower < 1e-3 < claim.upper
    assert claim.estimate == pytest.approx(1e-3, rel=0.5)
    assert 3 * 2000 * 2 <= claim.evaluations <= 3 * 2000 * claim.levels  # N per level, several levels
    assert claim.coefficient_of_variation >= claim.reported_cov


def test_lognormal_interval():
    lo, hi = lognormal_interval(1e-4, 0.0001, 0.9)
    assert lo == pytest.approx(1e-4, rel=1e-3) and hi == pytest.approx(1e-4, rel=1e-3)
    lo, hi = lognormal_interval(1e-4, 0.5, 0.9)
    assert 0 < lo < 1e-4 < hi and lo * hi == pytest.approx(1e-8)
    assert lognormal_interval(0.0, np.inf, 0.9) == (0.0, 1.0)


@pytest.mark.slow
def test_subset_agrees_with_monte_carlo_at_1e3():
    ls = ReducerLimitState(DESIGN, MOD, TOL_1E3, 150.0, BL_LIMIT_1E3, GRID, threads=2)
    mc, g = monte_carlo_failure_rate(ls, seed=5, samples=60_000, target=1e-3)
    assert 30 <= mc.failures <= 120  # about 1e-3
    mc_low, mc_high = clopper_pearson_interval(mc.failures, mc.n, 0.95)
    ls.evaluations = 0
    sus = reducer_failure_rate(ls, target=1e-3, samples_per_level=2000, seed=1, replicates=4, confidence=0.975)
    assert mc_low <= sus.estimate <= mc_high
    assert sus.lower <= mc.estimate <= sus.upper
    assert sus.evaluations == ls.evaluations == sum(sus.replicate_evaluations) < 60_000


def test_a_plateau_is_reported_not_converged():
    """g never reaches 0 (a plateau at 0.5 above a ramp): the run stops at the minimum probability."""
    claim = subset_failure_rate(lambda u: np.maximum(u[:, 0], -0.5) + 1.0, 3, target=1e-3, samples_per_level=500,
                                seed=2, minimum_probability=1e-6)
    assert not claim.is_converged
    assert claim.upper == 1.0 and claim.verdict == "FAIL" and "NOT CONVERGED" in claim.text()


def test_converged_on_a_reachable_event():
    claim = subset_failure_rate(lambda u: 3.0 - u[:, 0], 2, target=1e-2, samples_per_level=1000, seed=3)
    assert claim.is_converged and claim.levels >= 2
    assert claim.lower < norm.sf(3.0) < claim.upper


def test_an_estimate_below_the_minimum_probability_is_not_converged():
    claim = subset_failure_rate(lambda u: 6.0 - u[:, 0], 1, target=1e-3, samples_per_level=500, seed=4,
                                minimum_probability=1e-5)
    assert not claim.is_converged and claim.verdict == "FAIL" and claim.upper == 1.0
