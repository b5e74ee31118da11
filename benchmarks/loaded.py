"""Loaded-analysis benchmark (docs/loaded.md): the datasheet sweep (T = 0, ±3 %, ±50 %, ±100 % of T_r at 361
input angles) per disk, single thread, after JIT warm-up, best of ``rounds``; the issue's target is ≤ 20 ms
per disk on 2 cores.

Keys: ``loaded_sweep_<case>_ms`` (the sweep's wall time, best round), ``loaded_sweep_<case>_per_disk_ms``,
``loaded_sweep_<case>_clearances_per_solve`` (pin clearances evaluated per torque level and angle: the
solver's work, independent of the machine's load), and the kinematic 361-angle analysis of the same case
(``loaded_kinematic_<case>_ms``) for a ratio measured under the same load; the Monte Carlo's grid summary
(LM, K, p0,max ...: ``engine.loaded.loaded_summaries``, one compiled loop) of 200 class 1 set 1 reducers
at 37 angles, single thread, in CPU time (``loaded_mc_37_angles_cpu_ms_per_reducer``) and that rate scaled
to 10⁵ reducers on 2 cores (``loaded_mc_1e5_reducers_2_cores_estimate_s``; the issue's target ≤ 60 s); the
same reducers through the executor on 2 threads, the path of ``cyclo evaluate`` with ``[loaded]``
(``loaded_executor_2_threads_wall_ms_per_reducer``, ``..._cpu_ms_per_reducer``, and the wall rate scaled to
10⁵ reducers, ``loaded_executor_1e5_reducers_estimate_s``).
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from engine.casefile import load_case
from engine.loaded import loaded_spec, loaded_summaries, solve_levels, sweep_fractions

CASES = Path(__file__).resolve().parents[1] / "data" / "examples" / "loaded"
NAMES = ("nominal_loaded", "appendix1_set1_loaded", "preload_dRrp_-2um", "two_disk_output_pins_loaded")


def bench_loaded(rounds: int = 5) -> dict:
    result = {}
    grid = np.arange(0.0, 361.0)
    rad = np.deg2rad(grid)
    for name in NAMES:
        c = load_case(CASES / f"{name}.json")
        red = c.reducer()
        levels = sweep_fractions(c.loaded.test_torque_fraction) * c.loaded.rated_torque_Nm
        solve_levels(red, rad[:2], levels, c.loaded, c.design.Rp)
        c.analyze(grid[:2])
        best, best_kin = float("inf"), float("inf")
        for _ in range(rounds):
            t = time.perf_counter()
            solve_levels(red, rad, levels, c.loaded, c.design.Rp)
            best = min(best, time.perf_counter() - t)
            t = time.perf_counter()
            c.analyze(grid)
            best_kin = min(best_kin, time.perf_counter() - t)
        disks = int(red.disks.Rg.shape[0])
        result[f"loaded_sweep_{name}_ms"] = best * 1e3
        result[f"loaded_sweep_{name}_per_disk_ms"] = best * 1e3 / disks
        result[f"loaded_sweep_{name}_clearances_per_solve"] = solve_levels.last_clearances / (grid.size * (levels.size - 1))
        result[f"loaded_kinematic_{name}_ms"] = best_kin * 1e3
    result.update(bench_loaded_mc())
    return result


def bench_loaded_mc(reducers: int = 200) -> dict:
    from engine.records import single_disk_batch
    from pipelines.settings.config import load_config
    from pipelines.model.sampling import sample_geometry

    cfg = load_config(Path(__file__).resolve().parents[1] / "data" / "examples" / "thesis-class1-set1.toml")
    design = cfg.design.engine()
    g = sample_geometry(design, cfg.modification.engine(), cfg.tolerances.engine(), 2016, 0, reducers)
    batch = single_disk_batch(g)
    spec = loaded_spec({"rated_torque_Nm": 50, "face_width_mm": 10})
    deg = np.arange(0.0, 361.0, 10.0)
    loaded_summaries(batch, deg, spec, design.Rp, 0, 1)
    t = time.process_time()
    loaded_summaries(batch, deg, spec, design.Rp)
    per = (time.process_time() - t) / reducers
    out = {"loaded_mc_37_angles_cpu_ms_per_reducer": per * 1e3,
           "loaded_mc_1e5_reducers_2_cores_estimate_s": per * 1e5 / 2}
    # the lake path: the same reducers through the executor (`cyclo evaluate` with [loaded]: the
    # executor's loaded task on 2 threads), wall and process CPU (both threads) per reducer
    from pipelines.executor import LocalExecutor

    with LocalExecutor(2) as ex:
        ex.loaded(g[:2], deg, spec, design.Rp)
        t, c = time.perf_counter(), time.process_time()
        ex.loaded(g, deg, spec, design.Rp)
        wall, cpu = (time.perf_counter() - t) / reducers, (time.process_time() - c) / reducers
    out["loaded_executor_2_threads_wall_ms_per_reducer"] = wall * 1e3
    out["loaded_executor_2_threads_cpu_ms_per_reducer"] = cpu * 1e3
    out["loaded_executor_1e5_reducers_estimate_s"] = wall * 1e5
    return out
