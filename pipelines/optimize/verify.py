"""``verify``: a fresh verification of an optimize run's recommendation, recorded in the lake.

The recommendation is the run's ``optimize_results`` row (after repair and rounding; an assembly's zones
in ``recommended_zones``, in the run's zone order); each call
draws a new stream (attempt ``CLI_ATTEMPTS`` + the verifications already recorded for the run),
see :mod:`pipelines.optimize.fresh`. One ``verify`` run holds the ``optimize_verifications`` row.
"""
from __future__ import annotations

import pyarrow as pa

from engine.errors import ERRORS
from engine.geometry import Modification

from ..lake import Lake
from ..lake.find import runs_with
from ..lake.schema import file_schema
from ..sampling import Tolerances
from .config import OptimizeConfig
from .fresh import VERIFY_STREAM, fresh_verification, verification_method, verification_seed
from .runner import load_run

__all__ = ["VERIFY_STREAM", "CLI_ATTEMPTS", "verification_seed", "verify"]

#: attempt numbers of `cyclo verify` start here (the optimisation's repair steps use 0, 1, ...)
CLI_ATTEMPTS = 1000


def verify(lake: Lake, optimize_run_id: str, *, samples: int | None = None, maxima: str | None = None,
           step_deg: float | None = None, seed: int | None = None, threads: int | None = None,
           progress: bool = False, executor=None) -> dict:
    """Verify the recommendation recorded in ``optimize_run_id``'s result row on a new fresh stream."""
    config, _, result = load_run(lake, optimize_run_id)
    if result.get(f"tz_{ERRORS.zone_names[0]}_mm") is None:
        raise ValueError(f"run {optimize_run_id}: found no feasible point, there is no recommendation to verify")
    if config.assembly is None:
        tol = Tolerances(**{k: result[f"tz_{k}_mm"] for k in ERRORS.zone_names})
    else:
        tol = config.assembly.tolerances(*result["recommended_zones"])
    mod = Modification(result["dRp_mm"], result["dRrp_mm"])
    attempt = CLI_ATTEMPTS + len(runs_with(lake, "verify", optimize_run_id=optimize_run_id))
    how = verification_method(config, maxima, step_deg)
    if threads is not None:
        config = OptimizeConfig(**{**config.__dict__, "threads": int(threads)})
    v = fresh_verification(config, tol, mod, attempt=attempt, samples=samples, how=how, seed=seed,
                           executor=executor)
    row = {"optimize_run_id": optimize_run_id, "sample_run_id": None, "results_run_id": None, "seed": v.seed,
           "optimize_seed": config.seed, "samples": v.n, "step_deg": how.step_deg,
           "objective_mm": result["objective_mm"], "n_ke_failures": v.ke.failures,
           "n_backlash_failures": v.backlash.failures, "n_interfering": v.n_interfering, "wall_seconds": v.seconds,
           "maxima_method": v.method, "attempt": attempt, "max_failure_rate": config.max_failure_rate,
           "confidence": config.confidence, "ke_failure_lower": v.ke.lower, "ke_failure_bound": v.ke.upper,
           "backlash_failure_lower": v.backlash.lower, "backlash_failure_bound": v.backlash.upper,
           "verdict": v.verdict}
    params = {"optimize_run_id": optimize_run_id, "samples": v.n, "maxima_method": v.method, "seed": v.seed,
              "attempt": attempt}
    with lake.run("verify", params, seed=v.seed) as run:
        run.write("optimize_verifications", pa.Table.from_pylist([row], schema=file_schema("optimize_verifications")))
    return {"run_id": run.run_id, **row, "verification": v.as_dict(),
            "claims": [v.ke.text(), v.backlash.text()],
            "optimisation": {"samples": config.samples, "maxima_method": result.get("maxima_method"),
                             "repair_steps": result.get("repair_steps"),
                             "verify_verdict": result.get("verify_verdict")}}
