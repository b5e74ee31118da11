"""Both kernels against the independent reference cases (tests/data/reference, copied from shared/).

exact: max KE and max backlash within 0.01″, every curve point within 0.05″, nulls exactly where the
reference has them, same interference flag. tpdpm: maxima within 1″ (the thesis's claim), same flag.
"""
import json

import numpy as np
import pytest

from conftest import REFERENCE
from engine.analysis import analyze, input_grid_deg
from engine.casefile import load_case

CASES = sorted((REFERENCE / "cases").glob("*.json"))


def _reference(case_path):
    r = json.loads((REFERENCE / "results" / case_path.name).read_text())
    return r, {k: np.array([np.nan if v is None else v for v in r[k]], float)
               for k in ("input_deg", "ke_arcsec", "lag_arcsec", "lead_arcsec", "backlash_arcsec")}


def test_reference_cases_are_present():
    """Every case loads and has its result, whose curves are consistent with themselves and the case."""
    assert len(CASES) >= 20
    assert sorted(p.name for p in (REFERENCE / "results").glob("*.json")) == [p.name for p in CASES]
    for case_path in CASES:
        case = load_case(case_path)
        r, c = _reference(case_path)
        assert r["case"] == case_path.stem
        np.testing.assert_allclose(c["input_deg"], input_grid_deg(**case.input), atol=1e-9)
        assert all(len(r[k]) == len(r["input_deg"]) for k in ("contact_pin_lag", "contact_pin_lead", "clearance_mm"))
        bad = np.isnan(c["lag_arcsec"])
        assert r["interference"] == bool(bad.any()) and r["n_interfering_angles"] == int(bad.sum())
        assert all(np.array_equal(np.isnan(c[k]), bad) for k in ("ke_arcsec", "lead_arcsec", "backlash_arcsec"))
        if bad.all():
            assert r["max_ke_arcsec"] is None
            continue
        ok = ~bad
        np.testing.assert_allclose(c["backlash_arcsec"][ok], c["lead_arcsec"][ok] - c["lag_arcsec"][ok], atol=1e-6)
        np.testing.assert_allclose(r["max_ke_arcsec"], np.ptp(c["lag_arcsec"][ok]), atol=1e-6)
        np.testing.assert_allclose(r["max_backlash_arcsec"], c["backlash_arcsec"][ok].max(), atol=1e-6)
        assert r["max_ke_arcsec"] >= 0 and r["max_backlash_arcsec"] > 0


@pytest.mark.parametrize("case_path", CASES, ids=lambda p: p.stem)
def test_exact_matches_reference(case_path):
    case = load_case(case_path)
    r, curves = _reference(case_path)
    a = analyze(case.geometry, input_grid_deg(**case.input), "exact")
    np.testing.assert_allclose(a.input_deg, curves["input_deg"])
    assert a.interference == r["interference"]
    assert a.n_interfering_angles == r["n_interfering_angles"]
    keys = ("backlash_arcsec",) if r["interference"] else ("ke_arcsec", "lag_arcsec", "lead_arcsec", "backlash_arcsec")
    for key in keys:
        got, want = getattr(a, key), curves[key]
        assert np.array_equal(np.isnan(got), np.isnan(want)), key
        ok = ~np.isnan(want)
        assert np.max(np.abs(got[ok] - want[ok]), initial=0.0) <= 0.05, key
    if not r["interference"]:
        assert abs(a.max_ke_arcsec - r["max_ke_arcsec"]) <= 0.01
        assert abs(a.max_backlash_arcsec - r["max_backlash_arcsec"]) <= 0.01
        np.testing.assert_array_equal(a.contact_pin_lag, r["contact_pin_lag"])
        np.testing.assert_array_equal(a.contact_pin_lead, r["contact_pin_lead"])
    assert abs(a.min_clearance_mm - r["min_clearance_mm"]) <= 1e-9


@pytest.mark.parametrize("case_path", CASES, ids=lambda p: p.stem)
def test_tpdpm_within_one_arcsec(case_path):
    case = load_case(case_path)
    r, curves = _reference(case_path)
    a = analyze(case.geometry, input_grid_deg(**case.input), "tpdpm")
    assert a.interference == r["interference"]
    if not r["interference"]:
        assert abs(a.max_ke_arcsec - r["max_ke_arcsec"]) <= 1.0
        assert abs(a.max_backlash_arcsec - r["max_backlash_arcsec"]) <= 1.0
    ok = ~np.isnan(curves["backlash_arcsec"])
    assert np.array_equal(np.isnan(a.backlash_arcsec), ~ok)
    # each side is quantised to 0.1″ (biased towards δ = 0), so a curve point is within 0.2″
    assert np.max(np.abs(a.backlash_arcsec[ok] - curves["backlash_arcsec"][ok]), initial=0.0) <= 0.25
