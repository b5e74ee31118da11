"""Single acceptance-sampling plans (n, c) with stated producer's and consumer's risks.

A verification draws n fresh reducers and accepts a failure mode when at most c of them fail
(ISO 2859-1 / ANSI Z1.4 vocabulary: single sampling by attributes). The plan is the smallest n for
which some c meets both

- consumer's risk: P(accept | p = LTPD) = B(c; n, LTPD) ≤ β   (LTPD = Pc: a bad design rarely passes),
- producer's risk: P(accept | p = AQL)  = B(c; n, AQL)  ≥ 1 − α (AQL = m·Pc: a good design rarely fails),

with B the binomial cumulative distribution. For a fixed c, B(c; n, p) falls as n grows, so the
consumer's condition holds from n_c = min{n : B(c; n, LTPD) ≤ β} on and the producer's up to
m_c = max{n : B(c; n, AQL) ≥ 1 − α}; n_c grows with c, so the first c with n_c ≤ m_c gives the
smallest n. Example: Pc = 1e-4, m = 0.5, α = 10 %, β = 5 % gives (n, c) = (254 989, 17).

``split_consumer_risk`` keeps β over several verification attempts of one optimisation (Bonferroni:
each attempt gets β / attempts, so P(any attempt accepts a bad design) ≤ β).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from scipy.special import bdtr


def _cdf(c: int, n: int, p: float) -> float:
    """B(c; n, p) = P(X ≤ c), X ~ Binomial(n, p) (scipy.special.bdtr: the regularised incomplete beta)."""
    return float(bdtr(c, n, p))

MAX_PLAN_SAMPLES = 50_000_000


@dataclass(frozen=True)
class SamplingPlan:
    """Accept when at most ``c`` of ``n`` fresh reducers fail (per failure mode)."""

    n: int
    c: int
    aql: float
    ltpd: float
    producer_risk: float  # α: the declared bound on P(reject | p = AQL)
    consumer_risk: float  # β: the declared bound on P(accept | p = LTPD)

    def accepts(self, failures: int) -> bool:
        return failures <= self.c

    def p_accept(self, p: float) -> float:
        """The operating characteristic: P(at most c failures in n | true rate p)."""
        return operating_characteristic(self.n, self.c, p)

    def as_dict(self) -> dict:
        """The JSON form (``verdict``'s ``plan``), with the OC at AQL and LTPD."""
        out = asdict(self)
        out["p_accept_at_aql"] = self.p_accept(self.aql)
        out["p_accept_at_ltpd"] = self.p_accept(self.ltpd)
        return out

    def describe(self) -> str:
        """One line for the terminal: the plan and its operating characteristic."""
        return (f"plan n = {self.n:,}, c = {self.c}: accept when at most {self.c} of {self.n:,} fail; "
                f"P(accept) = {self.p_accept(self.aql):.3f} at AQL {self.aql:.3g} "
                f"(producer's risk {self.producer_risk:.0%}), {self.p_accept(self.ltpd):.3f} at LTPD "
                f"{self.ltpd:.3g} (consumer's risk {self.consumer_risk:.1%})")


def operating_characteristic(n: int, c: int, p: float) -> float:
    """P(X ≤ c) for X ~ Binomial(n, p)."""
    return float(_cdf(c, n, p))


def _check(name: str, value: float, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not low < value < high:
        raise ValueError(f"{name}: must lie in ({low:g}, {high:g}), got {value!r}")
    return float(value)


def _smallest_n(c: int, p: float, beta: float, hi: int, start: int = 0) -> int | None:
    """min{n ≥ max(c + 1, start) : B(c; n, p) ≤ beta}, or None when above ``hi``.

    ``start``: a known lower bound (the previous c's n: n_c grows with c); the search gallops up from
    it, then bisects, so consecutive c cost a few binomial sums each.
    """
    lo = max(c + 1, int(start))
    if _cdf(c, lo, p) <= beta:
        return lo
    step, top = 1, lo
    while True:  # invariant: cdf(lo) > beta
        top = min(hi, lo + step)
        if _cdf(c, top, p) <= beta:
            break
        if top == hi:
            return None
        lo, step = top, 2 * step
    while top - lo > 1:  # invariant: cdf(lo) > beta ≥ cdf(top)
        mid = (lo + top) // 2
        if _cdf(c, mid, p) <= beta:
            top = mid
        else:
            lo = mid
    return top


def choose_plan(pc: float, margin: float = 0.5, producer_risk: float = 0.10, consumer_risk: float = 0.05,
                max_samples: int = MAX_PLAN_SAMPLES) -> SamplingPlan:
    """The smallest single sampling plan with LTPD = ``pc`` and AQL = ``margin``·``pc`` meeting both risks.

    Raises ``ValueError`` naming the parameter for values outside their ranges, or when no plan
    needs at most ``max_samples`` reducers (a margin too close to 1 or risks too small).
    """
    pc = _check("Pc", pc, 0.0, 1.0)
    margin = _check("margin", margin, 0.0, 1.0)
    alpha = _check("producer_risk", producer_risk, 0.0, 0.5)
    beta = _check("consumer_risk", consumer_risk, 0.0, 0.5)
    aql = margin * pc
    c, n = 0, 0
    while True:
        n = _smallest_n(c, pc, beta, max_samples, start=n)
        if n is None:
            raise ValueError(
                f"no sampling plan with at most {max_samples:,} reducers meets Pc {pc:g}, margin {margin:g}, "
                f"producer's risk {alpha:g} and consumer's risk {beta:g}: lower the margin or raise a risk")
        if _cdf(c, n, aql) >= 1.0 - alpha:
            return SamplingPlan(int(n), c, aql, pc, alpha, beta)
        c += 1


def plan_for_samples(plan: SamplingPlan, n: int) -> SamplingPlan:
    """The plan of ``n`` fresh reducers with ``plan``'s LTPD, AQL and risks: c = the largest count with
    B(c; n, LTPD) ≤ β. ``n`` below ``plan.n`` (the smallest n that meets both risks) cannot demonstrate
    the claim: ``ValueError`` starting ``samples:``; so does an n for which that c misses the producer's risk.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"samples: must be an integer >= 1, got {n!r}")
    what = (f"LTPD {plan.ltpd:g} (AQL {plan.aql:g}) at producer's risk {plan.producer_risk:g} and consumer's "
            f"risk {plan.consumer_risk:.3g}")
    if n < plan.n:
        raise ValueError(f"samples: {n:,} fresh reducers cannot demonstrate {what}: the smallest plan needs "
                         f"n = {plan.n:,} (c = {plan.c}); use the plan's n (\"auto\", or leave --samples out)")
    if n == plan.n:
        return plan
    lo, hi = plan.c, n - 1  # B(lo; n, LTPD) ≤ β holds (n ≥ plan.n); bisect for the last c that keeps it
    if _cdf(hi, n, plan.ltpd) <= plan.consumer_risk:
        lo = hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if _cdf(mid, n, plan.ltpd) <= plan.consumer_risk:
            lo = mid
        else:
            hi = mid
    if _cdf(lo, n, plan.aql) < 1.0 - plan.producer_risk:
        raise ValueError(f"samples: with {n:,} fresh reducers no acceptance number meets {what}; use the "
                         f"plan's n = {plan.n:,} (\"auto\")")
    return SamplingPlan(n, int(lo), plan.aql, plan.ltpd, plan.producer_risk, plan.consumer_risk)


def split_consumer_risk(consumer_risk: float, attempts: int) -> float:
    """β per attempt so that ``attempts`` verifications of one optimisation keep β overall (Bonferroni)."""
    if isinstance(attempts, bool) or not isinstance(attempts, int) or attempts < 1:
        raise ValueError(f"attempts: must be an integer >= 1, got {attempts!r}")
    return _check("consumer_risk", consumer_risk, 0.0, 0.5) / attempts
