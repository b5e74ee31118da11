"""The staged screen of refined maxima (15° grid, then 10°, then full refinement) gives the flags of
the fully refined maxima, reducer by reducer, and costs fewer exact solves than one 10° screen."""
import numpy as np
import pytest

from engine.errors import is_failure
from engine.geometry import Modification
from engine.maxima import maxima
from pipelines.executor import LocalExecutor
from pipelines.jobs.optimize.config import OptimizeConfig
from pipelines.jobs.reliability.screened import SCREEN_STEPS_DEG, MaximaMethod, mode_flags
from pipelines.model.sampling import Tolerances, sample_geometry

KE, BL = 150.0, 500.0


def _population(scale: float, n: int, seed: int):
    tol = Tolerances(A_Rrp=0.001 * scale, A_Rp=0.001 * scale, Re=0.002 * scale, D_A=0.013 * scale,
                     Fp=0.011 * scale, A_A=0.003 * scale)
    return sample_geometry(OptimizeConfig().design, Modification(0.02, 0.03), tol, seed, start=0, count=n)


@pytest.mark.parametrize("scale, seed", [(2.2, 7), (2.6, 11)])
def test_staged_screen_gives_the_fully_refined_flags(scale, seed):
    g = _population(scale, 160, seed)
    with LocalExecutor(1) as ex:
        staged = mode_flags(ex, g, MaximaMethod("refined"), KE, BL)
        one = mode_flags(ex, g, MaximaMethod("refined", screen_steps_deg=(10.0,)), KE, BL)
    full = maxima(g, 0.0, 360.0)
    interf = np.asarray(full["is_interfering"], bool)
    ke = is_failure(interf, full["max_ke_arcsec"], KE)
    bl = is_failure(interf, full["max_backlash_arcsec"], BL)
    assert 5 < ke.sum() < 155 and 5 < bl.sum() < 155  # a population with both outcomes in each mode
    for f in (staged, one):
        assert np.array_equal(f.ke, ke) and np.array_equal(f.backlash, bl)
        assert np.array_equal(f.interfering, interf)


def test_screen_only_leaves_undecided_reducers_bounded():
    g = _population(1.0, 200, 3)
    r = maxima(g, 0.0, 360.0, ke_limit_arcsec=KE, backlash_limit_arcsec=BL, grid_step_deg=20.0, refine=False)
    open_ = r["passes_limits"] == -1
    assert open_.any()  # a 20° grid leaves some open ...
    assert r["is_bounded_only"].all()  # ... and none is refined
    assert (r["n_evaluations"] == 19).all()  # the 19 grid angles only
    # a bounded-only reducer's bounds bracket its refined maxima
    full = maxima(g, 0.0, 360.0)
    assert (r["max_ke_bound_arcsec"] >= full["max_ke_arcsec"] - 1e-6).all()
    assert (r["max_ke_arcsec"] <= full["max_ke_arcsec"] + 1e-6).all()
    assert (r["max_backlash_bound_arcsec"] >= full["max_backlash_arcsec"] - 1e-6).all()


def test_staged_screen_solves_fewer_angles_near_the_optimum():
    """At the class 1 set 1 recommendation most reducers are decided on the first grid (15°: 25 solves)."""
    g = _population(1.0, 300, 5)
    first = maxima(g, 0.0, 360.0, ke_limit_arcsec=KE, backlash_limit_arcsec=BL, grid_step_deg=SCREEN_STEPS_DEG[0],
                   refine=False)
    assert np.mean(first["passes_limits"] >= 0) > 0.95
