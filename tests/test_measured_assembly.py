"""Assemblies with measured disk profiles: synthetic traces of the disks' parametric profiles give the
parametric assembly; one traced disk with the ideal output is the single-disk measured result."""
import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from engine import Design, Modification, analyze, geometry_from_errors, input_grid_deg
from engine.analysis import RAD_TO_ARCSEC
from engine.assembly import OutputDesign, analyze_assembly, assembly_from_errors
from engine.assembly_batch import evaluate_assemblies
from engine.assembly_measured import measured_assembly_maxima
from engine.measured_profile import measured_profile, synthetic_trace

DESIGN, MOD = Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1), Modification(0.01, 0.03)
OUTPUT = OutputDesign(8, 18.0, 3.0, 4.11)
#: the measured kernels against the parametric ones (docs/measured-profiles.md), arcsec
EXACT_TOL_ARCSEC = 0.05
TPDPM_TOL_ARCSEC = 1.0
POINTS_PER_TOOTH = 200

disk = st.fixed_dictionaries({"D_A": st.floats(-0.01, 0.01), "Fp": st.floats(0.0, 0.02), "A_A": st.floats(-0.002, 0.002),
                              "crank_phase_error_rad": st.floats(-0.001, 0.001)})


def _trace(errors):
    return measured_profile(synthetic_trace(DESIGN, MOD, D_A=errors["D_A"], Fp=errors["Fp"],
                                            points_per_tooth=POINTS_PER_TOOTH), DESIGN, MOD)


def _pin_errors(seed):
    rng = np.random.default_rng(seed)
    return dict(A_Rrp=rng.uniform(-0.0025, 0.0025, DESIGN.np), A_Rp=rng.uniform(-0.0015, 0.0015, DESIGN.np))


def _close(got, ref, tol):
    """The same free/interfering/binding angles and output curves within ``tol`` (arcsec)."""
    assert np.array_equal(got.state, ref.state)
    for name in ("lag_arcsec", "lead_arcsec"):
        a, b = getattr(got, name), getattr(ref, name)
        assert np.array_equal(np.isnan(a), np.isnan(b))
        if np.any(~np.isnan(a)):
            assert np.nanmax(np.abs(a - b)) < tol, name


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(disks=st.lists(disk, min_size=2, max_size=3), output=st.booleans(), traced=st.integers(1, 7),
       seed=st.integers(0, 1000))
def test_traces_of_the_disks_parametric_profiles_give_the_parametric_assembly(disks, output, traced, seed):
    g = assembly_from_errors(DESIGN, MOD, disks=len(disks), disk_errors=disks, output=OUTPUT if output else None,
                             **_pin_errors(seed))
    # some or all disks traced (bit d of ``traced``; at least one)
    profiles = [_trace(e) if (traced >> d) & 1 or d == 0 else None for d, e in enumerate(disks)]
    angles = input_grid_deg(0.0, 360.0, 9.0)
    ref = analyze_assembly(g, angles, "exact")
    assume(ref.min_clearance_mm > 1e-4)
    got = analyze_assembly(g, angles, "exact", profiles=profiles)
    _close(got, ref, EXACT_TOL_ARCSEC)
    assert abs(got.max_ke_arcsec - ref.max_ke_arcsec) < 2 * EXACT_TOL_ARCSEC
    got_t = analyze_assembly(g, angles, "tpdpm", profiles=profiles)
    _close(got_t, analyze_assembly(g, angles, "tpdpm"), TPDPM_TOL_ARCSEC)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(D_A=st.floats(-0.02, 0.02), Fp=st.floats(0.0, 0.03), A_A=st.floats(-0.003, 0.003),
       points=st.sampled_from([60, 200, 400]))
def test_one_traced_disk_with_the_ideal_output_is_the_single_disk_measured_result(D_A, Fp, A_A, points):
    profile = measured_profile(synthetic_trace(DESIGN, MOD, D_A=D_A, Fp=Fp, points_per_tooth=points), DESIGN, MOD)
    single = geometry_from_errors(DESIGN, MOD, A_A=A_A)
    assembly = assembly_from_errors(DESIGN, MOD, disks=1, disk_errors=[{"A_A": A_A}])
    angles = input_grid_deg(0.0, 360.0, 5.0)
    for solver in ("exact", "tpdpm"):
        s = analyze(single, angles, solver, profile=profile)
        a = analyze_assembly(assembly, angles, solver, profiles=[profile])
        for name in ("lag_arcsec", "lead_arcsec", "clearance_mm", "contact_pin_lag", "contact_pin_lead"):
            assert np.array_equal(getattr(s, name), getattr(a, name), equal_nan=True), (solver, name)


