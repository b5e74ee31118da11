"""The DIRECT loop finds a known optimum whose feasible boundary is computed independently."""
import dataclasses

import numpy as np
import pytest

from pipelines.jobs.optimize.config import OptimizeConfig, load_optimize_config
from pipelines.jobs.optimize.driver import MeritRule, run_direct
from pipelines.jobs.optimize.problem import ToleranceProblem
from pipelines.jobs.optimize.runner import optimize

FIXED = {"A_Rp": 0.001, "Re": 0.001, "D_A": 0.01, "Fp": 0.01, "A_A": 0.001}


def one_dimensional(driver="scipy-direct", evaluations=40, infeasible="penalty") -> OptimizeConfig:
    """Only the pin-radius zone is free; the others are fixed by lower == upper."""
    sets = ["optimize.max_failure_rate=0.1", "optimize_bounds.A_Rrp=[0.001,0.04]",
            f"optimize.evaluations={evaluations}", f'optimize.driver="{driver}"', f'optimize.infeasible="{infeasible}"']
    sets += [f"optimize_bounds.{k}=[{v},{v}]" for k, v in FIXED.items()]
    return load_optimize_config(None, sets)[1]


def feasible_boundary(problem: ToleranceProblem, tol_mm: float = 1e-6) -> float:
    """Largest feasible A_Rrp zone by bisection (failures grow with the zone: checked on a grid)."""
    def feasible(t: float) -> bool:
        x = problem.lower.copy()
        x[0] = t
        return problem.evaluate(x).is_feasible

    grid = np.linspace(problem.lower[0], problem.upper[0], 9)
    flags = [feasible(t) for t in grid]
    assert flags[0] and not flags[-1]
    assert flags == sorted(flags, reverse=True), "feasibility is not monotone in the zone: bisection invalid"
    lo, hi = problem.lower[0], problem.upper[0]
    while hi - lo > tol_mm:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if feasible(mid) else (lo, mid)
    return lo


@pytest.fixture(scope="module")
def boundary():
    return feasible_boundary(ToleranceProblem(one_dimensional()))


@pytest.mark.parametrize("driver", ["scipy-direct", "scipy-direct-l", "nlopt-orig-direct"])
def test_direct__finds_the_bisected_boundary(boundary, driver):
    if driver.startswith("nlopt"):
        pytest.importorskip("nlopt")
    result = optimize(one_dimensional(driver), lake=None)
    t = result.best.x[0]
    assert result.best.is_feasible
    assert t <= boundary + 1e-6  # nothing feasible beyond the boundary
    assert boundary - t < 0.002 * (0.04 - 0.001) * 10, (t, boundary)  # within 2 % of the box
    w = result.config.weights
    assert result.best.objective_mm == pytest.approx(w["A_Rrp"] * t + sum(w[k] * v for k, v in FIXED.items()))


def test_direct__budget_is_exact_and_optimum_is_best_feasible_record():
    result = optimize(one_dimensional(evaluations=17), lake=None)
    assert len(result.records) == 17
    feasible = [e.objective_mm for e, _, _ in result.records if e.is_feasible]
    assert result.best.objective_mm == max(feasible)


def test_penalty__every_infeasible_merit_is_worse_than_every_feasible():
    result = optimize(one_dimensional(evaluations=30), lake=None)
    feasible = [m for e, m, _ in result.records if e.is_feasible]
    infeasible = [m for e, m, _ in result.records if not e.is_feasible]
    assert feasible and infeasible
    assert max(feasible) < min(infeasible)


@pytest.mark.parametrize("infeasible", ["penalty", "hidden"])
def test_sequential_pass__stops_early_only_on_infeasible_points_and_decides_like_the_full_pass(infeasible):
    c = dataclasses.replace(one_dimensional(infeasible=infeasible), samples=200)
    p = ToleranceProblem(c)
    for t in np.linspace(p.lower[0], p.upper[0], 5):
        x = p.lower.copy()
        x[0] = t
        e, full = p.evaluate(x), p.evaluate(x, sequential=False)
        assert e.is_feasible == full.is_feasible
        assert not full.is_count_partial and full.n_samples_evaluated == c.samples
        if e.is_feasible:
            assert not e.is_count_partial and (e.n_ke_failures, e.n_backlash_failures) == (
                full.n_ke_failures, full.n_backlash_failures)
        else:
            assert max(e.n_ke_failures, e.n_backlash_failures) > p.allowed_failures  # decided by the counts seen
            assert e.n_ke_failures <= full.n_ke_failures and e.n_backlash_failures <= full.n_backlash_failures


def test_scipy_direct__prefix_of_a_longer_run_is_the_shorter_run():
    """The budget only truncates the DIRECT sequence (what makes a hot start with a bigger budget valid)."""
    calls = {20: [], 45: []}
    for budget, log in calls.items():
        run_direct("scipy-direct", lambda z, log=log: log.append(tuple(z)) or float(np.sum((z - 0.3) ** 2)),
                   np.zeros(3), np.ones(3), budget)
    assert calls[45][:20] == calls[20]
