"""Benchmark of the tolerance optimisation (class 1 set 1, Ns 1000, 500 evaluations, 10°, 2 cores ≤ 60 s)."""
from __future__ import annotations

import dataclasses
import tempfile
import time

from pipelines.lake import Lake
from pipelines.optimize.config import OptimizeConfig
from pipelines.optimize.runner import optimize


def bench_optimize(quick: bool) -> dict:
    """Wall time of one class-1 set-1 optimisation with its recorder (journal + lake commit).

    Full: Ns = 1000, 500 evaluations, 10° steps (37 angles), 2 threads — the thesis took 69,821 s
    on 5 MATLAB workers (Table 4-2). ``quick``: Ns = 100, 100 evaluations (for CI).
    """
    config = OptimizeConfig(seed=2016, threads=2)  # thesis defaults: class 1 set 1
    if quick:
        config = dataclasses.replace(config, samples=100, evaluations=100)
    optimize(dataclasses.replace(config, samples=4, evaluations=3), lake=None)  # compile / load the kernels
    with tempfile.TemporaryDirectory() as root:
        t0 = time.perf_counter()
        result = optimize(config, Lake(root))
        seconds = time.perf_counter() - t0
    reducers = sum(e.n_samples_evaluated for e, _, _ in result.records)
    return {
        "optimize_class1_s": seconds,
        "optimize_class1_samples": config.samples,
        "optimize_class1_evaluations": len(result.records),
        "optimize_class1_reducer_evaluations": reducers,
        "optimize_class1_us_per_reducer": 1e6 * seconds / max(reducers, 1),
        "optimize_class1_objective_mm": None if result.best is None else result.best.objective_mm,
        "optimize_class1_n_feasible": result.n_feasible,
    }
