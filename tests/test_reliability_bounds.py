"""Clopper–Pearson bounds against scipy's exact binomial test, and the sample sizes they imply."""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import binomtest

from pipelines.model.bounds import (
    clopper_pearson_interval, max_allowed_failures, rate_claim, samples_to_demonstrate, upper_bound,
)


@st.composite
def counts(draw):
    n = draw(st.integers(1, 200_000))
    k = draw(st.integers(0, min(n, 60)) | st.integers(0, n))
    return k, n


# scipy finds the exact bounds by root finding (brentq, xtol 2e-12); beta quantiles are exact
@settings(max_examples=300, deadline=None)
@given(counts())
def test_upper_bound_is_two_sided_90_exact_high_end(kn):
    k, n = kn
    expected = binomtest(k, n).proportion_ci(confidence_level=0.9, method="exact").high
    assert upper_bound(k, n) == pytest.approx(expected, rel=1e-9, abs=1e-11)


@settings(max_examples=200, deadline=None)
@given(counts(), st.sampled_from([0.8, 0.9, 0.95, 0.99]))
def test_interval_equals_scipy_exact(kn, level):
    k, n = kn
    ci = binomtest(k, n).proportion_ci(confidence_level=level, method="exact")
    lo, hi = clopper_pearson_interval(k, n, level)
    assert lo == pytest.approx(ci.low, rel=1e-9, abs=1e-11)
    assert hi == pytest.approx(ci.high, rel=1e-9, abs=1e-11)
    assert lo <= k / n <= hi


def test_samples_to_demonstrate_1e4():
    n0 = samples_to_demonstrate(1e-4, k=0)
    assert n0 == math.ceil(math.log(0.05) / math.log1p(-1e-4)) == 29956
    n1 = samples_to_demonstrate(1e-4, k=1)
    assert upper_bound(1, n1) <= 1e-4 < upper_bound(1, n1 - 1)
    assert abs(n1 - 47470) < 50  # the rounded figure


@settings(max_examples=60, deadline=None)
@given(st.floats(1e-5, 0.2), st.integers(0, 5), st.sampled_from([0.9, 0.95, 0.99]))
def test_samples_to_demonstrate_is_the_smallest(pc, k, c):
    n = samples_to_demonstrate(pc, k, c)
    assert upper_bound(k, n, c) <= pc
    assert n - 1 <= k or upper_bound(k, n - 1, c) > pc


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 100_000), st.floats(1e-5, 0.5))
def test_max_allowed_failures_is_the_largest(n, pc):
    k = max_allowed_failures(n, pc)
    if k >= 0:
        assert upper_bound(k, n) <= pc
    else:
        assert upper_bound(0, n) > pc
    assert k == n or upper_bound(k + 1, n) > pc


def test_max_allowed_failures_at_demonstration_sizes():
    assert max_allowed_failures(29956, 1e-4) == 0
    assert max_allowed_failures(29955, 1e-4) == -1
    assert max_allowed_failures(samples_to_demonstrate(1e-4, 1), 1e-4) == 1


def test_rate_claim_verdict_and_text():
    bad = rate_claim("backlash", 8, 2000, 1e-4)
    assert bad.verdict == "FAIL" and bad.estimate == 8 / 2000
    assert bad.upper == pytest.approx(upper_bound(8, 2000))
    line = bad.text()
    assert "8 of 2000" in line and line.endswith("FAIL") and "\n" not in line
    good = rate_claim("KE", 0, 29956, 1e-4)
    assert good.verdict == "PASS" and good.lower == 0.0 and good.text().endswith("PASS")


@pytest.mark.parametrize("k,n", [(-1, 10), (11, 10), (0, 0), (1.5, 10)])
def test_bad_counts_refused(k, n):
    with pytest.raises(ValueError):
        upper_bound(k, n)


@pytest.mark.parametrize("pc", [1e-4, 1.3e-3, 1e-3, 0.05, 0.1, 0.3])
@pytest.mark.parametrize("confidence", [0.9, 0.95, 0.99])
def test_samples_needed_of_the_config__equals_samples_to_demonstrate(pc, confidence):
    from pipelines.settings.sections import samples_needed

    assert samples_needed(pc, confidence) == samples_to_demonstrate(pc, 0, confidence)


@settings(max_examples=60, deadline=None)
@given(st.floats(1e-6, 0.5), st.floats(0.5, 0.999))
def test_samples_needed_is_the_fewest_reducers_that_demonstrate_pc(pc, confidence):
    """The configuration's N (``samples = "auto"``) is the bound's own answer: with n reducers and no
    failure the Clopper–Pearson bound is <= pc, with n − 1 it is not (one definition, pipelines.model.bounds)."""
    from pipelines.settings.sections import samples_needed

    n = samples_needed(pc, confidence)
    assert upper_bound(0, n, confidence) <= pc
    assert n == 1 or upper_bound(0, n - 1, confidence) > pc
