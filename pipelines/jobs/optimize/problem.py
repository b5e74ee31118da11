"""The reliability-based tolerance problem (thesis §4.4, Eq. 4.1–4.6) as one object.

One evaluation at design vector x decides whether x meets Pc on N common-random-number reducers:
the objective f(x) = Σ w_i·TZ_i (mm; the thesis minimises −f) and the decision FEASIBLE only when
the one-sided Clopper–Pearson upper bound of each failure rate (KE counting interference;
backlash) over the N reducers is ≤ Pc (DESIGN.md §8), i.e. each mode has at most
K = ``max_allowed_failures(N, Pc)`` failures. N defaults to ``samples_to_demonstrate(Pc)``
(29 956 for Pc = 1e-4 at 95 %: K = 0). A sample fails on KE if it interferes or its max KE exceeds
the limit, on backlash likewise (DESIGN.md §5).

Cost. The reducers are fed to ``pipelines.jobs.reliability.sequential.SequentialPass`` in index order
in doubling chunks; the pass stops as soon as it is decided (INFEASIBLE at K + 1 failures of a
mode; FEASIBLE only once all N are accounted for), so its decision is the full pass's. With
refined maxima the limits go to the refinement (``pipelines.jobs.reliability.screened``): a reducer
whose proven bounds decide both modes is not refined. ``n_samples_evaluated`` counts the reducers
accounted for, ``n_refined`` those refined on the exact solver.

Common random numbers: the standard draws are taken once per run from the run's seed
(``pipelines.model.sampling.standard_draws``); every x only rescales them, so f and the decision are
deterministic functions of x and DIRECT is not misled by sampling noise (thesis §4.5.1).
The x-independent part of the geometry (``engine.geometry.PinBasis``) is computed once too; the
geometry comes from the one builder, ``engine.geometry.build_geometry``.

An assembly config (``config.assembly``, :mod:`pipelines.jobs.optimize.assembly`) draws assemblies with
``pipelines.model.assembly_sampling.assembly_standard_draws`` once per run, builds them with
``engine.assembly_batch.build_assemblies`` and decides each batch with
``pipelines.jobs.reliability.assembly_flags.assembly_mode_flags`` (binding fails both modes).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from engine.analysis import input_grid_deg
from engine.errors import ERRORS, Registry
from engine.geometry import AssemblyGeometry, Modification, ReducerGeometry

from ...executor.local import LocalExecutor
from ...model.bounds import max_allowed_failures
from ..reliability.plan import SamplingPlan
from ..reliability.screened import MaximaMethod, ModeFlags
from ..reliability.sequential import FIRST_CHUNK, MAX_CHUNK, UNDECIDED, SequentialPass, chunk_schedule
from ...model.sampling import Tolerances, standard_draws, tolerances_class
from .config import OptimizeConfig, check_undercut
from .fresh import Verification



@dataclass(frozen=True)
class Evaluation:
    """One decided point (a recorder row).

    ``n_*_failures`` count the ``n_samples_evaluated`` reducers accounted for (all N when the pass
    is complete); ``*_bound`` is the Clopper–Pearson upper bound of those counts over N (the full
    pass's bound when complete, a value it cannot fall below when the pass stopped early).
    """

    x: tuple[float, ...]
    objective_mm: float  # Σ w·TZ (maximised)
    is_feasible: bool
    n_ke_failures: int
    n_backlash_failures: int
    n_interfering: int
    n_samples_evaluated: int
    is_count_partial: bool
    worst_ke_arcsec: float  # largest max KE found among non-interfering samples (NaN if none)
    worst_backlash_arcsec: float
    failed_samples: tuple[int, ...]  # indices of the failures found
    seconds: float
    samples: int  # N
    n_refined: int = 0
    ke_bound: float = math.nan
    backlash_bound: float = math.nan

    @property
    def decision(self) -> str:
        return "FEASIBLE" if self.is_feasible else "INFEASIBLE"

    @property
    def estimated_ke_failures(self) -> float:
        """N_fKE over all N reducers: exact when complete, N·n_f/n when the pass stopped early."""
        return self.n_ke_failures * self.samples / max(1, self.n_samples_evaluated)

    @property
    def estimated_backlash_failures(self) -> float:
        return self.n_backlash_failures * self.samples / max(1, self.n_samples_evaluated)

    def constraint_values(self, max_failure_rate: float) -> tuple[float, float]:
        """g_KE, g_BL = N̂_f/N − Pc (a steering value; the decision is ``is_feasible``)."""
        return (self.estimated_ke_failures / self.samples - max_failure_rate,
                self.estimated_backlash_failures / self.samples - max_failure_rate)


def split_design_vector(config: OptimizeConfig, x, registry: Registry | None = None) -> tuple[Tolerances, Modification]:
    """Tolerance zones and modification of design vector x: the zones of ``registry`` (default: the
    config's, ``config.registry``) in its order, then for class 2 dRp and dRrp − dRp."""
    x = np.asarray(x, dtype=float)
    if registry is None:
        registry = config.registry
    k = len(registry.zone_names)
    if registry is config.registry:
        tol = config.reducer.tolerances.from_vector(x[:k])
    elif registry is ERRORS:
        tol = Tolerances.from_vector(x[:k])
    else:
        tol = tolerances_class(registry).from_vector(x[:k])
    if config.problem_class == 2:
        return tol, Modification(float(x[k]), float(x[k] + x[k + 1]))
    return tol, config.modification


def maxima_method(config: OptimizeConfig) -> MaximaMethod:
    """How the optimisation obtains each reducer's maxima (``[sampling] maxima``)."""
    i = config.input
    return MaximaMethod(config.maxima, i.start_deg, i.stop_deg, i.step_deg, config.solver)


class ToleranceProblem:
    """Design variables, bounds, objective and the Clopper–Pearson constraints of one config."""

    def __init__(self, config: OptimizeConfig, executor=None):
        """``executor``: a ``pipelines.executor.Executor`` for the passes (None: ``config.threads`` local threads)."""
        check_undercut(config)
        self.config = config
        self.executor = executor if executor is not None else LocalExecutor(config.threads)
        self.names = config.variable_names
        self.lower = np.array([config.bounds_mm[k][0] for k in self.names])
        self.upper = np.array([config.bounds_mm[k][1] for k in self.names])
        self.zone_names = config.zone_names
        self.weights = np.array([config.weights[k] for k in self.zone_names])
        self.how = maxima_method(config)
        self.allowed_failures = max_allowed_failures(config.samples, config.max_failure_rate, config.confidence)
        self.reducers = config.reducer.draws(config.design, config.seed, config.samples)

    # --- design vector ---------------------------------------------------------------------------
    def split(self, x) -> tuple[Tolerances, Modification]:
        return split_design_vector(self.config, x)

    def objective_mm(self, x) -> float:
        """f = Σ w_i·TZ_i (Eq. 4.3, sign flipped: larger is cheaper)."""
        return float(np.dot(self.weights, np.asarray(x, dtype=float)[:len(self.zone_names)]))

    # --- Monte Carlo -----------------------------------------------------------------------------
    def geometry(self, x, idx: np.ndarray | None = None) -> ReducerGeometry | AssemblyGeometry:
        """Geometry of samples ``idx`` (all by default) at x: the draws rescaled, no new random numbers
        (an ``engine.assembly.AssemblyGeometry`` for an assembly config)."""
        tol, mod = self.split(x)
        return self.reducers.geometry(tol, mod, idx)

    def flags(self, x, idx: np.ndarray) -> ModeFlags:
        """Per-mode failure flags of reducers ``idx`` at x."""
        c = self.config
        return self.reducers.flags(self.executor, self.geometry(x, idx), self.how, c.ke_limit_arcsec,
                                   c.backlash_limit_arcsec)

    def excess_failures(self, n_ke: float, n_bl: float) -> float:
        """Failing samples beyond the allowance K, summed over the KE and backlash constraints."""
        return max(0.0, n_ke - self.allowed_failures) + max(0.0, n_bl - self.allowed_failures)

    def evaluate(self, x, *, first_chunk: int = FIRST_CHUNK, max_chunk: int = MAX_CHUNK,
                 sequential: bool = True) -> Evaluation:
        """Decide x: the sequential pass (stops once decided), or with ``sequential=False`` all N."""
        c = self.config
        t0 = time.perf_counter()
        x = tuple(float(v) for v in x)
        state = SequentialPass(c.samples, c.max_failure_rate, c.confidence)
        n_int = n_refined = 0
        worst_ke = worst_bl = -math.inf
        for start, stop in chunk_schedule(c.samples, first_chunk, max_chunk):
            if sequential and state.decision != UNDECIDED:
                break
            idx = np.arange(start, stop, dtype=np.int64)
            f = self.flags(x, idx)
            state.feed(f.ke, f.backlash, indices=idx)
            n_int += int(f.interfering.sum())
            n_refined += f.n_refined
            if not math.isnan(f.worst_ke_arcsec):
                worst_ke = max(worst_ke, f.worst_ke_arcsec)
            if not math.isnan(f.worst_backlash_arcsec):
                worst_bl = max(worst_bl, f.worst_backlash_arcsec)
        rec = state.record()
        return Evaluation(
            x=x, objective_mm=self.objective_mm(x), is_feasible=rec.is_feasible, n_ke_failures=rec.ke_failures,
            n_backlash_failures=rec.backlash_failures, n_interfering=n_int, n_samples_evaluated=rec.n_seen,
            is_count_partial=rec.n_seen < c.samples,
            worst_ke_arcsec=worst_ke if worst_ke > -math.inf else math.nan,
            worst_backlash_arcsec=worst_bl if worst_bl > -math.inf else math.nan,
            failed_samples=rec.failed_indices, seconds=time.perf_counter() - t0, samples=c.samples,
            n_refined=n_refined, ke_bound=rec.ke_bound, backlash_bound=rec.backlash_bound,
        )


# --- the reducer as a limit state of the margin-guided search (pipelines.jobs.optimize.margin) ---------
#: grid of the margin models' finite differences (the decisions use ``[sampling] maxima``)
MODEL_STEP_DEG = 5.0
#: grid of the screen that ranks every stream reducer at the start of the search
SCREEN_STEP_DEG = 20.0
#: finite-difference step of each variable, share of its box
MODEL_FD_SHARE = 0.15
#: ranking scale of the min clearance, mm (KE and backlash margins are scaled by their limits)
CLEARANCE_SCALE_MM = 0.002


class StreamLimitState:
    """``ToleranceProblem`` as the limit state of :func:`pipelines.jobs.optimize.margin.sound_optimize`.

    Margins per reducer: min clearance + the interference tolerance (mm), KE limit − max KE and
    backlash limit − max backlash (arcsec); the KE mode fails when the first or second is < 0, the
    backlash mode the first or third (``engine.errors.is_failure``). ``decide`` is the problem's exact,
    screened decision (``pipelines.jobs.reliability.screened.mode_flags``); ``models`` finite differences
    of the grid maxima (``MODEL_STEP_DEG``) at x and x + h·e_j, h = ``MODEL_FD_SHARE`` of the box
    (backward at the upper bound). Fresh attempt a draws the reducers of ``fresh.verification_seed(seed, a)``.
    """

    modes = ((0, 1), (0, 2))

    def __init__(self, problem: "ToleranceProblem"):
        c = problem.config
        if not problem.reducers.has_margin_models:
            raise ValueError("driver margin: covers the single-disk reducer; use a DIRECT driver for an [assembly]")
        self.problem, self.config = problem, c
        self.lower, self.upper = problem.lower, problem.upper
        self.names = list(problem.names)
        self.weights = np.zeros(self.lower.size)
        self.weights[:len(problem.weights)] = problem.weights
        self.step = np.full(self.lower.size, c.zone_step_mm)
        self.n_stream = c.samples
        self.margin_scales = np.array([CLEARANCE_SCALE_MM, c.ke_limit_arcsec, c.backlash_limit_arcsec])
        self.model_grid = input_grid_deg(c.input.start_deg, c.input.stop_deg, min(MODEL_STEP_DEG, c.input.step_deg))
        self.n_interfering = 0
        #: the run's journal (``pipelines.jobs.optimize.recorder.PassStore``): fresh attempts are saved there and
        #: an interrupted run's are answered from it
        self.store = None

    def _margins(self, clearance, ke, bl) -> np.ndarray:
        from engine.exact_numba import INTERFERENCE_TOL_MM

        c = self.config
        m = np.stack([np.asarray(clearance, float) + INTERFERENCE_TOL_MM, c.ke_limit_arcsec - np.asarray(ke, float),
                      c.backlash_limit_arcsec - np.asarray(bl, float)], axis=1)
        # an interfering reducer's KE and backlash (over its clear stretches) are no margins: NaN there,
        # the clearance column fails it (and a model takes no slope from them)
        m[m[:, 0] < 0, 1:] = np.nan
        return m

    def decide(self, x, idx):
        f = self.problem.flags(x, np.asarray(idx, np.int64))
        self.n_interfering = int(f.interfering.sum())
        return (np.stack([f.ke, f.backlash], axis=1), self._margins(f.min_clearance_mm, f.max_ke_arcsec,
                                                                     f.max_backlash_arcsec), f.n_refined)

    def _grid_margins(self, geometry) -> np.ndarray:
        r = self.problem.executor.evaluate(geometry, self.model_grid, self.config.solver)
        return self._margins(r["min_clearance_mm"], r["max_ke_arcsec"], r["max_backlash_arcsec"])

    def _fd(self, x, geometry_at) -> tuple[np.ndarray, np.ndarray]:
        x = np.asarray(x, float)
        base = self._grid_margins(geometry_at(x))
        grad = np.empty(base.shape + (x.size,))
        span = self.upper - self.lower
        for j in range(x.size):
            if span[j] <= 0:
                grad[:, :, j] = 0.0
                continue
            h = MODEL_FD_SHARE * span[j]
            if x[j] + h > self.upper[j]:
                h = -h
            xj = x.copy()
            xj[j] += h
            grad[:, :, j] = (self._grid_margins(geometry_at(xj)) - base) / h
        return base, grad

    def estimate(self, x, idx=None) -> np.ndarray:
        """Stream reducers' margins (``idx``, default every one) on a ``SCREEN_STEP_DEG`` grid (ranking
        and the start's choice only, not a decision)."""
        idx = np.arange(self.n_stream, dtype=np.int64) if idx is None else np.asarray(idx, np.int64)
        out = np.empty((idx.size, 3))
        grid = input_grid_deg(self.config.input.start_deg, self.config.input.stop_deg, SCREEN_STEP_DEG)
        for lo in range(0, idx.size, 16384):
            part = idx[lo:lo + 16384]
            r = self.problem.executor.evaluate(self.problem.geometry(x, part), grid, self.config.solver)
            out[lo:lo + part.size] = self._margins(r["min_clearance_mm"], r["max_ke_arcsec"], r["max_backlash_arcsec"])
        return out

    def models(self, x, idx):
        idx = np.asarray(idx, np.int64)
        return self._fd(x, lambda xx: self.problem.geometry(xx, idx))

    def _fresh_seed(self, attempt: int) -> int:
        from .fresh import verification_seed

        return verification_seed(self.config.seed, attempt)

    def fresh(self, x, attempt: int, plan: SamplingPlan):
        """Attempt ``attempt``'s fresh verification of ``x`` under ``plan``: the one fresh verification of
        :func:`pipelines.jobs.optimize.fresh.fresh_verification`, keeping the failing reducers for the back-off."""
        from .fresh import fresh_verification
        from .margin import FreshCount

        tol, mod = self.problem.split(x)
        v = self._recalled_fresh(x, attempt, plan)
        if v is None:
            v = fresh_verification(self.config, tol, mod, attempt=attempt, plan=plan, executor=self.problem.executor,
                                   collect_failed=True)
            if self.store is not None:
                self.store.save(f"fresh-{attempt}", {
                    "x": np.asarray(x, float), "plan": np.array([plan.n, plan.c]), "seed": v.seed, "n": v.n,
                    "n_interfering": v.n_interfering, "failures": np.array([v.ke.failures, v.backlash.failures]),
                    "method": np.array(v.method), "seconds": v.seconds,
                    "worst": np.array([v.worst_ke_arcsec, v.worst_backlash_arcsec]),
                    "failed_0": v.failed[0], "failed_1": v.failed[1]})
        return FreshCount(attempt, v.seed, plan, v.n, (v.ke.failures, v.backlash.failures), v.failed, v.seconds,
                          {"verification": v})

    def _recalled_fresh(self, x, attempt: int, plan: SamplingPlan):
        """Attempt ``attempt``'s verification from the run's journal (``store``: an interrupted run's), or None."""
        if self.store is None:
            return None
        d = self.store.load(f"fresh-{attempt}")
        if d is None or not np.array_equal(d["x"], np.asarray(x, float)) or d["plan"].tolist() != [plan.n, plan.c]:
            return None
        from ...model.bounds import rate_claim
        from .fresh import Verification

        tol, mod = self.problem.split(x)
        n, (ke, bl) = int(d["n"]), d["failures"].tolist()
        conf = 1.0 - plan.consumer_risk
        zones = [tol.as_dict()[k] for k in self.config.zone_names]
        return Verification(int(d["seed"]), attempt, n, int(d["n_interfering"]), rate_claim("KE", ke, n, plan.ltpd, conf),
                            rate_claim("backlash", bl, n, plan.ltpd, conf), str(d["method"]), float(d["seconds"]),
                            float(d["worst"][0]), float(d["worst"][1]), plan, tuple(float(z) for z in zones),
                            (float(mod.dRp), float(mod.dRrp)),
                            float(sum(self.config.weights[k] * z for k, z in zip(self.config.zone_names, zones))),
                            (d["failed_0"].astype(np.int64), d["failed_1"].astype(np.int64)))

    def fresh_models(self, x, attempt: int, idx):
        from ...model.sampling import sample_geometry

        seed = self._fresh_seed(attempt)
        idx = np.asarray(idx, np.int64)
        blocks = [standard_draws(seed, int(i), 1, self.config.design.np) for i in idx]
        draws = {k: np.concatenate([b[k] for b in blocks]) for k in blocks[0]}

        def geometry_at(xx):
            tol, mod = self.problem.split(xx)
            return sample_geometry(self.config.design, mod, tol, seed, draws=draws)

        return self._fd(x, geometry_at)
