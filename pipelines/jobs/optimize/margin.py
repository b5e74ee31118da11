"""Margin-guided tolerance optimisation judged by exact decisions and a verification plan.

One procedure, any limit state. :func:`sound_optimize` searches the zone grid for the largest
f = Σ w·TZ accepted on the optimisation's own stream; :func:`verify_and_repair` verifies the result
on fresh streams under a single sampling plan (:mod:`pipelines.jobs.reliability.plan`) and backs off
along the failing reducers' margin gradient. The same code runs the reducer
(:class:`pipelines.jobs.optimize.problem.ToleranceProblem`) and the closed-form
:class:`LinearGaussianLimitState`, whose failure probability is known exactly, so the procedure's
risks are shown end to end by simulation (tests/test_optimize_margin.py).

**Limit state** (duck-typed): ``lower``, ``upper``, ``weights`` (0 for a variable outside f),
``step`` (the grid of the design vector), ``n_stream`` (reducers of the optimisation stream),
``modes`` (mode k fails when any margin column in ``modes[k]`` is < 0), ``margin_scales`` (one per
column, for ranking), and

- ``decide(x, idx) -> (fail (m, K) bool, margins (m, M), n_refined)``: the *exact* failure flags of
  stream reducers ``idx`` (screened by proven bounds where the limit state has them) and margin
  estimates for ranking;
- ``models(x, idx) -> (base (m, M), grad (m, M, d))``: each reducer's margins at x and their slopes
  in x. A reducer's part deviations are its standard draw times its zone, so its margins are smooth
  functions of the zone vector; a few exact evaluations per reducer (finite differences) give a
  linear model, exact for the linear-Gaussian limit state;
- ``fresh(x, attempt, plan) -> FreshCount``: the plan's failures on fresh stream ``attempt``,
  curtailed (stopped as soon as a mode exceeds c: FAIL is then certain);
- ``fresh_models(x, attempt, idx)``: ``models`` of fresh reducers (the repair's direction).

**Acceptance on the stream** (the rule and why). The stream has ``n_stream`` ≥ n reducers, n the
plan's (common random numbers: every x only rescales the same draws). A point is accepted when
every mode has at most ``stream_allowance`` = the largest k whose one-sided 95 % Clopper–Pearson
upper bound over ``n_stream`` is ≤ AQL (for the 1e-4 plan with β split over 3 attempts,
n = 355 674, AQL 5e-5: k = 10, the plan's c = 23). Why not the plan's c: the recommendation is
the best of many points compared on one stream, so its count there is optimistic (selection bias:
among correlated neighbours the search keeps the one the stream happens to favour, typically 1–2
standard deviations √(n·AQL) ≈ 4 of the count). Requiring the stream alone to demonstrate
p ≤ AQL at 95 % leaves about 1.6 such deviations of room before the selected point's true rate
reaches AQL, where the plan still accepts with probability ≥ 1 − α, and the plan's gap AQL → LTPD
beyond that. The consumer's risk does not rest on this rule: it rests on the fresh verifications.

**Search** (:func:`sound_optimize`). From the lower corner (variables outside f, the class-2
modification, where the start screen finds the fewest failures: :func:`choose_start` tries a
small grid of their box at the lowest zones on the first ``START_SCREEN`` stream reducers — not the
box centre, where a clearance far too large fails every reducer; a limit state with a cheap
``estimate(x) -> margins (n, M)`` screens every reducer there, the reducer's a 20° grid; otherwise
an exact pass over the whole stream: either gives every reducer's margin estimate), the ``n_critical`` most critical reducers (:func:`priority`) get linear models at the incumbent; a greedy search on the zone grid
(:func:`model_search`: single and pairwise moves of 1, 2, 4, 8 steps within a trust region, the
largest gain in f whose modelled failures stay within the allowance; the trust region halves after
a failed candidate and grows by half after an accepted one) proposes a candidate; the exact
pass checks it, most critical reducers first (by model margin), and stops at the first mode over
the allowance. A failed candidate's failing reducers and the most critical reducers there (by the estimates the pass
just made) get cutting planes at the candidate (a reducer's model is the minimum of its linear cuts: for margins concave in
the zones each cut is an outer approximation of that reducer's feasible set); an accepted one
becomes the incumbent and the models are rebuilt there. It ends when the model finds no gain (or, from an accepted incumbent, less than ``MIN_GAIN_SHARE``
of f), or
after ``max_passes`` exact passes (``max_complete`` accepted ones); when no candidate was accepted
the start is decided exactly. No point accepted (the lower corner fails): :attr:`SearchOutcome.feasible` is False, and the caller says so.

**Journal** (``store``: :class:`MemoryStore`, or the lake's ``pipelines.jobs.optimize.recorder.PassStore``).
Every completed step is saved as it ends: the start screen, each exact pass (its point, counts,
failing reducers, and the margins it found for the reducers it saw), each fresh attempt (the
reducer's limit state). A rerun answers the steps from the store while they match (same point, in
the same order: the search is deterministic) and computes from the first one that does not, so an
interrupted run resumes from its last completed pass with the result of an uninterrupted one.

**Verification and repair** (:func:`verify_and_repair`). Attempt a uses fresh stream a and the plan
whose consumer's risk is β / A (``split_consumer_risk``, A the declared maximum attempts), so the
probability that any attempt accepts a design whose rate is ≥ LTPD is ≤ β over the whole run. After a
FAIL the design changes for a reason: the failing fresh reducers' linear models give, for each zone,
the margin gained per unit of f lost (−∂m/∂TZ_j / w_j); the zones move along that direction (never
uniformly) until the models leave at most the stream allowance of them failing (scaled to the plan's
n), rounded down to the grid, at least one step. No redraw of the same design.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.special import ndtr

from ...model.bounds import max_allowed_failures
from ..reliability.plan import SamplingPlan, choose_plan, split_consumer_risk

#: one-sided confidence at which the optimisation stream alone must demonstrate p ≤ AQL
SELECTION_CONFIDENCE = 0.95
#: reducers given margin models at each incumbent
N_CRITICAL = 1000
#: exact passes at most (complete ones: accepted points) in one search
MAX_PASSES = 10
MAX_COMPLETE = 3
#: an accepted incumbent is not worth another exact pass for a candidate gaining less than this share of f
MIN_GAIN_SHARE = 0.01
#: move sizes (grid steps) of the model search, and the trust region (share of each variable's grid)
MOVE_STEPS = (1, 2, 4, 8)
TRUST_SHARE = 0.35
#: reducers per chunk of an exact pass after the critical ones
PASS_CHUNK = 8192
#: the start's weight-0 variables (the class-2 modification): grid values per variable tried, and the
#: stream reducers screened at each (:func:`choose_start`)
START_POINTS = 5
START_SCREEN = 8192


#: the declared maximum of fresh verification attempts of one optimisation (β is split over them)
MAX_ATTEMPTS = 3


def verification_plan(config) -> tuple[SamplingPlan, int]:
    """The plan of each fresh verification attempt and the declared attempts: the ``[verify]`` plan
    (:meth:`pipelines.jobs.optimize.config.OptimizeConfig.verification_plan`, β split over
    ``max_attempts``); a config without one (a synthetic limit state's) gets the defaults."""
    attempts = int(getattr(config, "verify_max_attempts", MAX_ATTEMPTS))
    if hasattr(config, "verification_plan"):
        return config.verification_plan(attempts=attempts), attempts
    return choose_plan(config.max_failure_rate, consumer_risk=split_consumer_risk(0.05, attempts)), attempts


def stream_allowance(n_stream: int, plan: SamplingPlan, confidence: float = SELECTION_CONFIDENCE) -> int:
    """Failures per mode a point may have on the optimisation stream: the largest k whose one-sided
    Clopper–Pearson upper bound over ``n_stream`` is ≤ the plan's AQL (−1: none, not even k = 0)."""
    return max_allowed_failures(int(n_stream), plan.aql, confidence)


# --- the design grid ---------------------------------------------------------------------------
@dataclass(frozen=True)
class DesignGrid:
    """x = k·step for integer k in [k_lo, k_hi] per variable (multiples of step inside the box)."""

    step: np.ndarray
    k_lo: np.ndarray
    k_hi: np.ndarray

    @classmethod
    def of(cls, lower, upper, step) -> "DesignGrid":
        lower, upper = np.asarray(lower, float), np.asarray(upper, float)
        step = np.broadcast_to(np.asarray(step, float), lower.shape).copy()
        k_lo = np.ceil(lower / step - 1e-9).astype(np.int64)
        k_hi = np.floor(upper / step + 1e-9).astype(np.int64)
        fixed = k_hi < k_lo  # a box narrower than one step: its lower bound, off the grid
        if fixed.any():
            raise ValueError(f"design grid: variables {np.flatnonzero(fixed).tolist()} hold no multiple of the "
                             f"step {step[fixed].tolist()} inside their bounds")
        return cls(step, k_lo, k_hi)

    def x(self, k) -> np.ndarray:
        return np.round(np.asarray(k) * self.step, 12)

    def k_down(self, x) -> np.ndarray:
        """The grid point at or below x (inside the box)."""
        k = np.floor(np.asarray(x, float) / self.step + 1e-9).astype(np.int64)
        return np.clip(k, self.k_lo, self.k_hi)


# --- margin models: the minimum of linear cuts per reducer ------------------------------------
class MarginModels:
    """Linear cuts m_r(x) ≥ base + grad·(x − x_ref); a reducer's model is the minimum over its cuts."""

    def __init__(self, n_margins: int, d: int, modes, scales):
        self.modes = tuple(tuple(m) for m in modes)
        self.scales = np.asarray(scales, float)
        self.idx = np.zeros(0, np.int64)
        self.x_ref = np.zeros((0, d))
        self.base = np.zeros((0, n_margins))
        self.grad = np.zeros((0, n_margins, d))

    @property
    def reducers(self) -> np.ndarray:
        return np.unique(self.idx)

    def add(self, idx, x, base, grad) -> None:
        idx = np.asarray(idx, np.int64)
        if idx.size == 0:
            return
        finite = np.isfinite(base)
        # no value (every angle interferes): the column says nothing, the clearance column fails the reducer
        base = np.where(finite, base, 10.0 * np.abs(self.scales))
        grad = np.where(finite[:, :, None] & np.isfinite(grad), grad, 0.0)
        self.idx = np.concatenate([self.idx, idx])
        self.x_ref = np.concatenate([self.x_ref, np.broadcast_to(np.asarray(x, float), (idx.size, self.x_ref.shape[1]))])
        self.base = np.concatenate([self.base, base])
        self.grad = np.concatenate([self.grad, grad])
        self._cache = None

    def _prepared(self):
        """Cuts sorted by reducer as m = offset + slope·x (offset = base − grad·x_ref)."""
        if getattr(self, "_cache", None) is None:
            order = np.argsort(self.idx, kind="stable")
            idx = self.idx[order]
            starts = np.flatnonzero(np.r_[True, idx[1:] != idx[:-1]])
            grad = self.grad[order]
            offset = self.base[order] - np.einsum("qmd,qd->qm", grad, self.x_ref[order])
            q, M, d = grad.shape
            row = np.cumsum(np.r_[False, idx[1:] != idx[:-1]])  # the reducer of each cut
            slot = np.arange(q) - starts[row]  # its cut number
            self._cache = (offset.reshape(q * M), grad.reshape(q * M, d), row, slot, idx[starts], q, M,
                           int(slot.max()) + 1)
        return self._cache

    def margins(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Model margins (B, R, M) at the B points X for the R modelled reducers (``reducers`` order)."""
        X = np.atleast_2d(np.asarray(X, float))
        offset, slope, row, slot, reducers, q, M, n_cuts = self._prepared()
        m = (X @ slope.T + offset).reshape(X.shape[0], q, M)
        if n_cuts == 1:
            return m, reducers
        full = np.full((X.shape[0], reducers.size, n_cuts, M), np.inf)
        full[:, row, slot, :] = m
        return full.min(axis=2), reducers

    def failures(self, X) -> np.ndarray:
        """Modelled failures per mode (B, K) at the points X."""
        if self.idx.size == 0:
            return np.zeros((np.atleast_2d(X).shape[0], len(self.modes)), np.int64)
        m, _ = self.margins(X)
        return np.stack([(m[:, :, list(cols)] < 0).any(axis=2).sum(axis=1) for cols in self.modes], axis=1)

    def criticality(self, x) -> np.ndarray:
        """The modelled reducers, the most critical at x first (:func:`priority` of the model margins)."""
        m, r = self.margins(x)
        return r[priority(m[0])]


def model_search(models: MarginModels, grid: DesignGrid, weights, k0, allowed: int,
                 trust_share: float = TRUST_SHARE, max_rounds: int = 400) -> np.ndarray:
    """Greedy ascent of f on the grid from k0: each round the move (one variable by 1, 2, 4, 8 steps,
    or one up and another down) of the largest gain in f whose modelled failures per mode stay ≤
    ``allowed``, within ``trust_share`` of each variable's grid around k0."""
    w = np.asarray(weights, float)
    d = w.size
    k0 = np.asarray(k0, np.int64)
    span = grid.k_hi - grid.k_lo
    radius = np.maximum(2, np.ceil(trust_share * span)).astype(np.int64)
    t_lo, t_hi = np.maximum(grid.k_lo, k0 - radius), np.minimum(grid.k_hi, k0 + radius)
    moves = []
    for j in range(d):
        for s in MOVE_STEPS:
            e = np.zeros(d, np.int64)
            e[j] = s
            moves.append(e)
            for i in range(d):
                if i != j:
                    for s2 in MOVE_STEPS[:3]:
                        e2 = e.copy()
                        e2[i] = -s2
                        moves.append(e2)
    moves = np.array(moves)
    k = k0.copy()
    f_step = grid.step * w
    for _ in range(max_rounds):
        cand = np.clip(k + moves, t_lo, t_hi)
        gain = (cand - k) @ f_step
        keep = gain > 1e-12
        if not keep.any():
            break
        cand, gain = cand[keep], gain[keep]
        ok = (models.failures(grid.x(cand)) <= allowed).all(axis=1)
        if not ok.any():
            break
        best = np.flatnonzero(ok)[np.argmax(gain[ok])]
        k = cand[best]
    return k


# --- exact passes --------------------------------------------------------------------------------
@dataclass
class ExactPass:
    """An exact decision of x on the optimisation stream (complete, or stopped once over the allowance)."""

    x: np.ndarray
    objective_mm: float
    failures: np.ndarray  # per mode, among the reducers seen
    failed: list  # per mode: the failing stream indices found
    n_seen: int
    n_stream: int
    allowed: int
    seconds: float
    n_refined: int = 0
    replayed: bool = False  # answered from the run's journal (computed by an interrupted process)

    @property
    def complete(self) -> bool:
        return self.n_seen == self.n_stream

    @property
    def accepted(self) -> bool:
        return self.complete and bool((self.failures <= self.allowed).all())


def exact_pass(ls, x, order: np.ndarray, allowed: int, estimates: np.ndarray, first_chunk: int,
               stamp: np.ndarray | None = None, stamp_value: int = 0) -> ExactPass:
    """Decide x on the stream in ``order`` (chunks: ``first_chunk``, then ``PASS_CHUNK``), stopping once
    a mode is over ``allowed``; every reducer's margin estimate at x goes into ``estimates``."""
    t0 = time.perf_counter()
    K = len(ls.modes)
    failures = np.zeros(K, np.int64)
    failed = [[] for _ in range(K)]
    seen = refined = 0
    bounds = [0, min(first_chunk, order.size)]
    while bounds[-1] < order.size:
        bounds.append(min(bounds[-1] + PASS_CHUNK, order.size))
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        if (failures > allowed).any() or hi <= lo:
            break
        idx = np.sort(order[lo:hi])
        fail, margins, n_ref = ls.decide(x, idx)
        estimates[idx] = margins
        if stamp is not None:
            stamp[idx] = stamp_value
        refined += n_ref
        seen += idx.size
        for k in range(K):
            failures[k] += int(fail[:, k].sum())
            failed[k].extend(idx[fail[:, k]].tolist())
    w = np.asarray(ls.weights, float)
    return ExactPass(np.asarray(x, float), float(w @ x), failures, [np.array(f, np.int64) for f in failed], seen,
                     ls.n_stream, allowed, time.perf_counter() - t0, refined)


def priority(margins: np.ndarray) -> np.ndarray:
    """Reducers most critical first: by the smallest rank of any margin column among the reducers
    (ranks, not scaled values: a reducer with little clearance has much backlash margin, so a
    minimum of scaled values would rank it safe). A NaN margin ranks first, +inf (not seen) last."""
    m = np.asarray(margins, float)
    nan = np.isnan(m).any(axis=1)
    ranks = np.argsort(np.argsort(np.where(np.isnan(m), -np.inf, m), axis=0, kind="stable"), axis=0, kind="stable")
    best = ranks.min(axis=1)
    best = np.where(nan, -1, np.where(np.isposinf(m).all(axis=1), m.shape[0] + best, best))
    return np.argsort(best, kind="stable")


@dataclass
class SearchOutcome:
    x: np.ndarray | None  # the accepted point of largest f (None: none accepted)
    passes: list = field(default_factory=list)  # every ExactPass, in order
    allowed: int = 0
    message: str = ""

    @property
    def feasible(self) -> bool:
        return self.x is not None


def _mode_margins(ls, margins: np.ndarray) -> np.ndarray:
    """Each reducer's scaled margin per mode (n, K): the smallest scaled column of the mode (NaN fails)."""
    scaled = np.nan_to_num(np.asarray(margins, float) / np.asarray(ls.margin_scales, float), nan=-np.inf)
    return np.stack([scaled[:, list(cols)].min(axis=1) for cols in ls.modes], axis=1)


def start_screen(ls, x, idx: np.ndarray) -> np.ndarray:
    """Margin estimates of stream reducers ``idx`` at x for choosing the start: the limit state's cheap
    ``estimate(x, idx)`` where it has one (the reducer's: a coarse grid), else its exact ``decide``."""
    if hasattr(ls, "estimate"):
        return ls.estimate(x, idx)
    return ls.decide(x, idx)[1]


def start_candidates(ls, grid: DesignGrid, points: int = START_POINTS) -> np.ndarray:
    """Start candidates (grid indices, one row each): the lowest zones, and each variable outside f (the
    class-2 modification) at ``points`` evenly spaced grid values of its box, every combination."""
    w = np.asarray(ls.weights, float)
    free = np.flatnonzero((w <= 0) & (grid.k_hi > grid.k_lo))
    k0 = np.where(w > 0, grid.k_lo, (grid.k_lo + grid.k_hi) // 2)
    if free.size == 0:
        return k0[None, :]
    axes = [np.unique(np.round(np.linspace(grid.k_lo[j], grid.k_hi[j], points)).astype(np.int64)) for j in free]
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, free.size)
    cand = np.repeat(k0[None, :], mesh.shape[0], axis=0)
    cand[:, free] = mesh
    return cand


def choose_start(ls, grid: DesignGrid, allowed: int, n_screen: int = START_SCREEN, store=None):
    """The start of the search and a line saying how it was chosen: the lowest zones, and for variables
    outside f (the modification, weight 0) the candidate of :func:`start_candidates` whose screened
    reducers (the first ``n_screen`` of the stream, :func:`start_screen`) show the fewest estimated
    failures in the worse mode; ties go to the most room (the scaled mode margin of the
    (allowance + 1)-th most critical screened reducer, the worse mode), then the earlier candidate.
    The box centre of the modification is not a safe start: there a clearance far too large fails
    every reducer's backlash whatever the zones."""
    cand = start_candidates(ls, grid)
    if cand.shape[0] == 1:
        return grid.x(cand[0]), ""
    key = "start"
    saved = store.load(key) if store is not None else None
    if saved is not None and np.array_equal(saved["candidates"], cand):
        fails, room = saved["failures"], saved["room"]
    else:
        idx = np.arange(min(int(n_screen), ls.n_stream), dtype=np.int64)
        fails = np.zeros(cand.shape[0], np.int64)
        room = np.zeros(cand.shape[0])
        q = min(max(allowed, 0), idx.size - 1)
        for i, k in enumerate(cand):
            m = _mode_margins(ls, start_screen(ls, grid.x(k), idx))
            fails[i] = int((m < 0).sum(axis=0).max())
            room[i] = float(np.partition(m, q, axis=0)[q].min())
        if store is not None:
            store.save(key, {"candidates": cand, "failures": fails, "room": room})
    best = min(range(cand.shape[0]), key=lambda i: (fails[i], -room[i], i))
    free = np.flatnonzero(np.asarray(ls.weights, float) <= 0)
    x = grid.x(cand[best])
    names = getattr(ls, "names", None) or [f"x{j}" for j in range(x.size)]
    note = (f"start: the lowest zones with {', '.join(f'{names[j]} = {x[j]:.4g}' for j in free)} (fewest estimated "
            f"failures, {int(fails[best])} in the worse mode of the first {min(int(n_screen), ls.n_stream):,} "
            f"reducers, of {cand.shape[0]} candidates of the weight-0 box; its centre: "
            f"{int(fails[np.argmin(np.abs(cand[:, free] - (grid.k_lo[free] + grid.k_hi[free]) // 2).sum(axis=1))])})")
    return x, note


def sound_optimize(ls, plan: SamplingPlan, *, x_start=None, n_critical: int = N_CRITICAL,
                   max_passes: int = MAX_PASSES, max_complete: int = MAX_COMPLETE,
                   on_pass=None, store=None) -> SearchOutcome:
    """The largest-f grid point accepted on the stream (the module docstring's search)."""
    grid = DesignGrid.of(ls.lower, ls.upper, ls.step)
    allowed = stream_allowance(ls.n_stream, plan)
    n, M = ls.n_stream, len(ls.margin_scales)
    if allowed < 0:
        return SearchOutcome(None, [], allowed, f"the stream of {n} reducers cannot demonstrate AQL {plan.aql:g}")
    estimates = np.full((n, M), np.inf)
    start_note = ""
    if x_start is None:  # the lowest zones; a variable outside f (the modification) by the start screen
        x_start, start_note = choose_start(ls, grid, allowed, store=store)
    k_inc = grid.k_down(x_start)
    k_inc = np.maximum(k_inc, grid.k_lo)
    x_inc = grid.x(k_inc)
    passes = []

    stamp = np.full(n, -1, np.int64)  # the pass whose x each estimate is at
    replay = [store is not None]  # still answering from the store (stops at its first miss or mismatch)

    def recalled(key, x):
        if not replay[0]:
            return None
        saved = store.load(key)
        if saved is None or not np.array_equal(saved["x"], np.asarray(x, float)):
            replay[0] = False  # from here on every step is computed (and saved over what was there)
            return None
        return saved

    def run(x, order, first):
        k = len(passes)
        saved = recalled(f"pass-{k}", x)
        if saved is not None:
            seen = saved["seen"]
            estimates[seen] = saved["margins"]
            stamp[seen] = k
            K = len(ls.modes)
            p = ExactPass(np.asarray(x, float), float(saved["objective_mm"]), saved["failures"].astype(np.int64),
                          [saved[f"failed_{j}"].astype(np.int64) for j in range(K)], int(saved["n_seen"]),
                          ls.n_stream, allowed, float(saved["seconds"]), int(saved["n_refined"]), replayed=True)
        else:
            p = exact_pass(ls, x, order, allowed, estimates, first, stamp, k)
            if store is not None:
                seen = np.asarray(order[:p.n_seen], np.int64)
                store.save(f"pass-{k}", {"x": p.x, "objective_mm": p.objective_mm, "failures": p.failures,
                                         **{f"failed_{j}": f for j, f in enumerate(p.failed)}, "n_seen": p.n_seen,
                                         "seconds": p.seconds, "n_refined": p.n_refined, "seen": seen,
                                         "margins": estimates[seen]})
        passes.append(p)
        if on_pass is not None:
            on_pass(p)
        return p

    x_lo = x_inc.copy()
    n_complete = 0
    if hasattr(ls, "estimate"):  # a cheap screen of every reducer at the start (ranking only)
        saved = recalled("screen", x_inc)
        if saved is not None:
            estimates[:] = saved["margins"]
        else:
            estimates[:] = ls.estimate(x_inc)
            if store is not None:
                store.save("screen", {"x": x_inc, "margins": estimates})
    else:
        p = run(x_inc, np.arange(n), PASS_CHUNK)
        if not p.accepted:
            return _nothing(passes, allowed, p, start_note)
        n_complete = 1
    models = MarginModels(M, grid.step.size, ls.modes, ls.margin_scales)

    def cut(x, idx, failed=()):
        """Cuts at x for reducers idx: the model's margins, never above the exact pass's estimates at x
        (a grid model underestimates maxima), and failing every mode the exact pass failed."""
        base, grad = ls.models(x, idx)
        current = (stamp[idx] == len(passes) - 1)[:, None]  # estimates the last pass made, at x
        base = np.where(current, np.fmin(base, estimates[idx]), base)
        for k, bad in enumerate(failed):
            cols = list(ls.modes[k])
            rows = np.flatnonzero(np.isin(idx, bad))
            ok = ~(base[np.ix_(rows, cols)] < 0).any(axis=1)
            base[rows[ok], cols[-1]] = -1e-9 * abs(ls.margin_scales[cols[-1]])
        models.add(idx, x, base, grad)

    def remodel(x):
        cut(x, np.sort(priority(estimates)[:n_critical]))

    remodel(x_inc)
    message = "the margin models find no larger f"
    trust = TRUST_SHARE
    tried: set = set()
    while True:
        if len(passes) >= max_passes or n_complete >= max_complete:
            message = f"{len(passes)} exact passes ({n_complete} accepted points): the budget"
            break
        k_c = model_search(models, grid, ls.weights, k_inc, allowed, trust_share=trust)
        if np.array_equal(k_c, k_inc):
            break
        if tuple(k_c) in tried:  # the cuts did not exclude a failed candidate: a smaller region
            trust *= 0.5
            if trust < 1e-3:
                message = "the margin models keep proposing a failed candidate"
                break
            continue
        tried.add(tuple(k_c))
        x_c = grid.x(k_c)
        f_inc, f_c = float(np.dot(ls.weights, x_inc)), float(np.dot(ls.weights, x_c))
        if n_complete and f_c - f_inc < MIN_GAIN_SHARE * f_inc:
            message = f"the margin models find no gain of {MIN_GAIN_SHARE:.0%} in f (best {f_c:.4g})"
            break
        crit = models.criticality(x_c)
        rest = priority(estimates)
        rest = rest[~np.isin(rest, crit)]
        p = run(x_c, np.concatenate([crit, rest]), max(crit.size, 1))
        if p.accepted:
            k_inc, x_inc, n_complete = k_c, x_c, n_complete + 1
            trust = min(0.5, 1.5 * trust)
            remodel(x_c)
        else:
            # cuts at the candidate: its failing reducers and the most critical there (the estimates
            # of the reducers this pass saw are at the candidate now)
            trust = 0.5 * trust
            bad = np.unique(np.concatenate(p.failed))
            near = priority(estimates)
            near = near[~np.isin(near, bad)][:max(0, n_critical - bad.size)]
            cut(x_c, np.sort(np.concatenate([bad, near])), p.failed)
    if n_complete == 0:  # only screened so far: the start itself, exactly
        p = run(x_lo, priority(estimates), PASS_CHUNK)
        if not p.accepted:
            return _nothing(passes, allowed, p, start_note)
        x_inc = x_lo
    return SearchOutcome(x_inc, passes, allowed, "; ".join(filter(None, [start_note, message])))


def _nothing(passes, allowed, p, start_note: str = "") -> SearchOutcome:
    return SearchOutcome(None, passes, allowed,
                         "; ".join(filter(None, [start_note, f"no point accepted: the start (the lower corner) has "
                                                 f"{p.failures.tolist()} failures per mode of {p.n_seen} reducers "
                                                 f"(allowance {allowed})"])))


class MemoryStore:
    """A journal of the search's steps in memory (tests; ``pipelines.jobs.optimize.recorder.PassStore`` is the
    lake's, on disk): ``save(key, arrays)``, ``load(key) -> arrays or None``."""

    def __init__(self):
        self.saved: dict = {}

    def save(self, key: str, arrays: dict) -> None:
        self.saved[key] = {k: np.array(v, copy=True) for k, v in arrays.items()}

    def load(self, key: str):
        d = self.saved.get(key)
        return None if d is None else {k: v.copy() for k, v in d.items()}


# --- verification with a plan and the repair -----------------------------------------------------
@dataclass(frozen=True)
class FreshCount:
    """Failures per mode of one fresh verification attempt (curtailed at c + 1 in a mode)."""

    attempt: int
    seed: int
    plan: SamplingPlan
    n_seen: int
    failures: tuple[int, ...]
    failed: tuple  # per mode: the failing indices of the fresh stream
    seconds: float = 0.0
    extra: dict = field(default_factory=dict)  # a limit state's own details (e.g. the reducer's Verification)

    @property
    def passed(self) -> bool:
        return self.n_seen == self.plan.n and all(f <= self.plan.c for f in self.failures)

    @property
    def verdict(self) -> str:
        return "PASS" if self.passed else "FAIL"


def curtailed_count(plan: SamplingPlan, K: int, chunks, judge) -> tuple[int, tuple[int, ...], tuple]:
    """Run ``judge(lo, hi) -> fail (m, K)`` over the plan's n in ``chunks`` until a mode exceeds c."""
    failures = np.zeros(K, np.int64)
    failed = [[] for _ in range(K)]
    seen = 0
    for lo, hi in chunks:
        if (failures > plan.c).any():
            break
        fail = judge(lo, hi)
        seen = hi
        for k in range(K):
            failures[k] += int(fail[:, k].sum())
            failed[k].extend((lo + np.flatnonzero(fail[:, k])).tolist())
    return seen, tuple(int(f) for f in failures), tuple(np.array(f, np.int64) for f in failed)


def back_off(ls, x, count: FreshCount, allowed: int) -> np.ndarray:
    """The repaired design after a failed attempt (the module docstring's rule)."""
    grid = DesignGrid.of(ls.lower, ls.upper, ls.step)
    w = np.asarray(ls.weights, float)
    x = np.asarray(x, float)
    bad = np.unique(np.concatenate(count.failed)) if count.failed else np.zeros(0, np.int64)
    k_x = grid.k_down(x)
    zones = w > 0
    if bad.size:
        base, grad = ls.fresh_models(x, count.attempt, bad)
        scales = np.asarray(ls.margin_scales, float)
        fail_col = np.nan_to_num(base, nan=-1.0) < 0  # (m, M)
        rate = np.where(fail_col[:, :, None], -np.nan_to_num(grad) / scales[None, :, None], 0.0).sum(axis=(0, 1))
        u = np.where(zones, np.maximum(rate, 0.0) / np.where(zones, w, 1.0), 0.0)
    else:
        u = np.zeros_like(w)
    if not (u > 0).any():  # no gradient information: the most expensive-to-keep zone per unit weight
        u = np.where(zones, 1.0 / np.where(zones, w, 1.0), 0.0)
    u = u / u.max()
    # shrink the zones along −u: x(t) = x − t·u·(x − lower); t in (0, 1] by bisection on the models
    lo = np.asarray(ls.lower, float)
    keep = max(0, int(math.floor(allowed * count.n_seen / max(count.plan.n, 1))))

    def remaining(t):
        xt = x - t * u * (x - lo)
        if not bad.size:
            return 0
        m = base + np.einsum("imd,d->im", np.nan_to_num(grad), xt - x)
        return int(sum((m[:, list(cols)] < 0).any(axis=1).sum() for cols in ls.modes))

    t_lo, t_hi = 0.0, 1.0
    if remaining(1.0) > keep:
        t_lo = t_hi = 1.0
    for _ in range(14):
        if t_hi - t_lo < 1e-4:
            break
        mid = 0.5 * (t_lo + t_hi)
        if remaining(mid) <= keep:
            t_hi = mid
        else:
            t_lo = mid
    k_new = grid.k_down(x - t_hi * u * (x - lo))
    if np.array_equal(k_new[zones], k_x[zones]):  # at least one grid step of the steepest zone
        j = np.flatnonzero(zones & (k_x > grid.k_lo))
        if j.size:
            j = j[np.argmax(u[j])]
            k_new[j] = k_x[j] - 1
    k_new[~zones] = k_x[~zones]
    x_new = grid.x(k_new)
    x_new[~zones] = x[~zones]  # the modification (weight 0) is kept
    return x_new


@dataclass
class RepairOutcome:
    x: np.ndarray
    counts: list  # FreshCount per attempt
    designs: list  # the design verified at each attempt

    @property
    def passed(self) -> bool:
        return bool(self.counts) and self.counts[-1].passed


def verify_and_repair(ls, x, plan: SamplingPlan, attempts: int, allowed: int) -> RepairOutcome:
    """Attempt a = 0 … ``attempts`` − 1 on fresh stream a with ``plan`` (its β already split over the
    attempts); after a FAIL, :func:`back_off`. Stops at the first PASS."""
    x = np.asarray(x, float)
    counts, designs = [], []
    for a in range(attempts):
        c = ls.fresh(x, a, plan)
        counts.append(c)
        designs.append(x.copy())
        if c.passed or a == attempts - 1:
            break
        x = back_off(ls, x, c, allowed)
    return RepairOutcome(x, counts, designs)


# --- a limit state with a closed-form failure probability ----------------------------------------
class LinearGaussianLimitState:
    """g(x) = a − Σ_j b_j·x_j·Z_j with Z_j standard normal: fails when g < 0, one mode.

    P(fail | x) = Φ(−a / √(Σ b_j² x_j²)) exactly. Zones x_j on [lower, upper] with grid ``step``,
    f = Σ w_j x_j. The optimisation stream and every fresh attempt draw their own Z from ``seed``.
    """

    modes = ((0,),)

    def __init__(self, a, b, lower, upper, weights, step, n_stream: int, seed: int):
        self.a, self.b = float(a), np.asarray(b, float)
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.weights, self.step = np.asarray(weights, float), np.asarray(step, float)
        self.n_stream, self.seed = int(n_stream), int(seed)
        self.margin_scales = np.array([abs(self.a)])
        self.Z = self._draws(0, self.n_stream)

    def _draws(self, stream: int, n: int) -> np.ndarray:
        return np.random.default_rng([self.seed, stream]).standard_normal((n, self.b.size))

    def p_fail(self, x) -> float:
        return float(ndtr(-self.a / math.sqrt(float(np.sum((self.b * np.asarray(x, float)) ** 2)))))

    def _g(self, Z, x):
        return self.a - Z @ (self.b * np.asarray(x, float))

    def decide(self, x, idx):
        g = self._g(self.Z[idx], x)
        return (g < 0)[:, None], g[:, None], 0

    def models(self, x, idx):
        Z = self.Z[idx]
        return self._g(Z, x)[:, None], (-Z * self.b)[:, None, :]

    def fresh(self, x, attempt: int, plan: SamplingPlan) -> FreshCount:
        Z = self._draws(1 + attempt, plan.n)
        g = self._g(Z, x)
        seen, failures, failed = curtailed_count(
            plan, 1, ((lo, min(lo + 256, plan.n)) for lo in range(0, plan.n, 256)),
            lambda lo, hi: (g[lo:hi] < 0)[:, None])
        return FreshCount(attempt, self.seed, plan, seen, failures, failed)

    def fresh_models(self, x, attempt: int, idx):
        Z = self._draws(1 + attempt, int(np.max(idx)) + 1)[idx]
        return self._g(Z, x)[:, None], (-Z * self.b)[:, None, :]