def test_no_traced_disk_is_the_parametric_kernel_bit_for_bit():
    g = assembly_from_errors(DESIGN, MOD, disks=2, disk_errors=[{"D_A": 0.004, "Fp": 0.01}, {"Fp": 0.005}],
                             output=OUTPUT, **_pin_errors(3))
    angles = input_grid_deg(0.0, 360.0, 3.0)
    ref = analyze_assembly(g, angles, "exact")
    got = analyze_assembly(g, angles, "exact", profiles=[None, None])
    assert np.array_equal(ref.lag_arcsec, got.lag_arcsec, equal_nan=True)
    # the measured dispatch with every disk parametric: the same bits as the parametric kernel
    from engine.assembly_measured import _curves
    curves = _curves(g, [None, None], np.deg2rad(angles), "exact")
    assert np.array_equal(curves[7] * RAD_TO_ARCSEC, ref.lag_arcsec, equal_nan=True)
    m = measured_assembly_maxima(g, [None, None], input_grid_deg(0.0, 360.0, 1.0))
    p = evaluate_assemblies(g, input_grid_deg(0.0, 360.0, 1.0), "exact", refine=True)
    for key in ("max_ke_arcsec", "max_backlash_arcsec", "min_clearance_mm"):
        assert m[key] == float(p[key][0]), key


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(disks=st.lists(disk, min_size=2, max_size=2), output=st.booleans(), seed=st.integers(0, 1000))
def test_refined_maxima_on_traces_match_the_parametric_refined_maxima(disks, output, seed):
    g = assembly_from_errors(DESIGN, MOD, disks=2, disk_errors=disks, output=OUTPUT if output else None,
                             **_pin_errors(seed))
    grid = input_grid_deg(0.0, 360.0, 1.0)
    p = evaluate_assemblies(g, grid, "exact", refine=True)
    assume(p["min_clearance_mm"][0] > 1e-4 and not p["is_binding"][0])
    m = measured_assembly_maxima(g, [_trace(e) for e in disks], grid)
    grid_only = measured_assembly_maxima(g, [_trace(e) for e in disks], grid, refine=False)
    assert m["max_ke_arcsec"] >= grid_only["max_ke_arcsec"] - 1e-9
    assert abs(m["max_ke_arcsec"] - p["max_ke_arcsec"][0]) < 2 * EXACT_TOL_ARCSEC
    assert abs(m["max_backlash_arcsec"] - p["max_backlash_arcsec"][0]) < 2 * EXACT_TOL_ARCSEC
    assert abs(m["min_clearance_mm"] - p["min_clearance_mm"][0]) < 1e-6
    assert m["n_evaluations"] > 0


def test_refinement_finds_a_maximum_between_grid_angles():
    """A bump on one tooth of disk 2: refined from a coarse grid ≥ a dense scan − tol."""
    teeth = synthetic_trace(DESIGN, MOD, points_per_tooth=POINTS_PER_TOOTH)
    base = measured_profile(teeth, DESIGN, MOD)
    k = 3
    n = teeth[k].shape[0]
    w = np.exp(-0.5 * ((np.arange(n) - 0.2 * n) / (0.04 * n)) ** 2) * 0.004
    teeth[k] = teeth[k] + w[:, None] * teeth[k] / np.linalg.norm(teeth[k], axis=1)[:, None]  # 4 µm outwards
    bumped = measured_profile(teeth, DESIGN, MOD)
    g = assembly_from_errors(DESIGN, MOD, disks=2, output=OUTPUT, **_pin_errors(5))
    coarse = measured_assembly_maxima(g, [base, bumped], input_grid_deg(0.0, 360.0, 1.0))
    dense = analyze_assembly(g, input_grid_deg(0.0, 360.0, 0.02), "exact", profiles=[base, bumped])
    assert coarse["max_backlash_arcsec"] >= dense.max_backlash_arcsec - 2e-4
    assert coarse["max_ke_arcsec"] >= dense.max_ke_arcsec - 4e-4
    assert coarse["max_ke_arcsec"] <= dense.max_ke_arcsec + 0.5
    unbumped = measured_assembly_maxima(g, [base, base], input_grid_deg(0.0, 360.0, 1.0))
    assert coarse["max_ke_arcsec"] > unbumped["max_ke_arcsec"] + 1.0  # the bump is in contact
