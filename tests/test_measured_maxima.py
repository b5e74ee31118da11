"""Refined maxima on measured profiles (engine/measured_maxima.py) against dense scans and the parametric kernel."""
import math

import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st

from engine import Design, Modification, analyze, geometry_from_errors, input_grid_deg
from engine.maxima import maxima
from engine.measured_maxima import DEFAULT_TOL_ARCSEC, DEFAULT_TOL_MM, measured_maxima
from engine.measured_profile import measured_profile, synthetic_trace

DESIGN, MOD = Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1), Modification(0.02, 0.03)


def _geometry(design, mod, D_A=0.0, Fp=0.0):
    return geometry_from_errors(design, mod, D_A=D_A, Fp=Fp, A_A=0.002)


def _wavy(teeth, amplitude_mm, waves, phase):
    """The trace with a form waviness of ``waves`` periods per tooth added along the radius."""
    out = []
    for t in teeth:
        s = np.linspace(0.0, 1.0, len(t))
        radial = t / np.linalg.norm(t, axis=1)[:, None]
        out.append(t + amplitude_mm * np.sin(2 * np.pi * (waves * s + phase))[:, None] * radial)
    return out


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(amplitude_um=st.floats(0.0, 6.0), waves=st.integers(1, 8), phase=st.floats(0.0, 1.0),
       offset_um=st.floats(-3.0, 3.0), D_A_um=st.floats(-5.0, 5.0))
def test_refined_maxima_bound_a_dense_scan(amplitude_um, waves, phase, offset_um, D_A_um):
    teeth = synthetic_trace(DESIGN, MOD, D_A=D_A_um * 1e-3, points_per_tooth=200, centre_mm=(offset_um * 1e-3, 0.0))
    profile = measured_profile(_wavy(teeth, amplitude_um * 1e-3, waves, phase), DESIGN, MOD)
    geometry = _geometry(DESIGN, MOD)
    got = measured_maxima(geometry, profile, 0.0, 360.0)
    dense = analyze(geometry, input_grid_deg(0.0, 360.0, 0.01), "exact", profile=profile)
    grid = analyze(geometry, input_grid_deg(0.0, 360.0, 1.0), "exact", profile=profile)
    assert got["method"] == "refined" and (got["is_interfering"] or not dense.interference)
    for key, ref in (("max_ke_arcsec", dense.max_ke_arcsec), ("max_backlash_arcsec", dense.max_backlash_arcsec)):
        # a supremum within 2·tol: not below any angle of the dense scan, and above it by no more than
        # the dense scan's own step can miss (slope × half a 0.01° step)
        assert got[key] >= ref - 2 * DEFAULT_TOL_ARCSEC, key
        assert got[key] <= ref + 0.1, key
        assert got[key] >= (grid.max_ke_arcsec if key == "max_ke_arcsec" else grid.max_backlash_arcsec) - 1e-9
    # within the refinement's clearance tolerance of the dense scan's minimum (1e-7 mm)
    assert got["min_clearance_mm"] <= dense.min_clearance_mm + DEFAULT_TOL_MM
    assert got["min_clearance_mm"] >= dense.min_clearance_mm - 1e-5
    # where it says the extrema lie, the kernel gives them back
    at = analyze(geometry, [got["backlash_argmax_deg"]], "exact", profile=profile)
    assert math.isclose(at.backlash_arcsec[0], got["max_backlash_arcsec"], abs_tol=1e-9)


def test_refined_maxima_on_a_trace_equal_the_parametric_refined_maxima():
    """A trace of a parametric profile (400 points per tooth): the two refined suprema agree to the
    measured kernel's accuracy (0.05″, docs/measured-profiles.md)."""
    for nc, D_A, Fp in ((10, 0.004, 0.006), (14, -0.003, 0.01)):
        design = Design(nc=nc, Rp=30.0, Rrp=3.0, e=1.1 if nc == 10 else 0.8)
        profile = measured_profile(synthetic_trace(design, MOD, D_A=D_A, Fp=Fp, points_per_tooth=400), design, MOD)
        geometry = _geometry(design, MOD, D_A=D_A, Fp=Fp)
        got = measured_maxima(geometry, profile, 0.0, 360.0)
        ref = maxima(geometry, 0.0, 360.0)
        assert abs(got["max_ke_arcsec"] - ref["max_ke_arcsec"][0]) < 0.05
        assert abs(got["max_backlash_arcsec"] - ref["max_backlash_arcsec"][0]) < 0.05
        assert abs(got["min_clearance_mm"] - ref["min_clearance_mm"][0]) < 1e-5


def test_refined_maxima_refuse_a_batch():
    geometry = _geometry(DESIGN, MOD)
    profile = measured_profile(synthetic_trace(DESIGN, MOD, points_per_tooth=60), DESIGN, MOD)
    try:
        measured_maxima(geometry[np.array([0, 0])], profile)
    except ValueError as exc:
        assert "one reducer" in str(exc)
    else:
        raise AssertionError("a batch of two was accepted")
