"""Verification of an optimum with fresh draws (thesis §4.5.2, Tables 4-10–4-13, 4-16).

The optimum's tolerance zones and modification are re-sampled with a seed of a *different*
stream than the optimisation's (so the verification is not judged on the draws it was tuned on),
more samples (2000) and a finer grid (1°), through the ordinary pipeline: a ``sample`` run, an
``evaluate`` run, and the ``verification`` and ``reliability`` queries over its results. A small
``verify`` run (table ``optimize_verifications``) links the optimize run to them.
"""
from __future__ import annotations

import time

import numpy as np
import pyarrow as pa

from engine.errors import ERRORS

from ..config import load_config
from ..evaluate import EvaluationSettings, evaluate_run
from ..failure import allowed_failures
from ..lake import Lake
from ..lake.schema import file_schema
from ..queries import run_query
from ..sample import write_samples
from .runner import load_run

#: SeedSequence spawn key of the verification stream (ASCII "verify")
VERIFY_STREAM = 0x766572696679



def verification_seed(optimize_seed: int) -> int:
    """A seed for fresh draws, of another stream than ``optimize_seed`` (deterministic)."""
    state = np.random.SeedSequence([int(optimize_seed), VERIFY_STREAM]).generate_state(1, np.uint32)
    return int(state[0])


def verify(lake: Lake, optimize_run_id: str, *, samples: int = 2000, step_deg: float = 1.0,
           seed: int | None = None, threads: int | None = None, progress: bool = False, executor=None) -> dict:
    """Re-sample the optimum of ``optimize_run_id``; returns the Table 4-10 summary (and run ids)."""
    t0 = time.perf_counter()
    config, _, result = load_run(lake, optimize_run_id)
    if result["best_evaluation_index"] is None:
        raise ValueError(f"run {optimize_run_id}: found no feasible point, there is no optimum to verify")
    seed = verification_seed(config.seed) if seed is None else int(seed)
    d, inp = config.design, config.input
    overrides = {
        "design.nc": d.nc, "design.Rp": d.Rp, "design.Rrp": d.Rrp, "design.e": d.e,
        "modification.dRp": result["dRp_mm"], "modification.dRrp": result["dRrp_mm"],
        **{f"tolerances.{k}": result[f"tz_{k}_mm"] for k in ERRORS.zone_names},
        "limits.ke_arcsec": config.ke_limit_arcsec, "limits.backlash_arcsec": config.backlash_limit_arcsec,
        "sampling.samples": samples, "sampling.seed": seed, "sampling.start_deg": inp.start_deg,
        "sampling.stop_deg": inp.stop_deg, "sampling.step_deg": step_deg, "sampling.solver": config.solver,
    }
    cfg = load_config(None, overrides)
    sampled = write_samples(lake, cfg, progress=progress, executor=executor)
    evaluated = evaluate_run(lake, sampled["run_id"], EvaluationSettings.from_config(cfg), threads=threads,
                             progress=progress, executor=executor)
    table = run_query(lake, "verification", {"run_id": evaluated["run_id"]}).to_dicts()[0]
    reliability = run_query(lake, "reliability", {"run_id": evaluated["run_id"]}).to_dicts()[0]
    wall = time.perf_counter() - t0
    row = {"optimize_run_id": optimize_run_id, "sample_run_id": sampled["run_id"],
           "results_run_id": evaluated["run_id"], "seed": seed, "optimize_seed": config.seed, "samples": samples,
           "step_deg": step_deg, "objective_mm": result["objective_mm"], "n_ke_failures": table["n_ke_failures"],
           "n_backlash_failures": table["n_backlash_failures"], "n_interfering": table["n_interfering"],
           "wall_seconds": wall}
    params = {"optimize_run_id": optimize_run_id, "samples": samples, "step_deg": step_deg, "seed": seed}
    with lake.run("verify", params, seed=seed) as run:
        run.write("optimize_verifications", pa.Table.from_pylist([row], schema=file_schema("optimize_verifications")))
    # the optimisation's criterion N_f/Ns <= Pc (Eq. 4.1-4.2) applied to the fresh samples
    allowed = allowed_failures(config.max_failure_rate, samples)
    target = {"max_failure_rate": config.max_failure_rate, "allowed_failures": allowed,
              "ke_met": row["n_ke_failures"] <= allowed, "backlash_met": row["n_backlash_failures"] <= allowed}
    return {"run_id": run.run_id, **row, "table_4_10": table, "reliability": reliability, "target": target,
            "optimisation": {"samples": config.samples, "step_deg": config.input.step_deg,
                             "n_ke_failures": result["n_ke_failures"],
                             "n_backlash_failures": result["n_backlash_failures"]}}
