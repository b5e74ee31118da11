"""The acceptance-sampling plan chooser against exact binomial sums (an oracle that shares no code with it)."""
from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st

from pipelines.jobs.reliability.plan import SamplingPlan, choose_plan, plan_for_samples, split_consumer_risk


def binomial_cdf(c: int, n: int, p: float) -> float:
    """Σ_{k ≤ c} C(n, k) p^k (1 − p)^(n − k), term by term in log space (math only, no scipy)."""
    if c >= n:
        return 1.0
    log_p, log_q = math.log(p), math.log1p(-p)
    terms = [math.lgamma(n + 1) - math.lgamma(k + 1) - math.lgamma(n - k + 1) + k * log_p + (n - k) * log_q
             for k in range(c + 1)]
    top = max(terms)
    return math.exp(top) * math.fsum(math.exp(t - top) for t in terms)


def largest_consumer_c(n: int, ltpd: float, beta: float) -> int:
    """The largest c with B(c; n, LTPD) ≤ β (−1: none); the producer's side only improves with c."""
    c, total = -1, 0.0
    for k in range(n + 1):
        total += math.exp(math.lgamma(n + 1) - math.lgamma(k + 1) - math.lgamma(n - k + 1)
                          + k * math.log(ltpd) + (n - k) * math.log1p(-ltpd))
        if total > beta:
            return c
        c = k
    return c


def meets_both(n: int, ltpd: float, aql: float, alpha: float, beta: float) -> bool:
    """Whether any c at n meets both risks: the largest consumer-safe c is the producer's best."""
    c = largest_consumer_c(n, ltpd, beta)
    return c >= 0 and binomial_cdf(c, n, aql) >= 1 - alpha


def test_choose_plan__issue_example_is_254989_c17_and_meets_both_risks_by_exact_sums():
    p = choose_plan(1e-4, 0.5, 0.10, 0.05)
    assert (p.n, p.c) == (254_989, 17)
    assert binomial_cdf(17, p.n, 1e-4) <= 0.05 < binomial_cdf(17, p.n - 1, 1e-4)  # n is the first n for c = 17
    assert binomial_cdf(17, p.n, 5e-5) >= 0.90
    assert binomial_cdf(16, p.n - 1, 5e-5) < 0.90  # c = 16 misses the producer's risk already at n − 1
    assert p.p_accept(1e-4) == pytest.approx(binomial_cdf(17, p.n, 1e-4), rel=1e-9)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(pc=st.floats(0.03, 0.4), margin=st.floats(0.05, 0.6), alpha=st.floats(0.02, 0.3), beta=st.floats(0.02, 0.3))
def test_choose_plan__meets_both_risks_and_no_smaller_n_does(pc, margin, alpha, beta):
    assume(margin * pc > 1e-3)
    p = choose_plan(pc, margin, alpha, beta)
    assume(p.n <= 1500)  # the brute force below is O(n²)
    assert p.ltpd == pc and p.aql == pytest.approx(margin * pc)
    assert binomial_cdf(p.c, p.n, pc) <= beta * (1 + 1e-9)
    assert binomial_cdf(p.c, p.n, margin * pc) >= (1 - alpha) * (1 - 1e-9)
    for n in range(1, p.n):  # minimality: no smaller n with any c meets both
        assert not meets_both(n, pc, margin * pc, alpha * (1 - 1e-9), beta * (1 - 1e-9)), n


@settings(max_examples=30, deadline=None)
@given(pc=st.floats(1e-5, 1e-2), margin=st.floats(0.2, 0.6), alpha=st.floats(0.05, 0.2), beta=st.floats(0.01, 0.1))
def test_choose_plan__rare_rates_meet_both_risks_by_exact_sums(pc, margin, alpha, beta):
    p = choose_plan(pc, margin, alpha, beta)
    assert binomial_cdf(p.c, p.n, pc) <= beta * (1 + 1e-9)
    assert binomial_cdf(p.c, p.n, margin * pc) >= (1 - alpha) * (1 - 1e-9)
    assert binomial_cdf(p.c, p.n - 1, pc) > beta * (1 - 1e-9) or p.c == 0  # n is the first for this c
    if p.c > 0:  # one failure fewer: the first n meeting the consumer's side already misses the producer's
        assert largest_consumer_c(p.n - 1, pc, beta) < p.c or binomial_cdf(p.c - 1, p.n - 1, margin * pc) < 1 - alpha


def test_split_consumer_risk__bonferroni_over_attempts_and_a_larger_plan():
    assert split_consumer_risk(0.05, 5) == pytest.approx(0.01)
    one, five = choose_plan(1e-3), choose_plan(1e-3, consumer_risk=split_consumer_risk(0.05, 5))
    assert five.n > one.n and five.consumer_risk == pytest.approx(0.01)
    # P(some of 5 attempts accepts a design at the LTPD) ≤ 5 · β/5 = β
    assert 1 - (1 - five.p_accept(1e-3)) ** 5 <= 0.05
    with pytest.raises(ValueError, match="attempts"):
        split_consumer_risk(0.05, 0)


@pytest.mark.parametrize("kw, word", [({"pc": 0.0}, "Pc"), ({"pc": 1.0}, "Pc"), ({"margin": 1.0}, "margin"),
                                      ({"producer_risk": 0.0}, "producer_risk"),
                                      ({"consumer_risk": 0.7}, "consumer_risk"), ({"pc": float("nan")}, "Pc")])
def test_choose_plan__bad_parameters_are_named(kw, word):
    args = {"pc": 1e-3, "margin": 0.5, "producer_risk": 0.1, "consumer_risk": 0.05} | kw
    with pytest.raises(ValueError, match=word):
        choose_plan(**args)


def test_plan_for_samples__more_reducers_keep_the_ltpd_with_a_larger_c_fewer_cannot_demonstrate():
    p = choose_plan(1e-3)
    q = plan_for_samples(p, 40_000)
    assert q.n == 40_000 and q.c > p.c
    assert binomial_cdf(q.c, q.n, 1e-3) <= 0.05 < binomial_cdf(q.c + 1, q.n, 1e-3)
    assert plan_for_samples(p, p.n) == p
    with pytest.raises(ValueError, match=r"samples: 300 fresh reducers cannot demonstrate .* n = 25,495"):
        plan_for_samples(p, 300)


def test_sampling_plan__json_has_the_operating_characteristic():
    d = choose_plan(1e-2).as_dict()
    assert set(d) >= {"n", "c", "aql", "ltpd", "producer_risk", "consumer_risk", "p_accept_at_aql", "p_accept_at_ltpd"}
    assert d["p_accept_at_aql"] >= 0.9 and d["p_accept_at_ltpd"] <= 0.05
    assert SamplingPlan(10, 0, 0.01, 0.1, 0.1, 0.05).accepts(0)
