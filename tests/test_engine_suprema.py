"""One supremum method for every reducer model (engine/suprema.py): a reducer held as either type, on
either solver, parametric or traced, gets its suprema from the one refinement; they are never below
the grid's maxima."""
import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from engine.analysis import analyze, input_grid_deg
from engine.assembly_batch import evaluate_assemblies
from engine.batch import evaluate
from engine.assembly import OutputDesign, analyze_assembly, assembly_from_errors
from engine.geometry import Design, GeometryError, Modification, geometry_from_errors
from engine.measured_profile import measured_profile, synthetic_trace
from engine.suprema import KEYS, METHOD, reducer_suprema

THESIS, MOD = Design(10, 30.0, 3.0, 1.1), Modification(0.01, 0.03)
PINS = dict(A_Rrp=np.linspace(-0.002, 0.002, 11), Re=np.full(11, 0.001), Re_theta=np.linspace(0, 6, 11))
DISK = dict(D_A=0.003, Fp=-0.004, A_A=0.001)


def _same(a: dict, b: dict) -> bool:
    return all(np.array_equal(a[k], b[k], equal_nan=True) for k in KEYS + ("n_evaluations",))


def test_a_single_disk_and_its_one_disk_assembly_get_the_same_suprema_bit_for_bit():
    g = geometry_from_errors(THESIS, MOD, **DISK, **PINS)
    a = assembly_from_errors(THESIS, MOD, disk_errors=[DISK], **PINS)
    for solver in ("exact", "tpdpm"):
        one = reducer_suprema(0.0, 360.0, geometry=g, solver=solver)
        asm = reducer_suprema(0.0, 360.0, assembly=a, solver=solver)
        assert one["method"] == asm["method"] == METHOD and one["solver"] == asm["solver"] == solver
        assert _same(one, asm), (solver, one, asm)
        assert one["n_evaluations"] > 0  # it did refine


def test_a_traced_single_disk_and_its_one_disk_assembly_get_the_same_suprema():
    g = geometry_from_errors(THESIS, MOD, A_A=0.001, **PINS)
    a = assembly_from_errors(THESIS, MOD, disk_errors=[dict(A_A=0.001)], **PINS)
    profile = measured_profile(synthetic_trace(THESIS, MOD, D_A=0.002, points_per_tooth=120), THESIS, MOD)
    for solver in ("exact", "tpdpm"):
        one = reducer_suprema(0.0, 360.0, geometry=g, profile=profile, solver=solver)
        asm = reducer_suprema(0.0, 360.0, assembly=a, profiles=[profile], solver=solver)
        assert _same(one, asm), solver
        # the trace is the disk's profile: not its parametric suprema
        assert one["max_backlash_arcsec"] != reducer_suprema(0.0, 360.0, geometry=g, solver=solver)["max_backlash_arcsec"]


def test_tpdpm_refines_on_tpdpm_for_one_disk_as_for_an_assembly():
    g = geometry_from_errors(THESIS, MOD, **DISK, **PINS)
    exact, tpdpm = (reducer_suprema(0.0, 360.0, geometry=g, solver=s) for s in ("exact", "tpdpm"))
    grid = analyze(g, input_grid_deg(0.0, 360.0, 1.0), "tpdpm")
    assert tpdpm["solver"] == "tpdpm" and exact["max_ke_arcsec"] != tpdpm["max_ke_arcsec"]
    assert tpdpm["max_ke_arcsec"] >= grid.max_ke_arcsec and tpdpm["max_backlash_arcsec"] >= grid.max_backlash_arcsec


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data(), st.integers(1, 3), st.sampled_from(["exact", "tpdpm"]), st.booleans(), st.booleans())
def test_refined_maxima_are_never_below_the_grid_maxima(data, disks, solver, with_output, as_single):
    """Whatever the reducer kind: KE and backlash not below the 1° grid's, the clearance not above it
    (the grid's summary as the kernels compute it: exactly, no slack)."""
    pin = lambda tz: np.array(data.draw(st.lists(st.floats(-tz / 2, tz / 2), min_size=11, max_size=11)))
    pins = dict(A_Rrp=pin(0.004), A_Rp=pin(0.003), Re=np.abs(pin(0.003)), Re_theta=np.abs(pin(12.0)))
    de = [dict(D_A=data.draw(st.floats(-0.006, 0.006)), Fp=data.draw(st.floats(-0.008, 0.008)),
               A_A=data.draw(st.floats(-0.002, 0.002))) for _ in range(disks)]
    mod = Modification(0.01, data.draw(st.floats(0.01, 0.04)))
    grid_deg = input_grid_deg(0.0, 360.0, 1.0)
    try:
        if as_single and disks == 1 and not with_output:
            g = geometry_from_errors(THESIS, mod, **de[0], **pins).validate()
            got = reducer_suprema(0.0, 360.0, geometry=g, solver=solver)
            grid = evaluate(g, grid_deg, solver)
        else:
            output = OutputDesign(6, 16.0, 2.0, 2.0 + 1.1 + 0.01) if with_output else None
            a = assembly_from_errors(THESIS, mod, disks=disks, disk_errors=de, output=output, **pins).validate()
            got = reducer_suprema(0.0, 360.0, assembly=a, solver=solver)
            grid = evaluate_assemblies(a, grid_deg, solver)
    except GeometryError:
        assume(False)
    for key in ("max_ke_arcsec", "max_backlash_arcsec"):
        if not np.isnan(grid[key][0]):
            assert got[key] >= grid[key][0], key
    assert got["min_clearance_mm"] <= grid["min_clearance_mm"][0]


def test_the_single_disk_is_the_one_disk_assembly_with_the_ideal_output():
    """AssemblyGeometry.of_single_disk: a view with a disk axis; disk(0) gives the reducer back and the
    grid curves are the single disk's bit for bit, both solvers."""
    from engine.assembly import AssemblyGeometry

    g = geometry_from_errors(THESIS, MOD, **DISK, **PINS)
    a = AssemblyGeometry.of_single_disk(g)
    assert a.disks == 1 and a.n == 1 and not a.has_output
    back = a.disk(0)
    for field in ("pin_x_mm", "pin_radius_mm", "profile_Rg_mm", "profile_eg_mm", "crank_eccentricity_mm",
                  "tooth_angle_rad"):
        assert np.array_equal(getattr(back, field), getattr(g, field)), field
    grid = input_grid_deg(0.0, 360.0, 1.0)
    for solver in ("exact", "tpdpm"):
        one, asm = analyze(g, grid, solver), analyze_assembly(a, grid, solver)
        assert np.array_equal(one.lag_arcsec, asm.lag_arcsec, equal_nan=True)
        assert np.array_equal(one.lead_arcsec, asm.lead_arcsec, equal_nan=True)
        assert one.min_clearance_mm == asm.min_clearance_mm
