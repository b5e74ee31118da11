"""The reliability-based tolerance problem (thesis §4.4, Eq. 4.1–4.6) as one object.

One evaluation at design vector x is one Monte Carlo pass over Ns reducers: the objective
f(x) = Σ w_i·TZ_i (mm; the thesis minimises −f), the failure counts N_fKE, N_fBL and the flag
``is_feasible`` (N_fKE ≤ Pc·Ns and N_fBL ≤ Pc·Ns, Eq. 4.1–4.2). A sample fails on KE if it
interferes or its max KE exceeds the limit, on backlash likewise (DESIGN.md §5).

Common random numbers: the standard draws are taken once per run from the run's seed
(``pipelines.sampling.standard_draws``); every x only rescales them, so f and the constraints are
deterministic functions of x and DIRECT is not misled by sampling noise (thesis §4.5.1).
The x-independent part of the geometry (the trigonometry of the pin-hole shift directions,
``engine.geometry.PinBasis``) is computed once too; the geometry comes from the one builder,
``engine.geometry.build_geometry``, so it is that of ``sampling.sample_geometry``.

Two sound shortcuts stop a pass before all Ns samples (``is_count_partial``; the counts are then
those of the ``n_samples_evaluated`` samples computed, never presented as the full counts):

- ``estimate_after`` K (penalty mode): samples in index order (already a random order), stop
  once a constraint has K failures; the feasibility decision is exact (K > Pc·Ns) and the full
  counts are estimated as N̂ = N·Ns/n (inverse binomial sampling). Points with fewer than K
  failures are counted exactly.
- ``stop_after_excess`` (hidden mode): the samples that failed most often at earlier points
  first, stop at the first violation. The failure history that sets this order is rebuilt from
  recorded evaluations on a hot start, so a resumed run evaluates in the same order.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from engine.analysis import input_grid_deg
from engine.errors import ERRORS, Registry, allowed_failures, is_failure
from engine.geometry import Modification, PinBasis, ReducerGeometry, build_geometry

from ..executor.local import LocalExecutor
from ..sampling import Tolerances, errors_from_draws, standard_draws, tolerances_class
from .config import OptimizeConfig, check_undercut

#: chunk sizes of a pass that may stop early: small first, then doubling
FIRST_CHUNK = 32
MAX_CHUNK = 512


@dataclass(frozen=True)
class Evaluation:
    """One Monte Carlo pass at one design vector (a recorder row)."""

    x: tuple[float, ...]
    objective_mm: float  # Σ w·TZ (maximised)
    is_feasible: bool
    n_ke_failures: int  # among the n_samples_evaluated samples
    n_backlash_failures: int
    n_interfering: int
    n_samples_evaluated: int
    is_count_partial: bool
    worst_ke_arcsec: float  # largest max KE among evaluated non-interfering samples (NaN if none)
    worst_backlash_arcsec: float
    failed_samples: tuple[int, ...]  # indices of the failures found
    seconds: float
    samples: int  # Ns

    @property
    def estimated_ke_failures(self) -> float:
        """N_fKE over all Ns samples: exact when complete, N·Ns/n when the pass stopped early."""
        return self.n_ke_failures * self.samples / self.n_samples_evaluated

    @property
    def estimated_backlash_failures(self) -> float:
        return self.n_backlash_failures * self.samples / self.n_samples_evaluated

    def constraint_values(self, max_failure_rate: float) -> tuple[float, float]:
        """g_KE, g_BL = N̂_f/Ns − Pc (≤ 0 feasible; Eq. 4.1–4.2)."""
        return (self.estimated_ke_failures / self.samples - max_failure_rate,
                self.estimated_backlash_failures / self.samples - max_failure_rate)


def split_design_vector(config: OptimizeConfig, x, registry: Registry = ERRORS) -> tuple[Tolerances, Modification]:
    """Tolerance zones and modification of design vector x: the zones of ``registry`` in its order,
    then for class 2 dRp and dRrp − dRp."""
    x = np.asarray(x, dtype=float)
    k = len(registry.zone_names)
    tol = (Tolerances if registry is ERRORS else tolerances_class(registry)).from_vector(x[:k])
    if config.problem_class == 2:
        return tol, Modification(float(x[k]), float(x[k] + x[k + 1]))
    return tol, config.modification


class ToleranceProblem:
    """Design variables, bounds, objective and the Monte Carlo constraints of one config."""

    def __init__(self, config: OptimizeConfig, executor=None):
        """``executor``: a ``pipelines.executor.Executor`` for the passes (None: ``config.threads`` local threads)."""
        check_undercut(config)
        self.config = config
        self.executor = executor if executor is not None else LocalExecutor(config.threads)
        self.names = config.variable_names
        self.lower = np.array([config.bounds_mm[k][0] for k in self.names])
        self.upper = np.array([config.bounds_mm[k][1] for k in self.names])
        self.zone_names = ERRORS.zone_names
        self.weights = np.array([config.weights[k] for k in self.zone_names])
        self.grid_deg = input_grid_deg(config.input.start_deg, config.input.stop_deg, config.input.step_deg)
        self.allowed_failures = allowed_failures(config.max_failure_rate, config.samples)
        d = config.design
        self.draws = standard_draws(config.seed, 0, config.samples, d.np)
        self.basis = PinBasis.of(d.np, ERRORS["Re_theta"].scale(self.draws["Re_theta"], None))
        self.failure_history = np.zeros(config.samples, np.int64)

    # --- design vector ---------------------------------------------------------------------------
    def split(self, x) -> tuple[Tolerances, Modification]:
        return split_design_vector(self.config, x)

    def objective_mm(self, x) -> float:
        """f = Σ w_i·TZ_i (Eq. 4.3, sign flipped: larger is cheaper)."""
        return float(np.dot(self.weights, np.asarray(x, dtype=float)[:len(self.zone_names)]))

    # --- Monte Carlo -----------------------------------------------------------------------------
    def geometry(self, x, idx: np.ndarray | None = None) -> ReducerGeometry:
        """Geometry of samples ``idx`` (all by default) at x: the draws rescaled, no new random numbers."""
        tol, mod = self.split(x)
        sel = slice(None) if idx is None else idx
        e = errors_from_draws({k: v[sel] for k, v in self.draws.items()}, tol)
        return build_geometry(self.config.design, e, mod.dRp, mod.dRrp, self.basis.rows(sel))

    def excess_failures(self, n_ke: float, n_bl: float) -> float:
        """Failing samples beyond the allowance Pc·Ns, summed over the KE and backlash constraints."""
        return max(0.0, n_ke - self.allowed_failures) + max(0.0, n_bl - self.allowed_failures)

    def observe(self, evaluation: Evaluation) -> None:
        """Update the failure history (the hidden-mode sample order) with a computed or replayed evaluation."""
        if evaluation.failed_samples:
            self.failure_history[np.asarray(evaluation.failed_samples, dtype=np.int64)] += 1

    def evaluate(self, x, *, estimate_after: int | None = None, stop_after_excess: int | None = None) -> Evaluation:
        """One Monte Carlo pass at x; without arguments all Ns samples are counted.

        ``estimate_after`` K: index order, stop once a constraint has K (> Pc·Ns) failures.
        ``stop_after_excess`` E: most-often-failed samples first, stop at E excess failures.
        """
        c = self.config
        t0 = time.perf_counter()
        x = tuple(float(v) for v in x)
        if estimate_after is not None and estimate_after <= self.allowed_failures:
            raise ValueError(f"estimate_after: must exceed the allowed failures Pc·Ns = {self.allowed_failures}")
        early = estimate_after is not None or stop_after_excess is not None
        if stop_after_excess is not None:
            order = np.argsort(-self.failure_history, kind="stable")
        else:
            order = np.arange(c.samples)
        n_ke = n_bl = n_int = done = 0
        worst_ke = worst_bl = -math.inf
        failed: list[np.ndarray] = []
        chunk = FIRST_CHUNK if early else c.samples
        while done < c.samples:
            idx = order[done:done + chunk]
            r = self.executor.evaluate(self.geometry(x, idx), self.grid_deg, c.solver)
            interf = r["is_interfering"]
            ke_fail = is_failure(interf, r["max_ke_arcsec"], c.ke_limit_arcsec)
            bl_fail = is_failure(interf, r["max_backlash_arcsec"], c.backlash_limit_arcsec)
            n_ke += int(ke_fail.sum())
            n_bl += int(bl_fail.sum())
            n_int += int(interf.sum())
            ok = ~interf
            if ok.any():
                worst_ke = max(worst_ke, float(r["max_ke_arcsec"][ok].max()))
                worst_bl = max(worst_bl, float(r["max_backlash_arcsec"][ok].max()))
            failed.append(idx[ke_fail | bl_fail])
            done += idx.size
            if estimate_after is not None and max(n_ke, n_bl) >= estimate_after:
                break
            if stop_after_excess is not None and self.excess_failures(n_ke, n_bl) >= stop_after_excess:
                break
            chunk = min(2 * chunk, MAX_CHUNK)
        feasible = n_ke <= self.allowed_failures and n_bl <= self.allowed_failures
        return Evaluation(
            x=x, objective_mm=self.objective_mm(x), is_feasible=bool(feasible), n_ke_failures=n_ke,
            n_backlash_failures=n_bl, n_interfering=n_int, n_samples_evaluated=done,
            is_count_partial=done < c.samples,
            worst_ke_arcsec=worst_ke if worst_ke > -math.inf else math.nan,
            worst_backlash_arcsec=worst_bl if worst_bl > -math.inf else math.nan,
            failed_samples=tuple(int(i) for i in np.sort(np.concatenate(failed))),
            seconds=time.perf_counter() - t0, samples=c.samples,
        )
