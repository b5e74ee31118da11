"""Rare failure rates of a recommendation by subset simulation (``cyclo verify --method subset``).

For a Pc that plain Monte Carlo cannot demonstrate in minutes (1e-5 … 1e-6), each mode's rate is
estimated by subset simulation (:mod:`pipelines.jobs.reliability.subset`, OpenTURNS) on the continuous
limit state (the margin to the limit, the min clearance for interference), with the maxima over
the input grid of ``step_deg``. Caveat (measured, tests/test_reliability_subset.py): it agrees
with plain Monte Carlo at Pf ≈ 1e-3 and converges at 1e-3 … 1e-5; at 1e-6 the configured runs are
NOT trustworthy (max-type responses have many failure regions; single runs miss some). The claim
is printed with that caveat; the verdict is PASS only when every mode's upper bound at the
confidence 1 − β of the run's plan (one attempt's consumer's risk) is ≤ the plan's LTPD.
"""
from __future__ import annotations

from engine.analysis import input_grid_deg
from engine.errors import ERRORS
from engine.geometry import Modification

from ...lake import Lake
from ..reliability.subset import ReducerLimitState, reducer_failure_rate
from ...model.sampling import Tolerances
from .fresh import recommendation_key, verification_seed
from .runner import load_run

CAVEAT = ("caveat: subset simulation agrees with plain Monte Carlo at Pf ≈ 1e-3 and converges at 1e-3…1e-5; "
          "at 1e-6 it is NOT trustworthy as configured (many failure regions), and its maxima are grid maxima")
SAMPLES_PER_LEVEL = 2000


def subset_verify(lake: Lake, optimize_run_id: str, *, seed: int | None = None, maxima: str | None = None,
                  step_deg: float | None = None, samples_per_level: int = SAMPLES_PER_LEVEL,
                  executor=None) -> dict:
    """Subset-simulation claims (KE, backlash) of the recommendation of ``optimize_run_id``."""
    config, _, result = load_run(lake, optimize_run_id)
    if not config.reducer.subset_simulation:
        raise ValueError(f"run {optimize_run_id}: [assembly]: subset simulation covers the single-disk reducer "
                         "only; verify an assembly with --method mc")
    if result.get(f"tz_{ERRORS.zone_names[0]}_mm") is None:
        raise ValueError(f"run {optimize_run_id}: found no feasible point, there is no recommendation to verify")
    if maxima == "refined":
        raise ValueError("--maxima refined: subset simulation uses grid maxima (--step-deg); use --maxima grid")
    tol = Tolerances(**{k: result[f"tz_{k}_mm"] for k in ERRORS.zone_names})
    mod = Modification(result["dRp_mm"], result["dRrp_mm"])
    step = config.verify_step_deg if step_deg is None else step_deg
    grid = input_grid_deg(config.input.start_deg, config.input.stop_deg, step)
    key = recommendation_key(config.design, mod, tol.as_dict())
    seed = verification_seed(config.seed, 2000, key=key) if seed is None else int(seed)
    # judged by the run's plan: its LTPD at the confidence 1 − β of one attempt (what a plan's PASS claims)
    plan = config.verification_plan()
    confidence = 1.0 - plan.consumer_risk
    claims = []
    for mode in ("KE", "backlash"):
        ls = ReducerLimitState(config.design, mod, tol, config.ke_limit_arcsec, config.backlash_limit_arcsec, grid,
                               config.solver, mode=mode, threads=config.threads)
        claims.append(reducer_failure_rate(ls, target=plan.ltpd, seed=seed,
                                           samples_per_level=samples_per_level, confidence=confidence))
    verdict = "PASS" if all(c.passed for c in claims) else "FAIL"
    judged = (f"judged by the run's plan: each mode's {100 * confidence:.4g} % upper bound ≤ LTPD {plan.ltpd:g} "
              f"(β {plan.consumer_risk:.3g} per attempt, as a plan's PASS claims; a subset estimate has no "
              f"count of n, so no (n, c) and no producer's risk at AQL {plan.aql:g})")
    lines = [f"{optimize_run_id}: recommendation (f = {result['objective_mm']:.4f} mm) by subset simulation "
             f"(seed {seed}, grid {step:g}°, {samples_per_level} reducers per level)", f"  {judged}",
             *(f"  {c.text()}" for c in claims), f"  {CAVEAT}", f"verdict: {verdict}"]
    return {"optimize_run_id": optimize_run_id, "seed": seed, "step_deg": step, "verdict": verdict,
            "plan": plan.as_dict(), "judged": judged,
            "claims": [c.as_dict() for c in claims], "caveat": CAVEAT, "lines": lines}
