"""TPDPM on a pin sitting in a valley whose two flanks belong to differently turned teeth."""
import numpy as np
import pytest

import naive
from engine.analysis import RAD_TO_ARCSEC, analyze
from engine.geometry import Design, Modification, geometry_from_errors


def large_errors(design, mod, seed):
    """The 2 µm σ error model of test_exact_finds_the_first_contact_on_random_reducers_with_large_errors."""
    rng = np.random.default_rng(seed)
    n = design.np
    return geometry_from_errors(design, mod, A_Rrp=rng.normal(0, 0.002, n), A_Rp=rng.normal(0, 0.002, n),
                                Re=np.abs(rng.normal(0, 0.002, n)), Re_theta=rng.uniform(0, 2 * np.pi, n),
                                D_A=rng.normal(0, 0.005), Fp=rng.normal(0, 0.01), A_A=rng.normal(0, 0.002))


@pytest.mark.parametrize("Rrp, dRrp, input_deg", [
    (1.2109375, 0.014885488607631506, 315.0),
    (1.2, 0.0132, 225.0),
])
def test_tpdpm_finds_the_lead_contact_on_the_tooth_across_the_valley(Rrp, dRrp, input_deg):
    """The pin's nearest discrete point on one flank moves away while the other flank, on the next
    tooth, closes in: TPDPM's lead stops within one 0.1″ candidate of the exact contact."""
    g = large_errors(Design(15, 20.0, Rrp, 0.546875), Modification(0.0, dRrp), 15)
    exact, tpdpm = analyze(g, [input_deg], "exact"), analyze(g, [input_deg], "tpdpm")
    for x, y in ((exact.lag_arcsec[0], tpdpm.lag_arcsec[0]), (exact.lead_arcsec[0], tpdpm.lead_arcsec[0])):
        assert abs(y) <= abs(x) + 1e-6
        assert abs(x) - abs(y) <= 0.15
    assert tpdpm.contact_pin_lead[0] == exact.contact_pin_lead[0]


def test_tpdpm_lead_across_the_valley_matches_the_naive_twin():
    g = large_errors(Design(15, 20.0, 1.2, 0.546875), Modification(0.0, 0.0132), 15)
    _, lead = naive.lag_lead(g, np.deg2rad(225.0), step=4e-5, limit=0.05)
    tpdpm = analyze(g, [225.0], "tpdpm")
    assert 0.0 <= lead * RAD_TO_ARCSEC - tpdpm.lead_arcsec[0] <= 0.15
