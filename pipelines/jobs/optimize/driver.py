"""DIRECT drivers (thesis §4.3: Jones's DIviding RECTangles; the thesis used TOMLAB gclSolve).

A driver only sees a function ``merit(x) -> float`` over the box and a budget of evaluations; it
knows nothing about Monte Carlo or the lake. Backends:

- ``scipy-direct``: ``scipy.optimize.direct(locally_biased=False)`` — Jones's original DIRECT;
  infeasible points return +inf (hidden constraint) and DIRECT's own undefined-point rule applies.
- ``scipy-direct-l``: the same with ``locally_biased=True`` (Gablonsky's DIRECT-L).
- ``nlopt-orig-direct``: NLopt ``GN_ORIG_DIRECT`` with the two reliability constraints passed as
  inequality constraints (≤ 0 exactly when the point is feasible) (optional extra: ``pip install cyclo[nlopt]``).

The budget is exact: the call that would exceed it raises :class:`BudgetExhausted`, which ends the
driver; the best point is then taken from the recorded evaluations (the recorder is the truth).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


class BudgetExhausted(Exception):
    """The evaluation budget is spent (raised from inside the merit function to stop the driver)."""


@dataclass
class DriverOutcome:
    backend: str
    n_calls: int
    message: str


class BudgetedFunction:
    """Counts calls and stops the driver exactly at ``budget``."""

    def __init__(self, fn: Callable[[np.ndarray], float], budget: int):
        self.fn = fn
        self.budget = budget
        self.calls = 0

    def __call__(self, x) -> float:
        if self.calls >= self.budget:
            raise BudgetExhausted
        self.calls += 1
        return float(self.fn(np.asarray(x, dtype=float)))


def run_direct(backend: str, merit: Callable[[np.ndarray], float], lower, upper, budget: int,
               constraints: Callable[[np.ndarray], tuple[float, ...]] | None = None) -> DriverOutcome:
    """Minimise ``merit`` over [lower, upper] with at most ``budget`` evaluations.

    ``constraints(x)`` (only used by NLopt) returns the inequality values g(x) ≤ 0 for the same x
    as the last ``merit`` call (the caller caches the evaluation).
    """
    f = BudgetedFunction(merit, budget)
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    if backend in ("scipy-direct", "scipy-direct-l"):
        from scipy.optimize import direct

        try:
            res = direct(f, list(zip(lower, upper)), maxfun=budget, maxiter=100_000,
                         locally_biased=backend == "scipy-direct-l", vol_tol=0.0, len_tol=1e-12)
            message = str(res.message)
        except BudgetExhausted:
            message = f"evaluation budget of {budget} spent"
        return DriverOutcome(backend, f.calls, message)
    if backend == "nlopt-orig-direct":
        try:
            import nlopt
        except ImportError:  # pragma: no cover - depends on the optional extra
            raise RuntimeError("driver nlopt-orig-direct needs NLopt: pip install 'cyclo[nlopt]'") from None
        n = lower.size
        opt = nlopt.opt(nlopt.GN_ORIG_DIRECT, n)
        opt.set_lower_bounds(lower)
        opt.set_upper_bounds(upper)
        opt.set_maxeval(budget)
        opt.set_min_objective(lambda x, grad: f(x))
        if constraints is not None:
            opt.add_inequality_mconstraint(
                lambda result, x, grad: result.__setitem__(slice(None), constraints(np.asarray(x))),
                [0.0, 0.0])
        try:
            opt.optimize(0.5 * (lower + upper))
            message = f"nlopt result code {opt.last_optimize_result()}"
        except BudgetExhausted:
            message = f"evaluation budget of {budget} spent"
        except nlopt.ForcedStop:  # pragma: no cover
            message = "stopped"
        except (RuntimeError, ValueError) as exc:  # NLopt wraps callback errors
            if f.calls >= budget:
                message = f"evaluation budget of {budget} spent"
            else:
                raise exc
        return DriverOutcome(backend, f.calls, message)
    raise ValueError(f"driver: unknown backend {backend!r}")


class MeritRule:
    """How an evaluation becomes the number DIRECT minimises (the infeasible-point handling).

    - ``penalty`` (default): L1 penalty −f + μ·E, E = Σ_c max(0, N̂_fc − K) the failing reducers
      beyond the allowance K = ``max_allowed_failures(N, Pc)``, N̂_fc = n_fc·N/n the count the pass
      found in the n reducers it evaluated before it was decided, scaled to N (inverse sampling;
      exact for a complete pass). μ = ``penalty_mm_per_failure`` (1 mm: more than the whole objective
      range, so every infeasible point ranks below every feasible one). E grades how far from
      feasible a point is (a point failing at its 25th reducer scores worse than one failing at its
      10 000th), which is what lets DIRECT find the small feasible corner of the box.
    - ``hidden``: −f where feasible; where infeasible, the largest merit of the feasible points
      seen so far (0 before the first: −f ≤ 0 always) — Gablonsky's rule for undefined points
      (DIRECT 2.0, NLopt's ORIG_DIRECT; scipy's wrapper lacks it and would take +inf as a plain
      value).

    The rule only steers the search: the reported optimum is always the best *feasible* recorded
    evaluation, and the decision itself is exact. Its state is rebuilt by replaying recorded
    evaluations, so a resumed run sees exactly the values an uninterrupted one saw.
    """

    def __init__(self, mode: str, allowed_failures: int, penalty_mm_per_failure: float = 1.0):
        self.mode = mode
        self.allowed = allowed_failures
        self.mu = penalty_mm_per_failure
        self.worst_feasible = None

    def __call__(self, evaluation) -> float:
        if evaluation.is_feasible:
            value = -evaluation.objective_mm
            self.worst_feasible = value if self.worst_feasible is None else max(self.worst_feasible, value)
            return value
        if self.mode == "hidden":
            return 0.0 if self.worst_feasible is None else self.worst_feasible
        excess = (max(0.0, evaluation.estimated_ke_failures - self.allowed)
                  + max(0.0, evaluation.estimated_backlash_failures - self.allowed))
        return -evaluation.objective_mm + self.mu * max(excess, 1.0)

    def constraints(self, evaluation) -> tuple[float, float]:
        """NLopt inequality values: −½ for a feasible point, N̂_f − K − ½ (> 0 somewhere) otherwise."""
        if evaluation.is_feasible:
            return (-0.5, -0.5)
        return (max(0.5, evaluation.estimated_ke_failures - self.allowed - 0.5),
                max(0.5, evaluation.estimated_backlash_failures - self.allowed - 0.5))
