"""Rare failure rates of one tolerance design by subset simulation (OpenTURNS ``SubsetSampling``).

The inputs are the standard variables of the Monte Carlo draws (``pipelines.model.sampling``): per pin
A_Rrp, A_Rp, Re, Re_theta and per reducer D_A, Fp, A_A, one vector u ~ N(0, I) of dimension
4·np + 3 per reducer. They map to the draws as the Monte Carlo does: normals are used as they are
(Re = |u|·TZ/6 happens in ``errors_from_draws``), Re_theta = Φ(u) is uniform. The limit state is a
continuous margin, failure g(u) ≤ 0 (Au & Beck, Prob. Eng. Mech. 16 (2001) 263–277):

    g = min((KE_lim − max KE)/KE_lim, (BL_lim − max BL)/BL_lim, (c_min + tol)/c_ref)

with c_min the smallest pin clearance over the grid (negative: interference) and c_ref the
error-free reducer's (the clearance the modification provides). ``mode`` keeps the KE and
clearance terms ("KE", interference counts as a KE failure), the backlash and clearance terms
("backlash"), or all three ("any"). Only g's sign defines failure, so the scaling changes the
intermediate levels, not the rate.

Max-type responses over 47 inputs have many failure regions: single runs spread far more than
their c.o.v. says (some miss a region, some stall), so claims combine independent replicates and
a run that stalls makes the claim not converged rather than optimistic.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.special import ndtr, ndtri
from scipy.stats import norm

from engine.errors import INTERFERENCE_TOL_MM
from engine.geometry import Design, Modification

from ...executor.local import LocalExecutor
from ...model.sampling import VARIABLES, Tolerances, sample_geometry, standard_draws
from ...model.bounds import RateClaim, rate_claim

MODES = ("KE", "backlash", "any")
#: clearance reference when the error-free reducer has none (mm)
FALLBACK_CLEARANCE_MM = 1e-3


def input_dimension(np_: int) -> int:
    """Standard variables per reducer: 4 per pin, 3 per reducer."""
    return sum(np_ if kind == "pin" else 1 for _, kind in VARIABLES.values())


def draws_from_normals(u: np.ndarray, np_: int) -> dict[str, np.ndarray]:
    """Draws (as ``standard_draws`` returns them) of rows of standard normals u (n, 4·np + 3)."""
    u = np.asarray(u, dtype=float)
    if u.ndim != 2 or u.shape[1] != input_dimension(np_):
        raise ValueError(f"u: expected shape (n, {input_dimension(np_)}), got {u.shape}")
    out, col = {}, 0
    for name, (_, kind) in VARIABLES.items():
        width = np_ if kind == "pin" else 1
        block = u[:, col:col + width]
        col += width
        if name == "Re_theta":
            block = ndtr(block)
        out[name] = np.ascontiguousarray(block if kind == "pin" else block[:, 0])
    return out


def normals_from_draws(draws: dict[str, np.ndarray]) -> np.ndarray:
    """Inverse of :func:`draws_from_normals` (Re_theta through Φ⁻¹)."""
    cols = []
    for name, (_, kind) in VARIABLES.items():
        v = draws[name]
        v = ndtri(v) if name == "Re_theta" else v
        cols.append(v if kind == "pin" else v[:, None])
    return np.hstack(cols)


@dataclass
class ReducerLimitState:
    """g(u) of one tolerance design, the maxima taken by ``engine.batch.evaluate`` on ``input_deg``.

    ``clearance_scale_mm`` None: the error-free reducer's min clearance on that grid (c_ref).
    ``evaluations`` counts the reducers evaluated.
    """

    design: Design
    modification: Modification
    tolerances: Tolerances
    ke_limit_arcsec: float
    backlash_limit_arcsec: float
    input_deg: np.ndarray
    solver: str = "exact"
    mode: str = "any"
    clearance_scale_mm: float | None = None
    threads: int | None = None
    evaluations: int = field(default=0, init=False)

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"mode: must be one of {MODES}, got {self.mode!r}")
        for name in ("ke_limit_arcsec", "backlash_limit_arcsec"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: must be a positive limit, got {v!r}")
        self.input_deg = np.asarray(self.input_deg, dtype=float)
        self._executor = LocalExecutor(self.threads)
        if self.clearance_scale_mm is None:
            zero = {k: np.zeros((1, self.design.np) if kind == "pin" else 1) for k, (_, kind) in VARIABLES.items()}
            c = float(self.summaries(zero)["min_clearance_mm"][0])
            self.clearance_scale_mm = c if c > 0 else FALLBACK_CLEARANCE_MM
            self.evaluations = 0

    @property
    def dimension(self) -> int:
        return input_dimension(self.design.np)

    def summaries(self, draws: dict) -> dict:
        """``engine.batch.evaluate`` summaries of the drawn reducers (counted in ``evaluations``)."""
        geom = sample_geometry(self.design, self.modification, self.tolerances, seed=0, draws=draws)
        n = geom.n
        self.evaluations += n
        return self._executor.evaluate(geom, self.input_deg, self.solver)

    def margins_from_draws(self, draws: dict) -> dict[str, np.ndarray]:
        """Relative margins "KE", "backlash", "clearance" (≤ 0: that term fails) of the drawn reducers."""
        r = self.summaries(draws)
        with np.errstate(invalid="ignore"):
            ke = (self.ke_limit_arcsec - r["max_ke_arcsec"]) / self.ke_limit_arcsec
            bl = (self.backlash_limit_arcsec - r["max_backlash_arcsec"]) / self.backlash_limit_arcsec
        clearance = (r["min_clearance_mm"] + INTERFERENCE_TOL_MM) / self.clearance_scale_mm
        # every angle interfering leaves the maxima NaN; the clearance term is then negative
        return {"KE": np.where(np.isnan(ke), -np.inf, ke), "backlash": np.where(np.isnan(bl), -np.inf, bl),
                "clearance": clearance}

    def g_of_margins(self, m: dict[str, np.ndarray]) -> np.ndarray:
        if self.mode == "KE":
            return np.minimum(m["KE"], m["clearance"])
        if self.mode == "backlash":
            return np.minimum(m["backlash"], m["clearance"])
        return np.minimum(np.minimum(m["KE"], m["backlash"]), m["clearance"])

    def g_from_draws(self, draws: dict) -> np.ndarray:
        return self.g_of_margins(self.margins_from_draws(draws))

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """g of rows u (n, dimension) of standard normals."""
        return self.g_from_draws(draws_from_normals(u, self.design.np))


@dataclass(frozen=True)
class SubsetClaim:
    """A subset-simulation estimate of one failure rate against ``target``.

    ``coefficient_of_variation`` is the one the interval uses: per run the sum of the per-level
    c.o.v.s (Au & Beck 2001 §5: the bound for fully correlated levels, ≥ OpenTURNS's root sum of
    squares, ``reported_cov``); with replicates the larger of that over √R and the replicates'
    own spread. ``lower``/``upper``: the lognormal interval at level 2·confidence − 1; PASS means
    upper ≤ target. Multimodal max-type limit states spread more than any of these c.o.v.s
    suggest at small N: prefer replicates.
    """

    mode: str
    estimate: float
    coefficient_of_variation: float
    lower: float
    upper: float
    target: float
    evaluations: int
    levels: int
    samples_per_level: int
    confidence: float = 0.95
    reported_cov: float = math.nan
    replicate_estimates: tuple[float, ...] = ()
    is_converged: bool = True  # every run reached g ≤ 0 (else the interval is [0, 1])
    replicate_evaluations: tuple[int, ...] = ()

    @property
    def verdict(self) -> str:
        return "PASS" if self.upper <= self.target else "FAIL"

    @property
    def passed(self) -> bool:
        return self.verdict == "PASS"

    def text(self) -> str:
        level = f"{100 * (2 * self.confidence - 1):g}"
        sign = "≤" if self.passed else ">"
        runs = f" × {len(self.replicate_estimates)} runs" if len(self.replicate_estimates) > 1 else ""
        if not self.is_converged:
            runs += ", NOT CONVERGED"
        return (f"{self.mode}: subset simulation {self.estimate:.2e} ({self.estimate * 1e6:.3g} ppm, c.o.v. "
                f"{self.coefficient_of_variation:.2f}, {self.evaluations} reducers, {self.levels} levels{runs}); "
                f"{level} % interval {self.lower:.2e}–{self.upper:.2e}, {100 * self.confidence:g} % upper "
                f"bound {self.upper:.2e} {sign} target {self.target:.2e}: {self.verdict}")

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__} | {"verdict": self.verdict}


def lognormal_interval(estimate: float, cov: float, level: float) -> tuple[float, float]:
    """Interval estimate·exp(∓z·s), s² = ln(1 + cov²): positive, and ≈ ±z·cov for small cov."""
    if estimate <= 0 or not math.isfinite(cov):
        return 0.0, 1.0
    z = float(norm.ppf((1.0 + level) / 2.0))
    s = math.sqrt(math.log1p(cov * cov))
    return estimate * math.exp(-z * s), min(1.0, estimate * math.exp(z * s))


def replicate_seed(seed: int, replicate: int) -> int:
    """OpenTURNS seed of run ``replicate`` of ``seed``: distinct streams for distinct (seed, run)."""
    if seed < 0:
        raise ValueError(f"seed: must be >= 0, got {seed}")
    return int(np.random.SeedSequence([int(seed), int(replicate)]).generate_state(1, np.uint32)[0])


class _OverBudget(Exception):
    """A run asked for more limit-state evaluations than its levels allow."""


def _one_run(limit_state, dimension: int, samples_per_level: int, conditional_probability: float,
             proposal_range: float | None, seed: int, block: int, minimum_probability: float,
             max_levels: int) -> tuple[float, float, float, int, int, bool]:
    """(estimate, summed per-level c.o.v., OpenTURNS c.o.v., evaluations, levels, reached g ≤ 0) of one run."""
    import openturns as ot

    counter = {"n": 0}
    budget = int(max_levels) * int(samples_per_level)

    def g_sample(x):
        u = np.asarray(x, dtype=float)
        if counter["n"] + u.shape[0] > budget:
            raise _OverBudget(f"more than {max_levels} levels")
        counter["n"] += u.shape[0]
        return np.asarray(limit_state(u), dtype=float).reshape(-1, 1)

    model = ot.PythonFunction(int(dimension), 1, func_sample=g_sample)
    y = ot.CompositeRandomVector(model, ot.RandomVector(ot.Normal(int(dimension))))
    event = ot.ThresholdEvent(y, ot.LessOrEqual(), 0.0)
    ot.RandomGenerator.SetSeed(int(seed))
    algo = ot.SubsetSampling(event)
    algo.setConditionalProbability(float(conditional_probability))
    algo.setBlockSize(block)
    algo.setMaximumOuterSampling(int(samples_per_level) // block)
    algo.setMinimumProbability(float(minimum_probability))
    if proposal_range is not None:
        algo.setProposalRange(float(proposal_range))
    try:
        algo.run()
    except RuntimeError as exc:  # OpenTURNS wraps g_sample's exception; below its minimum it raises
        if "more than" not in str(exc) and "Probability estimate too small" not in str(exc):
            raise
        return math.nan, math.inf, math.inf, counter["n"], int(max_levels), False
    result = algo.getResult()
    pf = float(result.getProbabilityEstimate())
    levels = int(algo.getStepsNumber())
    thresholds = [float(t) for t in algo.getThresholdPerStep()]
    converged = bool(thresholds) and thresholds[-1] <= 0.0
    if pf <= 0 or not converged:
        return pf, math.inf, math.inf, counter["n"], levels, converged
    per_level = [float(c) for c in algo.getCoefficientOfVariationPerStep()]
    return pf, float(sum(per_level)), float(result.getCoefficientOfVariation()), counter["n"], levels, True


def subset_failure_rate(limit_state: Callable[[np.ndarray], np.ndarray], dimension: int, *, target: float,
                        mode: str = "any", samples_per_level: int = 2000, conditional_probability: float = 0.1,
                        proposal_range: float | None = None, seed: int = 0, replicates: int = 1,
                        confidence: float = 0.95, block_size: int | None = None,
                        minimum_probability: float = 1e-12, max_levels: int = 30) -> SubsetClaim:
    """P(g(U) ≤ 0), U ~ N(0, I_dimension), by subset simulation (OpenTURNS ``SubsetSampling``).

    Parameters
    ----------
    limit_state : rows u (n, dimension) -> g (n,), vectorised (e.g. a :class:`ReducerLimitState`).
    samples_per_level : N, the reducers of each level (the first is plain Monte Carlo).
    conditional_probability : p0, the share of each level that seeds the next.
    proposal_range : width of OpenTURNS's uniform component-wise proposal (None: its default).
    seed : sets OpenTURNS's generator seed of each run (:func:`replicate_seed`); deterministic.
    replicates : R independent runs; the estimate is their mean.
    block_size : points per call of ``limit_state`` (default: ``samples_per_level``).
    minimum_probability, max_levels : a run stops when its estimate falls below
        ``minimum_probability`` or it needs more than ``max_levels``·N evaluations without reaching
        g ≤ 0 (Markov chains stuck on a plateau); the claim is then not converged: no estimate,
        interval [0, 1], FAIL.
    """
    if samples_per_level < 10:
        raise ValueError(f"samples_per_level: must be >= 10, got {samples_per_level}")
    if not 0.0 < conditional_probability < 1.0:
        raise ValueError(f"conditional_probability: must lie in (0, 1), got {conditional_probability!r}")
    if int(replicates) != replicates or replicates < 1:
        raise ValueError(f"replicates: must be an integer >= 1, got {replicates!r}")
    block = int(block_size or samples_per_level)
    if samples_per_level % block:
        raise ValueError(f"block_size: must divide samples_per_level ({samples_per_level}), got {block}")
    runs = [_one_run(limit_state, dimension, samples_per_level, conditional_probability, proposal_range,
                     replicate_seed(seed, r), block, minimum_probability, max_levels) for r in range(int(replicates))]
    estimates = np.array([r[0] for r in runs])
    pf = float(estimates.mean())
    evaluations = sum(r[3] for r in runs)
    levels = max(r[4] for r in runs)
    reported = float(np.mean([r[2] for r in runs])) / math.sqrt(len(runs))
    cov = float(np.mean([r[1] for r in runs])) / math.sqrt(len(runs))
    if len(runs) > 1 and pf > 0:
        cov = max(cov, float(estimates.std(ddof=1)) / pf / math.sqrt(len(runs)))
    converged = all(r[5] for r in runs)
    if not converged:
        pf = math.nan
    if not pf > 0:
        cov = reported = math.inf
    lower, upper = lognormal_interval(pf, cov, 2.0 * confidence - 1.0)
    return SubsetClaim(mode=mode, estimate=pf, coefficient_of_variation=cov, lower=lower, upper=upper,
                       target=float(target), evaluations=evaluations, levels=levels,
                       samples_per_level=int(samples_per_level), confidence=confidence, reported_cov=reported,
                       replicate_estimates=tuple(float(e) for e in estimates), is_converged=converged,
                       replicate_evaluations=tuple(int(r[3]) for r in runs))


def reducer_failure_rate(limit_state: ReducerLimitState, *, target: float, **options) -> SubsetClaim:
    """Subset simulation of one tolerance design (``options`` as :func:`subset_failure_rate`)."""
    return subset_failure_rate(limit_state, limit_state.dimension, target=target, mode=limit_state.mode, **options)


def monte_carlo_failure_rate(limit_state: ReducerLimitState, *, seed: int, samples: int, target: float,
                             start: int = 0, chunk: int = 10_000, confidence: float = 0.95) -> tuple[RateClaim, np.ndarray]:
    """Plain Monte Carlo of the same event on the common-random-number draws of ``seed``.

    Returns the Clopper–Pearson :class:`RateClaim` and g of every reducer.
    """
    np_ = limit_state.design.np
    g = np.concatenate([limit_state.g_from_draws(standard_draws(seed, lo, min(chunk, start + samples - lo), np_))
                        for lo in range(start, start + samples, chunk)])
    return rate_claim(limit_state.mode, int((g <= 0).sum()), samples, target, confidence), g
