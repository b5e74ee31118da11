"""Monte Carlo assemblies: common random numbers across N, batch summaries, the binding failure."""
import numpy as np

from engine.analysis import input_grid_deg
from engine.assembly import OutputDesign, analyze_assembly, assembly_from_errors
from engine.assembly_batch import build_assemblies, evaluate_assemblies
from engine.batch import evaluate
from engine.geometry import Design, Modification
from pipelines.model.assembly_sampling import assembly_standard_draws, sample_assemblies
from pipelines.model.sampling import Tolerances, sample_geometry

DESIGN, MOD = Design(10, 30.0, 3.0, 1.1), Modification(0.01, 0.03)
OUT = OutputDesign(8, 18.0, 3.0, 4.11)
GRID = input_grid_deg(0.0, 360.0, 10.0)
SINGLE_ZONES = Tolerances(A_Rrp=0.0025, A_Rp=0.0015, Re=0.0015, D_A=0.0122, Fp=0.0167, A_A=0.0043)


def test_one_disk_ideal_samples_are_the_single_disk_sampler_bit_for_bit():
    zones = {**SINGLE_ZONES.as_dict(), "crank_phase_error_rad": 0.0}
    a = sample_assemblies(DESIGN, MOD, 1, None, zones, seed=7, start=3, count=40)
    g = sample_geometry(DESIGN, MOD, SINGLE_ZONES, seed=7, start=3, count=40)
    for f in ("pin_x_mm", "pin_y_mm", "pin_radius_mm"):
        assert np.array_equal(getattr(a, f), getattr(g, f))
    for f in ("profile_eg_mm", "crank_eccentricity_mm", "tooth_angle_rad"):
        assert np.array_equal(getattr(a, f)[:, 0], getattr(g, f))
    mine = evaluate_assemblies(a, GRID)
    theirs = evaluate(g, GRID)
    for c in ("max_ke_arcsec", "max_backlash_arcsec", "n_interfering_angles", "min_clearance_mm"):
        assert np.array_equal(mine[c], theirs[c], equal_nan=True), c


def test_common_random_numbers_across_disk_counts_and_ranges():
    one = assembly_standard_draws(5, 0, 30, 11, 1, 8)
    two = assembly_standard_draws(5, 0, 30, 11, 2, 8)
    part = assembly_standard_draws(5, 10, 5, 11, 2, 8)
    for name in one:
        if one[name].ndim >= 2 and two[name].shape[1:2] == (2,):  # per disk / per hole: disk 1 shared
            assert np.array_equal(one[name][:, 0], two[name][:, 0]), name
            assert not np.array_equal(two[name][:, 0], two[name][:, 1]), name
        else:
            assert np.array_equal(one[name], two[name]), name
        assert np.array_equal(part[name], two[name][10:15]), name


def test_batch_summaries_match_single_analyses_and_count_binding():
    rigid = sample_assemblies(DESIGN, Modification(0.0, 0.02), 2, None, {"crank_phase_error_rad": 0.3}, seed=3, count=12)
    pins = sample_assemblies(DESIGN, Modification(0.0, 0.02), 2, OUT, {"crank_phase_error_rad": 0.3}, seed=3, count=12)
    s = evaluate_assemblies(rigid, GRID)
    assert s["is_binding"].any() and not s["is_binding"].all()
    assert (s["max_binding_overlap_arcsec"][s["is_binding"]] > 0).all()
    _check_rows(rigid, s)
    _check_rows(pins, evaluate_assemblies(pins, GRID))


def _check_rows(a, s):
    for i in range(a.n):
        r = analyze_assembly(_row(a, i), GRID)
        assert s["n_binding_angles"][i] == r.n_binding_angles
        assert s["n_interfering_angles"][i] == r.n_interfering_angles
        if r.is_binding:
            assert np.isclose(s["max_binding_overlap_arcsec"][i], r.max_binding_overlap_arcsec, rtol=0, atol=1e-9)
        if r.max_backlash_arcsec is None:
            assert np.isnan(s["max_backlash_arcsec"][i])
        else:
            assert np.isclose(s["max_backlash_arcsec"][i], r.max_backlash_arcsec, rtol=0, atol=1e-9)
            assert np.isclose(s["max_ke_arcsec"][i], r.max_ke_arcsec, rtol=0, atol=1e-9)


def _row(a, i):
    import dataclasses

    return dataclasses.replace(a, **{f.name: getattr(a, f.name)[i:i + 1] for f in dataclasses.fields(a)
                                     if isinstance(getattr(a, f.name), np.ndarray)})


def test_vectorised_builder_equals_the_one_assembly_builder():
    rng = np.random.default_rng(1)
    oe = {"A_Rw": rng.normal(0, 0.002, 8), "A_Tw": rng.normal(0, 0.002, 8), "A_rw": rng.normal(0, 0.001, 8),
          "A_Rh": rng.normal(0, 0.002, (2, 8)), "A_Th": rng.normal(0, 0.002, (2, 8)), "A_rh": rng.normal(0, 0.002, (2, 8))}
    de = [dict(D_A=0.003, Fp=-0.004, A_A=0.001, crank_phase_error_rad=0.0002), dict(D_A=-0.002, Fp=0.005, A_A=-0.001)]
    pins = dict(A_Rrp=rng.normal(0, 0.001, 11), Re=np.abs(rng.normal(0, 0.001, 11)), Re_theta=rng.uniform(0, 6, 11))
    one = assembly_from_errors(DESIGN, MOD, disks=2, disk_errors=de, output=OUT,
                               output_errors={k: v.tolist() for k, v in oe.items()}, **pins)
    errors = {**{k: v[None] for k, v in oe.items()}, **{k: v[None] for k, v in pins.items()}}
    for k in ("D_A", "Fp", "A_A", "crank_phase_error_rad"):
        errors[k] = np.array([[d.get(k, 0.0) for d in de]])
    many = build_assemblies(DESIGN, MOD, 2, OUT, errors)
    r1, r2 = analyze_assembly(one, GRID), analyze_assembly(many, GRID)
    assert np.allclose(r1.lag_arcsec, r2.lag_arcsec, atol=1e-9, equal_nan=True)
    assert np.allclose(r1.lead_arcsec, r2.lead_arcsec, atol=1e-9, equal_nan=True)
