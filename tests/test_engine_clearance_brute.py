"""Pin clearances of the exact kernel against a brute-force trochoid sampling (tests/trochoid_brute.py)
on random reducers, strongly curved ones (K1 = e·np/Rp up to 0.9, nc = 21, Rp = 20) included."""
import math

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import naive
import trochoid_brute
from engine.analysis import analyze
from engine.geometry import Design, Modification, geometry_from_errors, min_convex_curvature_radius
from engine.profile_numba import nominal_contact_parameter, pin_clearance
from engine.records import PARAMETRIC, Profile

TOL_MM = 1e-9
CASE_1 = (Design(21, 20.0, 1.9921875, 0.8040147127987598), Modification(0.0, 0.015625))
CASE_2 = (Design(21, 20.0, 2.0, 0.8040147127987598), Modification(-0.005125932236111951, 0.010499067763888049))


def with_errors(design, mod, seed):
    """2 µm σ on every part (the large-error property test's model)."""
    rng = np.random.default_rng(seed)
    n = design.np
    return geometry_from_errors(design, mod, A_Rrp=rng.normal(0, 0.002, n), A_Rp=rng.normal(0, 0.002, n),
                                Re=np.abs(rng.normal(0, 0.002, n)), Re_theta=rng.uniform(0, 2 * np.pi, n),
                                D_A=rng.normal(0, 0.005), Fp=rng.normal(0, 0.01), A_A=rng.normal(0, 0.002))


@st.composite
def curved_designs(draw):
    """nc, Rp, K1 = e·np/Rp in [0.3, 0.9]; pins shrunk below the trochoid's smallest convex radius if
    the nominal profile would be undercut."""
    nc = draw(st.sampled_from([6, 10, 15, 21, 24]))
    Rp = draw(st.sampled_from([20.0, 30.0, 60.0]))
    e = draw(st.floats(0.3, 0.9)) * Rp / (nc + 1)
    Rrp = draw(st.floats(0.06, 0.12)) * Rp
    rho = float(min_convex_curvature_radius(Rp, e, nc)[0])
    return Design(nc, Rp, min(Rrp, 0.99 * rho), e)


@st.composite
def modifications(draw):
    """dRp in [−0.03, 0.03] and dRrp − dRp in [0.002, 0.03]: pins larger and smaller than rg."""
    dRp = draw(st.floats(-0.03, 0.03))
    return Modification(dRp, dRp + draw(st.floats(0.002, 0.03)))


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(curved_designs(), modifications(), st.integers(0, 2**32 - 1),
       st.lists(st.integers(0, 360), min_size=3, max_size=3))
@example(*CASE_2, 0, [185, 10, 65])  # a valley pin's foot iteration left for another tooth
@example(*CASE_1, 0, [0, 120, 65])  # valley pins facing the gap between two turned teeth
def test_pin_clearance_matches_brute_force(design, mod, seed, angles_deg):
    """Every pin's clearance from its nominal contact parameter (the exact kernel's cold start), and the
    exact analysis's smallest clearance (warm starts along a 1° grid), equal the brute force to 1e-9 mm.
    The errors may undercut the profile: both sides measure to the pin-centre trochoid."""
    g = with_errors(design, mod, seed)
    px, py, pr, Rg, rg, eg, ea, teeth, nc = g.kernel_args(0)
    grid = np.arange(0.0, 361.0)  # 1° steps: warm starts
    curves = analyze(g, grid, "exact")
    for angle in angles_deg:
        phi1 = math.radians(angle)
        expected = trochoid_brute.pin_clearances(g, phi1)
        ocx, ocy = ea * math.cos(phi1), ea * math.sin(phi1)
        prof = Profile(PARAMETRIC, nc, Rg, rg, eg, np.ascontiguousarray(teeth), True, 0.0, np.zeros((1, 2)),
                       np.zeros(1, np.int64), np.zeros((1, 1, 4)), np.zeros((1, 1, 4)))
        got = np.array([pin_clearance(prof, px[j], py[j], pr[j], ocx, ocy, phi1 / nc,
                                      nominal_contact_parameter(px[j], py[j], phi1, nc))[0]
                        for j in range(design.np)])
        np.testing.assert_allclose(got, expected, rtol=0, atol=TOL_MM)
        assert abs(curves.clearance_mm[angle] - expected.min()) < TOL_MM


def test_naive_twin_signs_the_pins_of_a_strongly_curved_design_outside():
    """On a profile whose parallel curve loops near the valleys (K1 = 0.88, undercut by D_A) the nearest
    polygon point may lie on a reversed stretch; the twin must still see the pins outside the disk."""
    g = with_errors(*CASE_2, 0)
    for angle in (10.0, 65.0, 140.0, 185.0):
        phi1 = math.radians(angle)
        twin = naive.pin_clearances(g, phi1)
        brute = trochoid_brute.pin_clearances(g, phi1)
        assert twin.min() > 0.0
        # the polygon also sees the loop, up to ~3e-5 mm nearer the pin than the trochoid's parallel point
        assert np.all(twin <= brute + 1e-7) and np.all(brute - twin < 1e-4)
