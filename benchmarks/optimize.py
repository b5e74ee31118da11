"""Benchmark of the sound tolerance optimisation (class 1 set 1 at Pc = 1e-4, 2 cores).

Targets (issue: trustworthy recommendations): ``optimize_class1_sound_s`` ≤ 600 s (DIRECT with the
Clopper–Pearson constraint over N = 29 956 CRN reducers, refined maxima, fresh verification and
repair), ``verify_30k_s`` ≤ 60 s (one fresh verification of 29 956 reducers), and the saving
factor of each device, measured in the same run:

- ``saving_sequential_x``: reducers a full pass at every point would evaluate / reducers evaluated;
- ``saving_screening_x``: time of fully refined maxima / time of maxima screened by proven bounds,
  on the same 2000 reducers of the recommendation (``screened_decided_share``: reducers decided by
  bounds alone there).
"""
from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

from pipelines.executor import LocalExecutor
from pipelines.lake import Lake
from pipelines.optimize.config import load_optimize_config
from pipelines.optimize.fresh import fresh_verification
from pipelines.optimize.problem import maxima_method
from pipelines.optimize.runner import optimize
from pipelines.reliability.screened import mode_flags
from pipelines.sampling import sample_geometry

CONFIG = Path(__file__).resolve().parents[1] / "data" / "examples" / "optimize_class1_set1.toml"
SCREEN_SAMPLE = 2000


def bench_optimize(quick: bool) -> dict:
    """Full: the example config (Pc 1e-4, 500 evaluations). ``quick``: Pc 1e-3 (N 2995), 100 evaluations."""
    sets = ["optimize.threads=2"] + (["optimize.max_failure_rate=0.001", "optimize.evaluations=100"] if quick else [])
    _, config = load_optimize_config(CONFIG, sets)
    optimize(dataclasses.replace(config, samples=config.samples, evaluations=2, verify=False), lake=None)  # JIT
    with tempfile.TemporaryDirectory() as root:
        t0 = time.perf_counter()
        result = optimize(config, Lake(root))
        seconds = time.perf_counter() - t0
    records = [e for e, _, _ in result.records]
    seen = sum(e.n_samples_evaluated for e in records)
    rec = result.recommendation
    out = {
        "optimize_class1_sound_s": seconds,
        "optimize_class1_samples": config.samples,
        "optimize_class1_evaluations": len(records),
        "optimize_class1_n_feasible": result.n_feasible,
        "optimize_class1_reducers_evaluated": seen,
        "optimize_class1_reducers_refined": sum(e.n_refined for e in records),
        "optimize_class1_objective_mm": None if rec is None else rec.objective_mm,
        "optimize_class1_repair_steps": None if rec is None else rec.steps,
        "optimize_class1_verdict": None if rec is None else rec.verdict,
        "saving_sequential_x": config.samples * len(records) / max(seen, 1),
    }
    if rec is None:
        return out
    how = maxima_method(config)
    g = sample_geometry(config.design, rec.modification, rec.tolerances, config.seed, count=SCREEN_SAMPLE)
    with LocalExecutor(2) as ex:
        t0 = time.perf_counter()
        screened = mode_flags(ex, g, how, config.ke_limit_arcsec, config.backlash_limit_arcsec)
        t_screened = time.perf_counter() - t0
        t0 = time.perf_counter()
        ex.maxima(g, how.start_deg, how.stop_deg)
        t_full = time.perf_counter() - t0
        t0 = time.perf_counter()
        v = fresh_verification(config, rec.tolerances, rec.modification, attempt=999, executor=ex)
        t_verify = time.perf_counter() - t0
    out |= {
        "saving_screening_x": t_full / t_screened,
        "screened_decided_share": 1 - screened.n_refined / g.n,
        "verify_30k_s": t_verify,
        "verify_30k_samples": v.n,
        "verify_30k_verdict": v.verdict,
    }
    return out
