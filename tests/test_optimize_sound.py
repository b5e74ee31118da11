"""The recommendation is sound: screened flags equal full refinement; the plan-verified repair (attempts on fresh streams)."""

import numpy as np
import pytest

from engine.errors import is_failure
from engine.geometry import Design, Modification
from engine.maxima import maxima
from pipelines.executor import LocalExecutor
from pipelines.lake import Lake
from pipelines.jobs.optimize.config import load_optimize_config
from pipelines.jobs.optimize.problem import ToleranceProblem
from pipelines.jobs.optimize.repair import recommend
from pipelines.jobs.optimize.runner import optimize
from pipelines.jobs.reliability.screened import MaximaMethod, mode_flags
from pipelines.model.sampling import Tolerances, sample_geometry

WIDE = Tolerances(A_Rrp=0.0075, A_Rp=0.0045, Re=0.0045, D_A=0.0366, Fp=0.05, A_A=0.0129)  # 3× the thesis's


@pytest.mark.parametrize("seed", [1, 2])
def test_screened_flags__equal_the_flags_of_fully_refined_maxima(seed):
    g = sample_geometry(Design(10, 30.0, 3.0, 1.1), Modification(0.02, 0.03), WIDE, seed, count=48)
    with LocalExecutor(1) as ex:
        f = mode_flags(ex, g, MaximaMethod(), 150.0, 500.0)
    full = maxima(g)
    ke = is_failure(full["is_interfering"], full["max_ke_arcsec"], 150.0)
    bl = is_failure(full["is_interfering"], full["max_backlash_arcsec"], 500.0)
    assert ke.any() and bl.any() and not ke.all()  # the sample exercises both decisions
    np.testing.assert_array_equal(f.ke, ke)
    np.testing.assert_array_equal(f.backlash, bl)
    assert f.n_refined < g.n  # some reducers were decided by their bounds


def _small(*extra):
    return load_optimize_config(None, ["optimize.max_failure_rate=0.1", *extra])[1]


def test_repair__backs_off_along_the_margin_gradient_with_a_fresh_stream_and_split_risk_per_attempt():
    """Replaces the uniform ×r back-off verified until it passes (a lottery over up to 30 redraws): at
    most the declared attempts, each on its own stream under the plan whose β is split over them, and
    a back-off that cuts the zones by different shares (the failing reducers' margin per unit weight)."""
    from pipelines.jobs.optimize.margin import verification_plan

    c = _small()
    problem = ToleranceProblem(c)
    plan, attempts = verification_plan(c)
    assert plan.consumer_risk == pytest.approx(0.05 / attempts)
    rec = recommend(problem, problem.upper.copy())  # the box's widest corner fails
    vs = rec.verifications
    assert vs[0].verdict == "FAIL" and 2 <= len(vs) <= attempts and rec.steps == len(vs) - 1
    assert len({v.seed for v in vs}) == len(vs)  # a fresh stream each time
    assert all(v.plan == plan and v.n <= plan.n for v in vs)
    assert all(v.verdict == "FAIL" for v in vs[:-1])
    assert (vs[-1].verdict == "PASS") == (vs[-1].n == plan.n and max(vs[-1].ke.failures, vs[-1].backlash.failures) <= plan.c)
    zones = rec.tolerances.as_dict()
    assert all(abs(z / 0.001 - round(z / 0.001)) < 1e-9 for z in zones.values())  # on the 1 µm grid
    assert all(z <= u for z, u in zip(zones.values(), problem.upper))
    share = [(u - z) / (u - lo) for z, u, lo in zip(zones.values(), problem.upper, problem.lower)]
    assert max(share) - min(share) > 0.05  # not one factor for every zone


def test_optimize__the_direct_optimum_is_verified_under_the_plan_and_every_attempt_recorded(tmp_path):
    """Pc 0.05 on N = 59 CRN reducers (DIRECT): the recommendation's attempts are recorded with the plan."""
    from pipelines.jobs.optimize.margin import verification_plan

    c = _small("optimize.max_failure_rate=0.05", "optimize.evaluations=300", "sampling.seed=3")
    plan, attempts = verification_plan(c)
    lake = Lake(tmp_path / "lake")
    result = optimize(c, lake)
    rec = result.recommendation
    assert result.best is not None and result.best.is_feasible
    assert 1 <= len(rec.verifications) <= attempts and all(v.plan == plan for v in rec.verifications)
    assert rec.objective_mm <= result.best.objective_mm + 1e-12
    row = lake.read("optimize_results", result.run_id).row(0, named=True)
    assert row["verify_verdict"] == rec.verdict and row["repair_steps"] == rec.steps
    assert row["objective_mm"] == rec.objective_mm and row["optimum_objective_mm"] == result.best.objective_mm
    assert row["tz_A_Rrp_mm"] == rec.tolerances.A_Rrp and row["verify_seed"] == rec.verification.seed
    assert row["verify_samples"] == rec.verification.n
