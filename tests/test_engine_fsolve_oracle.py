"""The exact kernel against the classic fsolve TCA (tests/fsolve_tca.py), on the thesis reference case."""
from pathlib import Path

import numpy as np

from engine.analysis import RAD_TO_ARCSEC, analyze
from engine.casefile import load_case
from fsolve_tca import fsolve_tca

CASE = Path(__file__).resolve().parents[1] / "data" / "examples" / "cases" / "appendix1_set1.json"


def test_exact_kernel__agrees_with_the_classic_tca():
    g = load_case(CASE).geometry
    angles = np.array([0.0, 17.0, 90.0, 203.0, 331.0])
    lag, lead = fsolve_tca(g, angles)
    exact = analyze(g, angles, "exact")
    np.testing.assert_allclose(lag * RAD_TO_ARCSEC, exact.lag_arcsec, atol=1e-3)
    np.testing.assert_allclose(lead * RAD_TO_ARCSEC, exact.lead_arcsec, atol=1e-3)
