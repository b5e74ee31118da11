"""From the driver's optimum to a recommendation that passed a fresh verification.

A single-disk problem: :func:`plan_recommendation` (the verification plan, attempts on fresh
streams with β split over them, the margin-gradient back-off of :mod:`pipelines.jobs.optimize.margin`).
An assembly keeps the older loop below (``recommend``), but its back-off is the same margin-gradient
rule (:func:`pipelines.jobs.optimize.margin.back_off` on :class:`AssemblyMargins`: the failing fresh
assemblies' margins and their slopes in the zones, per unit weight), not a uniform shrink.

The optimum was selected as the best of many points on the same N draws, so it can fail fresh
ones (DESIGN.md §8). ``recommend`` (an assembly): round the zones down to the manufacturable step
(``[optimize] zone_step_mm``; angles so that their arc at the eccentricity is a multiple of it, as in
:mod:`pipelines.jobs.optimize.assembly`), verify on fresh stream attempt 0; while it fails, back off along
the failing assemblies' margin gradient per unit weight (at least one grid step of the steepest zone;
the modification, class 2, is kept), verified on the next fresh stream (attempt 1, 2, ...) — at most
``max_repairs`` times. A failing verification stops as soon as its FAIL is certain. What is returned is
what passed (or the last that failed). Without any feasible point the search starts from the point of
best merit (the least infeasible): the fresh verification is the gate either way. (Before, an assembly
backed off uniformly, TZ ← TZ_lo + r·(TZ − TZ_lo) with r = ``repair_factor``, every zone alike:
:data:`UNIFORM_BACK_OFF` names that rule.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from engine.geometry import Modification

from ...model.sampling import Tolerances
from .assembly import round_zones_down
from .fresh import Verification, fresh_verification


#: the back-off rules, as the output states them
MARGIN_BACK_OFF = "back-off along the failing reducers' margin gradient per unit weight"
UNIFORM_BACK_OFF = ("uniform back-off: every zone TZ <- TZ_lo + r*(TZ - TZ_lo) alike, r = [optimize] repair_factor "
                    "(no margin models: the back-off does not follow the failing reducers' margins)")


class AssemblyMargins:
    """The failing fresh assemblies of an assembly problem as the limit state of
    :func:`pipelines.jobs.optimize.margin.back_off` (``fresh_models`` only).

    Margins per assembly as :class:`pipelines.jobs.optimize.problem.StreamLimitState`'s for one disk (min
    clearance + the interference tolerance, KE limit − max KE, backlash limit − max backlash; a binding
    assembly fails its clearance column), on the grid of its margin models (``MODEL_STEP_DEG``, or the
    config's step if finer), and their slopes in every variable by forward differences of
    ``MODEL_FD_SHARE`` of its box (backward at the upper bound): the draws only rescale with the zones, so
    fresh assembly i of attempt a is redrawn alone at any zones. The grid of the design vector is the zone
    step in mm and, for an angle, the angle whose arc at the eccentricity is that step (as
    :func:`pipelines.jobs.optimize.assembly.round_zones_down` rounds it)."""

    modes = ((0, 1), (0, 2))

    def __init__(self, problem):
        from engine.analysis import input_grid_deg

        from .problem import CLEARANCE_SCALE_MM, MODEL_STEP_DEG

        c = problem.config
        self.problem, self.config = problem, c
        self.lower, self.upper = np.asarray(problem.lower, float), np.asarray(problem.upper, float)
        k = len(problem.zone_names)
        self.weights = np.zeros(self.lower.size)
        self.weights[:k] = problem.weights
        registry = c.assembly.registry
        self.step = np.array([c.zone_step_mm if j >= k or registry[name].unit == "mm" else c.zone_step_mm / c.design.e
                              for j, name in enumerate(problem.names)])
        self.margin_scales = np.array([CLEARANCE_SCALE_MM, c.ke_limit_arcsec, c.backlash_limit_arcsec])
        self.grid_deg = input_grid_deg(c.input.start_deg, c.input.stop_deg, min(MODEL_STEP_DEG, c.input.step_deg))

    def _margins(self, x, seed: int, idx) -> np.ndarray:
        from engine.exact_numba import INTERFERENCE_TOL_MM
        from ...model.assembly_sampling import sample_assemblies

        c, a = self.config, self.config.assembly
        tol, mod = self.problem.split(x)
        rows = []
        for i in np.asarray(idx, np.int64):
            g = sample_assemblies(c.design, mod, a.disks, a.output(), a.zones(tol), seed, int(i), 1)
            r = self.problem.executor.evaluate_assemblies(g, self.grid_deg, c.solver)
            clearance = float(r["min_clearance_mm"][0]) + INTERFERENCE_TOL_MM
            if bool(r["is_binding"][0]):
                clearance = min(clearance, -INTERFERENCE_TOL_MM)
            m = [clearance, c.ke_limit_arcsec - float(r["max_ke_arcsec"][0]),
                 c.backlash_limit_arcsec - float(r["max_backlash_arcsec"][0])]
            if clearance < 0:
                m[1] = m[2] = math.nan
            rows.append(m)
        return np.array(rows, float).reshape(-1, 3)

    def fresh_models(self, x, attempt: int, idx):
        """(base (m, 3), grad (m, 3, d)) of fresh assemblies ``idx`` of attempt ``attempt`` at x."""
        from .fresh import verification_seed
        from .problem import MODEL_FD_SHARE

        x = np.asarray(x, float)
        seed = verification_seed(self.config.seed, attempt)
        base = self._margins(x, seed, idx)
        grad = np.zeros(base.shape + (x.size,))
        span = self.upper - self.lower
        for j in range(x.size):
            if span[j] <= 0 or self.weights[j] <= 0:
                continue  # a variable outside f (the modification) is kept by the back-off
            h = MODEL_FD_SHARE * span[j]
            if x[j] + h > self.upper[j]:
                h = -h
            xj = x.copy()
            xj[j] += h
            grad[:, :, j] = (self._margins(xj, seed, idx) - base) / h
        return base, grad


@dataclass
class Recommendation:
    """The recommended zones and modification and the verifications that led to them."""

    tolerances: Tolerances
    modification: Modification
    objective_mm: float
    steps: int  # back-off steps taken
    verifications: list[Verification] = field(default_factory=list)
    #: how a failed verification changed the design (said with every repair step)
    back_off: str = MARGIN_BACK_OFF

    @property
    def verification(self) -> Verification | None:
        return self.verifications[-1] if self.verifications else None

    @property
    def verdict(self) -> str | None:
        return None if self.verification is None else self.verification.verdict

    @property
    def rounded_objective_mm(self) -> float:
        """f of the design first verified (the optimum rounded down to the zone grid, before any repair)."""
        return self.verifications[0].objective_mm if self.verifications else self.objective_mm

    def objective_path(self, optimum_mm: float | None, zone_step_mm: float) -> str:
        """Where f went from the driver's optimum to the recommendation, and why: the rounding down
        to the zone grid (a DIRECT optimum lies off the grid; each zone loses up to one step times its
        weight), then the repair steps (each after a failed fresh verification)."""
        rounded, final = self.rounded_objective_mm, self.objective_mm
        parts = []
        if optimum_mm is not None and math.isfinite(optimum_mm):
            parts.append(f"optimum f = {optimum_mm:.4f} mm")
            if abs(rounded - optimum_mm) > 1e-12:
                parts.append(f"rounded down to the {1000 * zone_step_mm:g} µm zone grid: f = {rounded:.4f} mm "
                             f"({rounded - optimum_mm:+.4f} mm, {100 * (rounded - optimum_mm) / optimum_mm:+.1f} %)")
            else:
                parts.append("on the zone grid")
        parts.append(f"{self.steps} repair step{'s' if self.steps != 1 else ''}"
                     + (f": f = {final:.4f} mm ({final - rounded:+.4f} mm; {self.back_off})" if self.steps else ""))
        return "; ".join(parts)


def plan_recommendation(problem, x) -> Recommendation:
    """The single-disk recommendation: ``x`` rounded down to the grid, then
    :func:`pipelines.jobs.optimize.margin.verify_and_repair` (the plan of ``verification_plan``, each
    attempt its own fresh stream, β split over the declared attempts, back-off along the failing
    reducers' margin gradient per unit weight)."""
    from .margin import DesignGrid, stream_allowance, verification_plan, verify_and_repair
    from .problem import StreamLimitState

    ls = StreamLimitState(problem)
    plan, attempts = verification_plan(problem.config)
    grid = DesignGrid.of(ls.lower, ls.upper, ls.step)
    x0 = np.asarray(x, float).copy()
    zones = ls.weights > 0
    x0[zones] = grid.x(grid.k_down(x0))[zones]
    r = verify_and_repair(ls, x0, plan, attempts, stream_allowance(ls.n_stream, plan))
    tol, mod = problem.split(r.x)
    return Recommendation(tol, mod, problem.objective_mm(r.x), len(r.counts) - 1,
                          [c.extra["verification"] for c in r.counts])


def recommend(problem, x, *, verify: bool | None = None) -> Recommendation:
    """Round, verify and (while it fails) back off from design vector ``x`` of ``problem``: a single-disk
    problem by :func:`plan_recommendation`; an assembly by the loop below (attempt a on fresh stream a,
    up to ``[optimize] max_repairs`` back-offs, each along the failing assemblies' margin gradient per
    unit weight: :func:`_assembly_back_off`)."""
    c = problem.config
    if (c.verify if verify is None else verify) and c.reducer.margin_models:
        return plan_recommendation(problem, x)
    x = np.asarray(x, dtype=float).copy()
    verify = c.verify if verify is None else verify
    weights = problem.weights
    verifications: list[Verification] = []
    for step in range(c.max_repairs + 1):
        tol0, mod = problem.split(x)
        tol = round_zones_down(tol0, c.zone_step_mm, c.design)  # every zone by its unit (mm zones to the step)
        objective = float(np.dot(weights, list(tol.as_dict().values())))
        if not verify:  # nothing verified, nothing backed off
            return Recommendation(tol, mod, objective, 0, back_off=UNIFORM_BACK_OFF)
        v = fresh_verification(c, tol, mod, attempt=step, executor=problem.executor, stop_on_fail=True,
                               collect_failed=True)
        verifications.append(v)
        if v.passed or step == c.max_repairs:
            break
        x = _assembly_back_off(AssemblyMargins(problem), x, tol, v)
    return Recommendation(tol, mod, objective, len(verifications) - 1, verifications)


def _assembly_back_off(margins: AssemblyMargins, x, tol, v: Verification) -> np.ndarray:
    """The design after assembly verification ``v`` failed: :func:`pipelines.jobs.optimize.margin.back_off`
    from the verified (rounded) zones along the failing assemblies' margin gradient per unit weight, the
    models leaving at most the allowance of a stream of the plan's n failing (scaled to the n judged)."""
    from .margin import FreshCount, back_off, stream_allowance

    k = len(margins.problem.zone_names)
    x_r = np.asarray(x, float).copy()
    x_r[:k] = list(tol.as_dict().values())
    count = FreshCount(v.attempt, v.seed, v.plan, v.n, (v.ke.failures, v.backlash.failures), v.failed)
    return back_off(margins, x_r, count, max(0, stream_allowance(v.plan.n, v.plan)))
