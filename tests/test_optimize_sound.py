"""The recommendation is sound: screened flags equal full refinement; repair ends with a fresh PASS."""
import dataclasses

import numpy as np
import pytest

from engine.errors import is_failure
from engine.geometry import Design, Modification
from engine.maxima import maxima
from pipelines.executor import LocalExecutor
from pipelines.lake import Lake
from pipelines.optimize.config import load_optimize_config
from pipelines.optimize.problem import ToleranceProblem
from pipelines.optimize.repair import recommend
from pipelines.optimize.runner import optimize
from pipelines.reliability.screened import MaximaMethod, mode_flags
from pipelines.sampling import Tolerances, sample_geometry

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


def test_repair__backs_off_a_failing_candidate_until_a_fresh_verification_passes():
    c = dataclasses.replace(_small(), repair_factor=0.6, max_repairs=20)  # the plan for Pc 0.1: n 239, c 16
    problem = ToleranceProblem(c)
    rec = recommend(problem, problem.upper.copy())  # the box's widest corner fails
    first, last = rec.verifications[0], rec.verifications[-1]
    assert first.verdict == "FAIL" and last.verdict == "PASS" and rec.steps == len(rec.verifications) - 1 >= 1
    assert len({v.seed for v in rec.verifications}) == len(rec.verifications)  # a fresh stream each time
    assert last.n == 239 and all(v.n <= 239 for v in rec.verifications)  # a FAIL stops once c is exceeded
    assert first.is_curtailed and max(first.ke.failures, first.backlash.failures) > first.plan.c
    zones = rec.tolerances.as_dict()
    assert all(abs(z / 0.001 - round(z / 0.001)) < 1e-9 for z in zones.values())  # rounded down to 1 µm
    assert all(z <= u for z, u in zip(zones.values(), problem.upper))


def test_optimize__a_first_optimum_that_fails_fresh_reducers_is_repaired_and_recorded(tmp_path):
    """Pc 0.05 on N = 59 CRN reducers, verified by a stricter plan (LTPD 0.01, margin 0.1: n 473, c 1): the driver's
    optimum fails its first fresh verification; every attempt is recorded."""
    c = _small("optimize.max_failure_rate=0.05", "optimize.evaluations=300", "sampling.seed=3",
               "verify.max_failure_rate=0.01", "verify.margin=0.1")
    lake = Lake(tmp_path / "lake")
    result = optimize(c, lake)
    rec = result.recommendation
    assert result.best is not None and result.best.is_feasible
    assert rec.verifications[0].verdict == "FAIL" and rec.verdict == "PASS" and rec.steps >= 1
    assert rec.objective_mm < result.best.objective_mm
    row = lake.read("optimize_results", result.run_id).row(0, named=True)
    assert row["verify_verdict"] == "PASS" and row["repair_steps"] == rec.steps
    assert row["objective_mm"] == rec.objective_mm and row["optimum_objective_mm"] == result.best.objective_mm
    assert row["tz_A_Rrp_mm"] == rec.tolerances.A_Rrp and row["verify_seed"] == rec.verification.seed
    recorded = lake.read("optimize_verifications", result.run_id).sort("attempt")  # the failed attempts too
    assert recorded["verdict"].to_list() == [v.verdict for v in rec.verifications]
    assert recorded["seed"].to_list() == [v.seed for v in rec.verifications]
    assert recorded["acceptance_number"].to_list() == [rec.verification.plan.c] * len(rec.verifications)
