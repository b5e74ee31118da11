"""Refined assembly maxima against dense scans, and their consistency with the grid's."""
from __future__ import annotations

import numpy as np
import pytest

from assembly_random import DESIGN, MODIFICATION, OUTPUT, random_assemblies
from engine.assembly_batch import DEFAULT_TOL_ARCSEC, build_assemblies, evaluate_assemblies

#: the dense scan's own error: half its step times the steepest slope of the curves (≈ 5 ″/°)
DENSE_STEP_DEG = 0.002
SCAN_SLACK_ARCSEC = 0.5 * DENSE_STEP_DEG * 10.0
RANGE_DEG = (0.0, 40.0)


def _grids(step_deg):
    lo, hi = RANGE_DEG
    return np.arange(lo, hi + step_deg / 2, step_deg), np.arange(lo, hi + DENSE_STEP_DEG / 2, DENSE_STEP_DEG)


@pytest.mark.parametrize("disks, seed", [(2, 11), (3, 12)])
def test_refined_maxima_reach_the_dense_scan_and_never_exceed_it(disks, seed):
    g = random_assemblies(seed, 10, disks, True)
    coarse, dense_grid = _grids(2.0)
    grid = evaluate_assemblies(g, coarse)
    refined = evaluate_assemblies(g, coarse, refine=True)
    dense = evaluate_assemblies(g, dense_grid)
    assert not dense["is_interfering"].any() and not dense["is_binding"].any()
    for key, tol in (("max_ke_arcsec", 2 * DEFAULT_TOL_ARCSEC), ("max_backlash_arcsec", DEFAULT_TOL_ARCSEC)):
        assert (refined[key] >= grid[key]).all(), key
        assert (refined[key] >= dense[key] - tol).all(), (key, (refined[key] - dense[key]).min())
        assert (refined[key] <= dense[key] + SCAN_SLACK_ARCSEC).all(), (key, (refined[key] - dense[key]).max())
    # the coarse grid alone misses the maxima by far more than the tolerance
    assert (dense["max_backlash_arcsec"] - grid["max_backlash_arcsec"]).max() > 100 * DEFAULT_TOL_ARCSEC
    assert (refined["min_clearance_mm"] <= grid["min_clearance_mm"]).all()
    assert (refined["min_clearance_mm"] <= dense["min_clearance_mm"] + 1e-7).all()


def test_refinement_keeps_the_grid_flags_and_counts():
    g = random_assemblies(4, 12, 2, True, phase_zone_rad=0.1)  # some bind
    coarse = np.arange(0.0, 361.0, 10.0)
    grid = evaluate_assemblies(g, coarse)
    refined = evaluate_assemblies(g, coarse, refine=True)
    assert grid["is_binding"].any()
    for key in ("is_interfering", "is_binding"):
        assert (refined[key] >= grid[key]).all(), key
    for key in ("n_interfering_angles", "n_hole_interfering_angles", "n_binding_angles"):
        assert ((refined[key] == grid[key]) | ((grid[key] == 0) & (refined[key] == 1))).all(), key
    bound = grid["is_binding"]
    assert (refined["max_binding_overlap_arcsec"][bound] >= grid["max_binding_overlap_arcsec"][bound]).all()
    assert np.isnan(refined["max_binding_overlap_arcsec"][~refined["is_binding"]]).all()


def test_binding_between_grid_angles_is_found():
    # one reducer, disk 2's eccentric phase error swept across the onset of binding
    rng = np.random.default_rng(3)
    n = 61
    same = lambda tz, shape: np.broadcast_to(rng.uniform(-tz / 2, tz / 2, shape[1:]), shape)
    errors = dict(A_Rrp=same(0.005, (n, 11)), A_Rp=same(0.003, (n, 11)), D_A=same(0.012, (n, 2)),
                  Fp=same(0.016, (n, 2)), A_A=same(0.004, (n, 2)), A_Rw=same(0.004, (n, 8)),
                  A_Rh=same(0.004, (n, 2, 8)))
    eps = np.zeros((n, 2))
    eps[:, 1] = np.linspace(0.046, 0.048, n)
    g = build_assemblies(DESIGN, MODIFICATION, 2, OUTPUT, dict(errors, crank_phase_error_rad=eps), n=n)
    coarse = np.arange(0.0, 361.0, 30.0)
    grid = evaluate_assemblies(g, coarse)
    refined = evaluate_assemblies(g, coarse, refine=True)
    dense = evaluate_assemblies(g, np.arange(0.0, 360.05, 0.2))
    hidden = dense["is_binding"] & ~grid["is_binding"]
    assert hidden.any() and (~dense["is_binding"]).any(), "the sweep must bind between the coarse grid's angles"
    assert refined["is_binding"][hidden].all()
    assert (refined["n_binding_angles"][hidden] == 1).all()
    assert not refined["is_binding"][~dense["is_binding"]].any()
    bound = dense["is_binding"]
    assert (refined["max_binding_overlap_arcsec"][bound] >= dense["max_binding_overlap_arcsec"][bound]).all()


def test_refining_an_interference_free_grid_of_one_angle_or_flat_data_is_the_grid():
    g = random_assemblies(9, 3, 2, True)
    one = np.array([12.0])
    np.testing.assert_array_equal(evaluate_assemblies(g, one, refine=True)["max_backlash_arcsec"],
                                  evaluate_assemblies(g, one)["max_backlash_arcsec"])
