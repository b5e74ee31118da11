"""Property tests (hypothesis) of the contact kernels on random reducers, and the naive twin."""
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

import naive
from engine.analysis import analyze, input_grid_deg
from engine.geometry import Design, GeometryError, Modification, geometry_from_errors

GRID = input_grid_deg(0.0, 360.0, 5.0)
SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def designs(draw):
    nc = draw(st.integers(6, 24))
    Rp = draw(st.floats(20.0, 60.0))
    Rrp = draw(st.floats(0.06, 0.12)) * Rp
    e = draw(st.floats(0.025, 0.045)) * Rp
    d = Design(nc, Rp, Rrp, e)
    try:  # keep designs whose profile is not undercut
        geometry_from_errors(d, Modification(0.0, 0.0)).validate()
    except GeometryError:
        assume(False)
    return d


@st.composite
def modifications(draw):
    """Class-2 style modifications: 0.002 ≤ dRrp − dRp ≤ 0.03 (thesis Ch. 4)."""
    dRp = draw(st.floats(-0.01, 0.03))
    return Modification(dRp, dRp + draw(st.floats(0.002, 0.03)))


def table_4_3_errors(draw, np_):
    """Errors within ±TZ/2 of the thesis Table 4-3 tolerance zones (Ns = 1000 row)."""
    pin = lambda tz: np.array(draw(st.lists(st.floats(-tz / 2, tz / 2), min_size=np_, max_size=np_)))
    return dict(
        A_Rrp=pin(0.0025), A_Rp=pin(0.0015), Re=np.abs(pin(0.0015)),
        Re_theta=np.array(draw(st.lists(st.floats(0, 2 * np.pi), min_size=np_, max_size=np_))),
        D_A=draw(st.floats(-0.0061, 0.0061)), Fp=draw(st.floats(-0.0083, 0.0083)), A_A=draw(st.floats(-0.002, 0.002)),
    )


@SETTINGS
@given(designs())
def test_no_modification_no_error_is_exact_mesh(design):
    a = analyze(geometry_from_errors(design, Modification(0.0, 0.0)), GRID)
    assert not a.interference
    assert a.max_ke_arcsec < 1e-6 and a.max_backlash_arcsec < 1e-6
    assert np.abs(a.clearance_mm).max() < 1e-9


@SETTINGS
@given(designs(), modifications(), st.floats(0.001, 0.02))
def test_uniform_pin_radius_error_equals_equidistant_modification(design, mod, delta):
    """Pins smaller by δ give the same clearances as a profile moved in by dRrp = δ (g = d + rg − r)."""
    pins_smaller = geometry_from_errors(design, mod, A_Rrp=np.full(design.np, -delta))
    profile_in = geometry_from_errors(design, Modification(mod.dRp, mod.dRrp + delta))
    a, b = analyze(pins_smaller, GRID), analyze(profile_in, GRID)
    assert a.interference == b.interference
    np.testing.assert_allclose(a.lag_arcsec, b.lag_arcsec, atol=1e-6)
    np.testing.assert_allclose(a.lead_arcsec, b.lead_arcsec, atol=1e-6)


@SETTINGS
@given(designs(), modifications(), st.floats(0.05, 1.0))
@example(Design(15, 20.0, 1.25, 0.859375), Modification(-0.0078125, -0.00390625), 1.0)
def test_uniform_radial_pin_shift_equals_pin_circle_modification(design, mod, fraction):
    """Pins moved in by s ≈ a profile generated on a pin circle larger by dRp = s.

    Equal to first order: after rescaling the first layout by Rp/(Rp − s) (angles are scale-free, see
    the test below) the two differ only by e and Rrp changed by the factor s/Rp, which moves the angles
    by a few (s/Rp) times the largest angle of the curve (worst seen over 300 random designs: 4.6×).
    Near zero net clearance the second-order terms are of the same size as that first-order bound
    (hypothesis found 10.08× at 7″ angles, a difference of 0.0069″): a 0.01″ floor covers them.
    """
    # keep dRrp − dRp ≥ 0.002 after the shift: at zero net clearance the angles themselves are
    # second order and a first-order equivalence says nothing
    shift = fraction * (mod.dRrp - mod.dRp - 0.002)
    assume(shift > 1e-4)
    pins_in = geometry_from_errors(design, mod, A_Rp=np.full(design.np, -shift))
    circle_out = geometry_from_errors(design, Modification(mod.dRp + shift, mod.dRrp))
    a, b = analyze(pins_in, GRID), analyze(circle_out, GRID)
    assume(not a.interference and not b.interference)
    scale = shift / design.Rp
    for x, y in ((a.lag_arcsec, b.lag_arcsec), (a.lead_arcsec, b.lead_arcsec)):
        assert np.max(np.abs(x - y)) <= 10 * scale * max(np.abs(x).max(), np.abs(y).max()) + 0.01


