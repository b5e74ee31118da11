"""``verify``: a fresh verification of an optimize run's recommendation, recorded in the lake.

The recommendation is the run's ``optimize_results`` row (after repair and rounding; an assembly's zones
in ``recommended_zones``, in the run's zone order); each call draws a new stream (attempt
``CLI_ATTEMPTS`` + the verifications already recorded for the run, with the run id in the seed's
entropy: ``verification_seed(seed, attempt, key=recommendation_key(...))``), see :mod:`pipelines.jobs.optimize.fresh`,
and is judged by the run's verification plan. One ``verify`` run holds the ``optimize_verifications``
row. Every verification of an optimisation is a row of that table: the optimize run's own attempts
(its repair steps, rows of the optimize run itself, :func:`verification_table`) and every later
``cyclo verify`` (rows of ``verify`` runs); ``query optimize_summary`` lists them all.
"""
from __future__ import annotations

import pyarrow as pa

from engine.errors import ERRORS
from engine.geometry import Modification

from ...lake import Lake
from ...lake.find import runs_with
from ...lake.schema import file_schema
from .config import OptimizeConfig
from .fresh import (VERIFY_STREAM, Verification, fresh_verification, recommendation_key, verification_method,
                    verification_seed)
from .recorder import verification_row, verification_table
from .runner import load_run

__all__ = ["VERIFY_STREAM", "CLI_ATTEMPTS", "verification_seed", "verify", "verification_row",
           "verification_table", "recorded_verifications"]

#: attempt numbers of `cyclo verify` start here (the optimisation's repair steps use 0, 1, ...)
CLI_ATTEMPTS = 1000


def recorded_verifications(lake: Lake, optimize_run_id: str) -> list[dict]:
    """Every recorded verification of ``optimize_run_id`` (its own attempts, then ``cyclo verify`` runs), by attempt."""
    from ...lake.queries import run_query

    rows = run_query(lake, "optimize_verifications", {"run_id": optimize_run_id}).to_dicts()
    return rows


def verify(lake: Lake, optimize_run_id: str, *, samples: int | None = None, maxima: str | None = None,
           step_deg: float | None = None, seed: int | None = None, threads: int | None = None,
           progress: bool = False, executor=None) -> dict:
    """Verify the recommendation recorded in ``optimize_run_id``'s result row on a new fresh stream."""
    config, _, result = load_run(lake, optimize_run_id)
    if result.get(f"tz_{ERRORS.zone_names[0]}_mm") is None:
        raise ValueError(f"run {optimize_run_id}: found no feasible point, there is no recommendation to verify")
    tol = config.reducer.recommended(result)
    mod = Modification(result["dRp_mm"], result["dRrp_mm"])
    plan = config.verification_plan(samples=samples)  # ValueError "samples: ..." below the plan's n
    attempt = CLI_ATTEMPTS + len(runs_with(lake, "verify", optimize_run_id=optimize_run_id))
    how = verification_method(config, maxima, step_deg)
    if threads is not None:
        config = OptimizeConfig(**{**config.__dict__, "threads": int(threads)})
    if seed is None:  # the recommendation joins the entropy: another one's k-th re-run draws another stream
        seed = verification_seed(config.seed, attempt, key=recommendation_key(config.design, mod, tol.as_dict()))
    else:
        _refuse_a_verification_made_before(lake, optimize_run_id, int(seed), plan.n, how.label)
    v = fresh_verification(config, tol, mod, attempt=attempt, how=how, seed=seed, executor=executor, plan=plan)
    row = verification_row(config, optimize_run_id, v, how.step_deg)
    params = {"optimize_run_id": optimize_run_id, "samples": plan.n, "maxima_method": v.method, "seed": v.seed,
              "attempt": attempt, "plan": {"n": plan.n, "c": plan.c, "aql": plan.aql, "ltpd": plan.ltpd,
                                           "producer_risk": plan.producer_risk,
                                           "consumer_risk": plan.consumer_risk}}
    schema = file_schema("optimize_verifications")
    with lake.run("verify", params, seed=v.seed) as run:
        run.write("optimize_verifications", pa.Table.from_pylist([{f.name: row.get(f.name) for f in schema}],
                                                                 schema=schema))
    history = recorded_verifications(lake, optimize_run_id)
    from ..reliability.drawing import drawing_callouts

    drawing = [d.as_dict() for d in drawing_callouts(tol.as_dict(), config.design, config.registry, config.assembly)]
    return {"run_id": run.run_id, **row, "verification": v.as_dict(), "plan": plan.as_dict(),
            "claims": [v.mode_text(v.ke), v.mode_text(v.backlash)], "drawing": drawing,
            "history": history, "pooled": pooled(history),
            "optimisation": {"samples": config.samples, "maxima_method": result.get("maxima_method"),
                             "repair_steps": result.get("repair_steps"),
                             "verify_verdict": result.get("verify_verdict")}}


def _refuse_a_verification_made_before(lake: Lake, optimize_run_id: str, seed: int, n: int, method: str) -> None:
    """An explicit ``--seed`` with the same n and maxima method as a recorded verification of the run is
    that verification again: no new evidence, and recording it twice would count its reducers twice in
    the pool. (Another method on the same stream, e.g. grid against refined, is a comparison: allowed.)"""
    earlier = runs_with(lake, "verify", optimize_run_id=optimize_run_id, seed=seed, samples=n, maxima_method=method)
    if earlier:
        raise ValueError(
            f"--seed {seed}: run {optimize_run_id} was already verified on that stream ({n} reducers, {method} "
            f"maxima) by {earlier[0]}; nothing recomputed or recorded. Omit --seed for a fresh stream")


def pooled(history: list[dict]) -> dict:
    """Failures per mode summed over every recorded fresh stream (information, not a verdict)."""
    n = sum(int(r["samples"]) for r in history)
    return {"verifications": len(history), "samples": n,
            "ke_failures": sum(int(r["ke_failures"]) for r in history),
            "backlash_failures": sum(int(r["backlash_failures"]) for r in history),
            "passes": sum(1 for r in history if r["verdict"] == "PASS")}
