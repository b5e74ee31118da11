"""From the driver's optimum to a recommendation that passed a fresh verification.

A single-disk problem: :func:`plan_recommendation` (the verification plan, attempts on fresh
streams with β split over them, the margin-gradient back-off of :mod:`pipelines.jobs.optimize.margin`).
An assembly (no margin models yet) keeps the older rule below.

The optimum was selected as the best of many points on the same N draws, so it can fail fresh
ones (DESIGN.md §8). ``recommend``: round the zones down to the manufacturable step
(``[optimize] zone_step_mm``), verify on fresh stream attempt 0; while it fails, back off —
every zone moves toward its lower bound, TZ ← TZ_lo + r·(TZ − TZ_lo) with r = ``repair_factor``
(f falls along its gradient, the weights, since every zone shrinks), rounded down again and
verified on the next fresh stream (attempt 1, 2, ...) — at most ``max_repairs`` times (an assembly's
zones likewise, every zone of its design vector; angles rounded as in :mod:`pipelines.jobs.optimize.assembly`). A failing
verification stops as soon as its FAIL is certain. The modification (class 2) is kept. What is
returned is what passed (or the last that failed). Without any feasible point the search starts
from the point of best merit (the least infeasible): the fresh verification is the gate either way.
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
                    "(an assembly has no margin models: the back-off does not follow the failing assemblies' margins)")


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
    problem by :func:`plan_recommendation`; an assembly by the uniform back-off below."""
    c = problem.config
    if (c.verify if verify is None else verify) and c.reducer.margin_models:
        return plan_recommendation(problem, x)
    k = len(problem.zone_names)
    x = np.asarray(x, dtype=float).copy()
    lo = problem.lower[:k]
    verify = c.verify if verify is None else verify
    weights = problem.weights
    verifications: list[Verification] = []
    for step in range(c.max_repairs + 1):
        tol0, mod = problem.split(x)
        tol = round_zones_down(tol0, c.zone_step_mm, c.design)  # every zone by its unit (mm zones to the step)
        objective = float(np.dot(weights, list(tol.as_dict().values())))
        if not verify:
            return Recommendation(tol, mod, objective, 0, back_off=UNIFORM_BACK_OFF)
        v = fresh_verification(c, tol, mod, attempt=step, executor=problem.executor, stop_on_fail=True)
        verifications.append(v)
        if v.passed or step == c.max_repairs:
            break
        x[:k] = lo + c.repair_factor * (x[:k] - lo)
    return Recommendation(tol, mod, objective, len(verifications) - 1, verifications, back_off=UNIFORM_BACK_OFF)