@SETTINGS
@given(designs(), modifications(), st.floats(0.5, 3.0))
def test_angles_are_invariant_under_scaling_the_whole_reducer(design, mod, factor):
    g = geometry_from_errors(design, mod, A_Rrp=np.linspace(-0.001, 0.001, design.np), D_A=0.001, A_A=-0.0005)
    scaled = g.__class__(g.nc, *(getattr(g, f) * (1.0 if f == "tooth_angle_rad" else factor)
                               for f in ("pin_x_mm", "pin_y_mm", "pin_radius_mm", "profile_Rg_mm", "profile_rg_mm",
                                         "profile_eg_mm", "crank_eccentricity_mm", "tooth_angle_rad")))
    a, b = analyze(g, GRID), analyze(scaled, GRID)
    np.testing.assert_allclose(a.lag_arcsec, b.lag_arcsec, atol=1e-6)
    np.testing.assert_allclose(a.lead_arcsec, b.lead_arcsec, atol=1e-6)
    np.testing.assert_allclose(a.clearance_mm * factor, b.clearance_mm, atol=1e-9)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_exact_and_tpdpm_agree_within_one_arcsec(data):
    design = Design(10, 30.0, 3.0, 1.1)
    mod = data.draw(modifications())
    g = geometry_from_errors(design, mod, **table_4_3_errors(data.draw, design.np))
    a, b = analyze(g, GRID, "exact"), analyze(g, GRID, "tpdpm")
    assume(not a.interference and not b.interference)
    assert abs(a.max_ke_arcsec - b.max_ke_arcsec) <= 1.0
    assert abs(a.max_backlash_arcsec - b.max_backlash_arcsec) <= 1.0
    # TPDPM's answer is the last free 0.1″ candidate: never past the exact contact, at most ~0.1″ short
    assert np.all(np.abs(b.lag_arcsec) <= np.abs(a.lag_arcsec) + 1e-6)
    assert np.all(np.abs(a.lag_arcsec) - np.abs(b.lag_arcsec) <= 0.15)
    assert np.all(np.abs(a.lead_arcsec) - np.abs(b.lead_arcsec) <= 0.15)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(designs(), modifications(), st.integers(0, 2**32 - 1))
