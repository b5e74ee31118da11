"""Tolerance optimisation of assemblies: the design vector, the one-disk special case, a two-disk run."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine.analysis import input_grid_deg
from engine.assembly_batch import evaluate_assemblies
from engine.errors import ASSEMBLY_ERRORS, ERRORS, is_failure
from pipelines.model.assembly_sampling import sample_assemblies
from pipelines.settings.config import ConfigError, load_config
from pipelines.jobs.optimize.assembly import AssemblySpec, round_zones_down
from pipelines.jobs.optimize.config import OptimizeConfig, optimize_config
from pipelines.jobs.optimize.fresh import verification_seed
from pipelines.jobs.optimize.problem import ToleranceProblem, split_design_vector
from pipelines.jobs.optimize.runner import optimize
from pipelines.jobs.optimize.repair import MARGIN_BACK_OFF, UNIFORM_BACK_OFF

OUTPUT = ["assembly.nw=8", "assembly.Rw=18.0", "assembly.rw=3.0", "assembly.rh=4.11"]
OUTPUT_ZONES = ("A_Rw", "A_Tw", "A_rw", "A_Rh", "A_Th", "A_rh")


def _config(*assignments) -> OptimizeConfig:
    return optimize_config(load_config(assignments=["optimize.max_failure_rate=0.05", *assignments]))


@pytest.mark.parametrize("assembly, extra", [
    (["assembly.disks=2"], ("crank_phase_error_rad",)),
    (["assembly.disks=1", *OUTPUT], OUTPUT_ZONES),
    (["assembly.disks=3", *OUTPUT], ("crank_phase_error_rad", *OUTPUT_ZONES)),
])
@pytest.mark.parametrize("problem_class", [1, 2])
def test_assembly_design_vector__single_disk_zones_then_the_applicable_assembly_zones(assembly, extra, problem_class):
    c = _config(*assembly, f"optimize.problem_class={problem_class}")
    modification = ("dRp", "dRrp_minus_dRp") if problem_class == 2 else ()
    assert c.variable_names == (*ERRORS.zone_names, *extra, *modification)
    for k in extra:  # boxes and weights from the registry where the config gives none
        assert c.bounds_mm[k] == ASSEMBLY_ERRORS[k].bounds_mm and c.weights[k] == ASSEMBLY_ERRORS[k].weight
    assert OptimizeConfig.from_dict(c.as_dict()).as_dict() == c.as_dict()
    if "assembly.disks=1" in assembly:  # one disk: its eccentric phase keeps the [assembly] zone
        assert c.assembly.fixed_zones == {"crank_phase_error_rad": ASSEMBLY_ERRORS["crank_phase_error_rad"].default_zone_mm}


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=15, max_size=15), st.sampled_from([1, 2]))
def test_assembly_design_vector__round_trips_through_zones_and_modification(u, problem_class):
    c = _config("assembly.disks=2", *OUTPUT, f"optimize.problem_class={problem_class}")
    lo = np.array([c.bounds_mm[k][0] for k in c.variable_names])
    hi = np.array([c.bounds_mm[k][1] for k in c.variable_names])
    x = lo + np.array(u[:len(lo)]) * (hi - lo)
    tol, mod = split_design_vector(c, x)
    assert tuple(tol.as_dict()) == c.zone_names
    back = [*tol.as_dict().values(), *((mod.dRp, mod.dRrp - mod.dRp) if problem_class == 2 else ())]
    np.testing.assert_allclose(back, x, rtol=0, atol=1e-15)
    assert list(tol.as_dict().values()) == list(x[:len(c.zone_names)])
    p = ToleranceProblem(c)
    assert p.objective_mm(x) == pytest.approx(sum(c.weights[k] * v for k, v in tol.as_dict().items()), abs=1e-15)


def test_assembly_keys_in_optimize_sections__only_where_they_are_design_variables():
    with pytest.raises(ConfigError, match=r"\[optimize_bounds\] A_rh: a design variable only with the output-pin"):
        _config("optimize_bounds.A_rh=[0.002,0.01]")
    with pytest.raises(ConfigError, match=r"\[optimize_weights\] crank_phase_error_rad: .*disks > 1"):
        _config(*OUTPUT, "optimize_weights.crank_phase_error_rad=2.0")
    c = _config("assembly.disks=2", *OUTPUT, "optimize_bounds.A_rh=[0.002,0.01]", "optimize_weights.A_rh=5.0")
    assert c.bounds_mm["A_rh"] == (0.002, 0.01) and c.weights["A_rh"] == 5.0


def test_margin_driver_on_an_assembly__is_a_config_error_naming_the_key():
    # it raised a ValueError (a traceback) from inside the search before any work was refused
    with pytest.raises(ConfigError, match=r"\[optimize\] driver: 'margin' covers the single-disk"):
        _config("assembly.disks=2", "optimize.driver=margin")


def test_single_disk_config__records_no_assembly_key():
    cfg = load_config(assignments=["optimize.max_failure_rate=0.05"])
    assert set(cfg.as_dict()["optimize_bounds"]) == {*ERRORS.zone_names, "dRp", "dRrp_minus_dRp"}
    assert set(cfg.as_dict()["optimize_weights"]) == set(ERRORS.zone_names)
    c = optimize_config(cfg)
    assert c.assembly is None and "assembly" not in c.as_dict() and c.variable_names == ERRORS.zone_names


def test_angle_zone__rounded_down_to_the_step_of_its_arc_at_the_eccentricity():
    c = _config("assembly.disks=2")
    tol, _ = split_design_vector(c, [0.0034, 0.0021, 0.0019, 0.0219, 0.0161, 0.0043, 0.0026])
    r = round_zones_down(tol, 0.001, c.design)
    assert (r.A_Rrp, r.A_Rp, r.A_A) == (0.003, 0.002, 0.004)
    assert r.crank_phase_error_rad == pytest.approx(0.002 / 1.1) and r.crank_phase_error_rad <= tol.crank_phase_error_rad


def test_one_disk_ideal_output_through_the_assembly_path__optimises_exactly_like_the_single_disk():
    c = dataclasses.replace(_config("sampling.maxima=\"grid\"", "sampling.step_deg=30.0", "optimize.evaluations=15",
                                    "verify.maxima=\"grid\"", "verify.step_deg=30.0", "optimize_bounds.D_A=[0.01,0.02]",
                                    "optimize_bounds.Fp=[0.01,0.02]", "optimize_bounds.A_Rrp=[0.001,0.004]"),
                            zone_step_mm=0.002)
    one = dataclasses.replace(c, assembly=AssemblySpec(1, 0, fixed_zones={"crank_phase_error_rad": 0.0}))
    assert one.variable_names == c.variable_names
    single, assembly = optimize(c), optimize(one)
    assert [(e.x, e.objective_mm, e.decision, e.n_ke_failures, e.n_backlash_failures, e.failed_samples)
            for e, _, _ in single.records] == \
           [(e.x, e.objective_mm, e.decision, e.n_ke_failures, e.n_backlash_failures, e.failed_samples)
            for e, _, _ in assembly.records]
    assert single.best_index == assembly.best_index and any(e.is_feasible for e, _, _ in single.records)
    # the recommendations may differ: the single disk's is verified under the sampling plan with β split
    # over its attempts (pipelines.jobs.optimize.repair.plan_recommendation); an assembly's by the plan of one
    # attempt (repair.recommend); both back off along the failing reducers' margin gradient per unit weight
    a, b = single.recommendation, assembly.recommendation
    assert a.verifications[0].plan is not None and b.verifications[0].plan is not None  # both judged by the plan
    assert a.objective_mm <= single.best.objective_mm + 1e-12 and b.objective_mm <= assembly.best.objective_mm + 1e-12
    assert a.back_off == MARGIN_BACK_OFF and b.back_off == MARGIN_BACK_OFF  # and the output says which


def test_assembly_repair_step__the_output_states_that_the_back_off_is_uniform():
    from engine.geometry import Modification
    from pipelines.jobs.optimize.repair import Recommendation
    from pipelines.model.sampling import Tolerances

    tol = Tolerances.from_vector([0.001] * 6)
    path = Recommendation(tol, Modification(0.02, 0.03), 0.05, 1, back_off=UNIFORM_BACK_OFF).objective_path(0.06, 0.001)
    assert "1 repair step" in path and "uniform back-off" in path and "no margin models" in path
    path = Recommendation(tol, Modification(0.02, 0.03), 0.05, 1).objective_path(0.06, 0.001)
    assert "margin gradient per unit weight" in path and "uniform" not in path
    assert "back-off" not in Recommendation(tol, Modification(0.02, 0.03), 0.06, 0).objective_path(0.06, 0.001)


def test_two_disk_output_pins__feasible_verified_recommendation_whose_counts_recompute_independently():
    c = _config("assembly.disks=2", *OUTPUT, "sampling.step_deg=30.0", "sampling.maxima=\"grid\"",
                "optimize.evaluations=30", "verify.step_deg=30.0", "limits.backlash_arcsec=1400.0", "limits.ke_arcsec=250.0",
                *(f"optimize_bounds.{k}=[0.002,0.006]" for k in OUTPUT_ZONES))
    assert c.samples == 59 and len(c.variable_names) == 13
    result = optimize(c)
    assert result.best is not None and result.best.is_feasible
    rec = result.recommendation
    assert rec.verdict == "PASS"
    v = rec.verification
    assert v.n == c.verification_plan().n and v.seed == verification_seed(c.seed, v.attempt)
    assert rec.objective_mm <= result.best.objective_mm
    g = sample_assemblies(c.design, rec.modification, 2, c.assembly.output(), rec.tolerances.as_dict(), v.seed, 0, v.n)
    # verified on suprema (the default [verify] maxima), refined from a grid of REFINE_GRID_STEP_DEG
    r = evaluate_assemblies(g, input_grid_deg(0.0, 360.0, 1.0), "exact", refine=True)
    assert v.ke.failures == int(is_failure(r["is_interfering"], r["max_ke_arcsec"], 250.0, r["is_binding"]).sum())
    assert v.backlash.failures == int(is_failure(r["is_interfering"], r["max_backlash_arcsec"], 1400.0,
                                                 r["is_binding"]).sum())
    assert v.n_interfering == int(r["is_interfering"].sum()) and v.method == "refined"
    # the common random numbers are an assembly's: the optimum's decision recomputes from fresh geometry
    p = ToleranceProblem(c)
    tol, mod = split_design_vector(c, result.best.x)
    g = sample_assemblies(c.design, mod, 2, c.assembly.output(), tol.as_dict(), c.seed, 0, c.samples)
    r = evaluate_assemblies(g, input_grid_deg(0.0, 360.0, 30.0), "exact")
    assert result.best.n_ke_failures == int(is_failure(r["is_interfering"], r["max_ke_arcsec"], 250.0,
                                                       r["is_binding"]).sum())
    assert p.evaluate(result.best.x).is_feasible
