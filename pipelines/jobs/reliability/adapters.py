"""``evaluate_indices`` callables for :func:`.sequential.run_sequential` on the engine.

Each returns, for reducer indices idx of the common-random-number stream, the KE failure flag
(interfering or max KE > limit) and the backlash failure flag (interfering or max backlash > limit),
the failure definition of the optimiser and the reliability query (DESIGN.md §5).
"""
from __future__ import annotations

import numpy as np


from ...model.sampling import standard_draws
from .sequential import EvaluateIndices
from .subset import ReducerLimitState


def failure_flags(summaries: dict, ke_limit_arcsec: float, backlash_limit_arcsec: float) -> tuple[np.ndarray, np.ndarray]:
    """(KE, backlash) failure flags of ``engine.batch.evaluate`` summaries; interference fails both."""
    interf = summaries["is_interfering"]
    with np.errstate(invalid="ignore"):
        ke = interf | ~(summaries["max_ke_arcsec"] <= ke_limit_arcsec)
        bl = interf | ~(summaries["max_backlash_arcsec"] <= backlash_limit_arcsec)
    return ke, bl


def draws_evaluator(limit_state: ReducerLimitState, seed: int) -> EvaluateIndices:
    """Flags of reducers idx of stream ``seed`` for the design of ``limit_state`` (its grid, solver)."""
    np_ = limit_state.design.np

    def evaluate_indices(idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        idx = np.asarray(idx, dtype=np.int64)
        if idx.size == 0:
            return np.zeros(0, bool), np.zeros(0, bool)
        lo, hi = int(idx.min()), int(idx.max()) + 1
        block = standard_draws(seed, lo, hi - lo, np_)
        draws = {k: v[idx - lo] for k, v in block.items()}
        r = limit_state.summaries(draws)
        return failure_flags(r, limit_state.ke_limit_arcsec, limit_state.backlash_limit_arcsec)

    return evaluate_indices


def problem_evaluator(problem, x) -> EvaluateIndices:
    """Flags of reducers idx of a ``pipelines.jobs.optimize.problem.ToleranceProblem`` at design vector x."""
    def evaluate_indices(idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        idx = np.asarray(idx, dtype=np.int64)
        if idx.size == 0:
            return np.zeros(0, bool), np.zeros(0, bool)
        f = problem.flags(x, idx)
        return f.ke, f.backlash

    return evaluate_indices