@example(Design(21, 20.0, 1.9921875, 0.8040147127987598), Modification(0.0, 0.015625), 0)
@example(Design(21, 20.0, 2.0, 0.8040147127987598), Modification(-0.005125932236111951, 0.010499067763888049), 0)
@example(Design(15, 20.0, 1.2109375, 0.546875), Modification(0.0, 0.014885488607631506), 15)
@example(Design(15, 20.0, 1.2, 0.546875), Modification(0.0, 0.0132), 15)
def test_exact_finds_the_first_contact_on_random_reducers_with_large_errors(design, mod, seed):
    """Errors of 2 µm σ on every part: contacts may jump to pins with no first-order approach
    (e.g. the pin in the valley); exact must still agree with TPDPM's independent candidate scan.

    The errors may undercut the profile (a larger eg sharpens the shoulders beside each valley of a
    strongly curved design below rg). The parallel curve then loops there, and TPDPM's discrete points
    on the loop, which is no material, meet the pin up to a few tenths of an arcsec before exact, whose
    clearance is to the pin-centre trochoid: there TPDPM may only be earlier, never later.
    """
    rng = np.random.default_rng(seed)
    n = design.np
    g = geometry_from_errors(design, mod, A_Rrp=rng.normal(0, 0.002, n), A_Rp=rng.normal(0, 0.002, n),
                             Re=np.abs(rng.normal(0, 0.002, n)), Re_theta=rng.uniform(0, 2 * np.pi, n),
                             D_A=rng.normal(0, 0.005), Fp=rng.normal(0, 0.01), A_A=rng.normal(0, 0.002))
    a, b = analyze(g, GRID, "exact"), analyze(g, GRID, "tpdpm")
    try:
        g.validate()
        undercut = False
    except GeometryError:
        undercut = True
    if undercut:
        assert np.all(np.isnan(b.lag_arcsec) | ~np.isnan(a.lag_arcsec))  # free for TPDPM: free for exact
        ok = ~np.isnan(b.lag_arcsec)
        for x, y in ((a.lag_arcsec[ok], b.lag_arcsec[ok]), (a.lead_arcsec[ok], b.lead_arcsec[ok])):
            assert np.all(np.abs(y) <= np.abs(x) + 0.15)
        return
    assert np.array_equal(np.isnan(a.lag_arcsec), np.isnan(b.lag_arcsec))
    ok = ~np.isnan(a.lag_arcsec)
    assert np.all(np.abs(a.lag_arcsec[ok] - b.lag_arcsec[ok]) <= 0.15)
    assert np.all(np.abs(a.lead_arcsec[ok] - b.lead_arcsec[ok]) <= 0.15)


@SETTINGS
@given(designs(), modifications(), st.floats(0.001, 0.01))
def test_backlash_grows_with_dRrp(design, mod, extra):
    a = analyze(geometry_from_errors(design, mod), GRID)
    b = analyze(geometry_from_errors(design, Modification(mod.dRp, mod.dRrp + extra)), GRID)
    assume(not a.interference)
    assert not b.interference
    assert np.all(b.backlash_arcsec > a.backlash_arcsec)
    assert b.max_backlash_arcsec > a.max_backlash_arcsec


def test_closed_form_minimum_backlash_of_pure_equidistant_modification():
    """dRp = 0, dRrp = δ: the smallest backlash over the cycle is 2δ/(e·nc) rad (DESIGN.md §7)."""
    design = Design(10, 30.0, 3.0, 1.1)
    for delta in (0.005, 0.01, 0.02):
        a = analyze(geometry_from_errors(design, Modification(0.0, delta)), input_grid_deg(0, 360 / 11, 0.01))
        expected = 2 * delta / (design.e * design.nc) * 180 / np.pi * 3600
        assert abs(a.backlash_arcsec.min() - expected) / expected < 1e-3


@given(data=st.data(), design=designs(), phi1_deg=st.floats(0.0, 360.0))
@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
def test_kernels_match_naive_twin(data, design, phi1_deg):
    """Pin clearances and lag/lead of both kernels against the dense-polygon scan in tests/naive.py,
    on random reducers (Table 4-3 errors, class-2 modifications) at random input angles."""
    dRp = data.draw(st.floats(0.0, 0.02))
    mod = Modification(dRp, dRp + data.draw(st.floats(0.004, 0.02)))
    g = geometry_from_errors(design, mod, **table_4_3_errors(data.draw, design.np))
    try:
        g.validate()
    except GeometryError:
        assume(False)
    phi1 = np.deg2rad(phi1_deg)
    clearances = naive.pin_clearances(g, phi1)
    assume(clearances.min() > 1e-5)  # away from the interference boundary, where both sides may round
    exact = analyze(g, [phi1_deg], "exact")
    tpdpm = analyze(g, [phi1_deg], "tpdpm")
    assert abs(exact.clearance_mm[0] - clearances.min()) < 1e-6
    lag, lead = naive.lag_lead(g, phi1, step=4e-5, limit=0.05)
    arcsec = 180 / np.pi * 3600
    assert abs(exact.lag_arcsec[0] - lag * arcsec) < 0.01
    assert abs(exact.lead_arcsec[0] - lead * arcsec) < 0.01
    assert abs(tpdpm.lag_arcsec[0] - lag * arcsec) < 0.15
    assert abs(tpdpm.lead_arcsec[0] - lead * arcsec) < 0.15
