"""Benchmark (``cyclo bench --only dask``): local threads vs a 2-worker Dask LocalCluster.

Same run, same samples (thesis design, class-1 set-1 tolerances, seed 1), exact solver, 0..360°
by 10° (37 angles), after a warm-up on both; best of ``repeat`` timings each, interleaved.
``local`` is ``--executor local`` with ``workers`` threads; ``dask`` is ``workers`` worker processes
of one thread each. Also checks that both give bit-identical results.
"""
from __future__ import annotations

import json
import sys
import time

import numpy as np


def bench_dask(quick: bool = False, workers: int = 2, repeat: int = 2) -> dict:
    """``dask_evaluate_reducers_per_s`` and ``local_evaluate_reducers_per_s`` on the same samples."""
    from engine.geometry import Design, Modification

    from pipelines.model.sampling import Tolerances, sample_geometry
    from pipelines.executor import DaskExecutor
    from pipelines.executor import LocalExecutor

    reducers = 3_000 if quick else 30_000
    grid = np.arange(0.0, 361.0, 10.0)
    g = sample_geometry(Design(10, 30.0, 3.0, 1.1), Modification(0.02, 0.03),
                        Tolerances(0.0025, 0.0015, 0.0015, 0.0122, 0.0167, 0.0043), seed=1, count=reducers)
    t0 = time.perf_counter()
    dask_ex = DaskExecutor.connect(None, workers=workers, timeout_s=120)  # LocalCluster, kernels warmed
    connect_s = time.perf_counter() - t0
    best = {"local": np.inf, "dask": np.inf}
    results = {}
    with LocalExecutor(threads=workers) as local_ex, dask_ex:
        local_ex.evaluate(g[:64], grid)  # JIT cache load in this process
        dask_ex.evaluate(g[:64], grid)
        for _ in range(repeat):
            for name, ex in (("local", local_ex), ("dask", dask_ex)):
                t = time.perf_counter()
                results[name] = ex.evaluate(g, grid, "exact")
                best[name] = min(best[name], time.perf_counter() - t)
        partitions = -(-reducers // dask_ex._rows_for(reducers))
    same = all(np.array_equal(results["local"][k], results["dask"][k], equal_nan=True) for k in results["local"])
    return {
        "dask_evaluate_reducers_per_s": reducers / best["dask"],
        "local_evaluate_reducers_per_s": reducers / best["local"],
        "dask_workers": workers,
        "dask_bench_reducers": reducers,
        "dask_partitions": partitions,
        "dask_connect_s": connect_s,
        "dask_matches_local": bool(same),
    }


if __name__ == "__main__":
    print(json.dumps(bench_dask(quick="--quick" in sys.argv), indent=1))
