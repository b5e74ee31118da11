"""The engine adapters of the sequential pass decide like a full pass over the same draws."""
import numpy as np
import pytest

from engine.analysis import input_grid_deg
from engine.batch import evaluate
from engine.geometry import Design, Modification
from pipelines.jobs.optimize.config import load_optimize_config
from pipelines.jobs.optimize.problem import ToleranceProblem
from pipelines.jobs.reliability.adapters import draws_evaluator, failure_flags, problem_evaluator
from pipelines.model.bounds import upper_bound
from pipelines.jobs.reliability.sequential import full_pass_decision, run_sequential
from pipelines.jobs.reliability.subset import ReducerLimitState
from pipelines.model.sampling import Tolerances, sample_geometry, standard_draws

DESIGN = Design(10, 30.0, 3.0, 1.1)
MOD = Modification(0.02, 0.03)
GRID = input_grid_deg(0.0, 360.0, 30.0)


def test_draws_evaluator_equals_one_batch_on_any_indices():
    tol = Tolerances(0.004, 0.004, 0.004, 0.02, 0.02, 0.002)
    ls = ReducerLimitState(DESIGN, MOD, tol, 150.0, 500.0, GRID)
    draws = standard_draws(4, 0, 600, DESIGN.np)
    ke, bl = failure_flags(evaluate(sample_geometry(DESIGN, MOD, tol, 4, draws=draws), GRID), 150.0, 500.0)
    assert 0 < bl.sum() < 600
    ev = draws_evaluator(ls, seed=4)
    idx = np.flatnonzero(np.random.default_rng(0).random(600) < 0.3)
    ke_i, bl_i = ev(idx)
    np.testing.assert_array_equal(ke_i, ke[idx])
    np.testing.assert_array_equal(bl_i, bl[idx])


@pytest.mark.parametrize("scale", [0.5, 0.8, 1.0])
def test_sequential_on_the_engine_decides_like_the_full_pass(scale):
    tol = Tolerances.from_vector(np.array([0.004, 0.004, 0.004, 0.02, 0.02, 0.002]) * scale)
    ls = ReducerLimitState(DESIGN, MOD, tol, 150.0, 500.0, GRID)
    n, pc = 3000, 3e-3
    draws = standard_draws(8, 0, n, DESIGN.np)
    ke, bl = failure_flags(evaluate(sample_geometry(DESIGN, MOD, tol, 8, draws=draws), GRID), 150.0, 500.0)
    rec = run_sequential(draws_evaluator(ls, seed=8), n, pc)
    assert rec.decision == full_pass_decision(ke, bl, pc)
    if rec.is_complete:
        assert (rec.ke_failures, rec.backlash_failures) == (int(ke.sum()), int(bl.sum()))


def test_problem_evaluator_counts_like_problem_evaluate():
    sets = ["optimize.max_failure_rate=0.02", "optimize.samples=400"]
    config = load_optimize_config(None, sets)[1]
    problem = ToleranceProblem(config)
    x = 0.5 * (problem.lower + problem.upper)
    full = problem.evaluate(x, sequential=False)
    rec = run_sequential(problem_evaluator(problem, x), config.samples, 0.02, first_chunk=400)
    assert rec.is_complete  # one chunk holds every reducer
    assert (rec.ke_failures, rec.backlash_failures) == (full.n_ke_failures, full.n_backlash_failures)
    assert rec.ke_bound == upper_bound(rec.ke_failures, config.samples)
    assert rec.decision == ("FEASIBLE" if max(upper_bound(full.n_ke_failures, 400),
                                              upper_bound(full.n_backlash_failures, 400)) <= 0.02 else "INFEASIBLE")
