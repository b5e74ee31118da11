"""Benchmark of one fresh verification by the default acceptance-sampling plan (Pc = 1e-4, 2 cores).

Target (issue 18): ``verify_plan_s`` ≤ 120 s — the default plan of one attempt (n = 355 674, c = 23:
LTPD 1e-4, AQL 5e-5, α 10 %, β 5 % split over the default 3 attempts; 254 989, c = 17 with one) on the
class 1 set 1 recommendation of the README (f = 0.0700 mm), refined maxima screened by proven bounds
(the staged 15° → 10° screen of ``pipelines.jobs.reliability.screened``), curtailed at c + 1 failures (here
it runs to the end unless it fails).
``--quick``: Pc = 1e-3 (n = 25 495).

``screen_ms_per_reducer``: the CPU cost of the first stage of every exact decision alone — the bounded
15° screen (``engine.maxima.maxima(refine=False)`` with the limits) of 4 096 stream reducers at class 1
set 1's 1e-4 recommendation (f = 0.0810 mm), one thread, after a JIT warm-up (``--quick``: 1 024);
``screen_ms_per_angle`` the same per grid angle (25 angles).
"""
from __future__ import annotations

import dataclasses
import resource
import time
from pathlib import Path

import numpy as np

from engine.geometry import Modification
from engine.maxima import maxima
from pipelines.executor import LocalExecutor
from pipelines.jobs.optimize.config import load_optimize_config
from pipelines.jobs.optimize.fresh import fresh_verification
from pipelines.model.sampling import Tolerances

CONFIG = Path(__file__).resolve().parents[1] / "data" / "examples" / "optimize_class1_set1.toml"
#: the README's class 1 set 1 recommendation, mm
RECOMMENDATION = Tolerances(A_Rrp=0.001, A_Rp=0.001, Re=0.002, D_A=0.013, Fp=0.011, A_A=0.003)
#: class 1 set 1's recommendation at Pc = 1e-4 by the margin driver (docs/recommendations_measured.md §8), mm
RECOMMENDATION_1E4 = Tolerances(A_Rrp=0.002, A_Rp=0.001, Re=0.001, D_A=0.012, Fp=0.010, A_A=0.005)
SCREEN_STEP_DEG = 15.0


def bench_screen(reducers: int = 4096) -> dict:
    """CPU ms per reducer (and per grid angle) of the bounded 15° screen, one thread (module docstring)."""
    from pipelines.model.sampling import sample_geometry

    _, config = load_optimize_config(CONFIG, [])
    g = sample_geometry(config.design, Modification(0.02, 0.03), RECOMMENDATION_1E4, config.seed, count=reducers)
    limits = dict(grid_step_deg=SCREEN_STEP_DEG, ke_limit_arcsec=config.ke_limit_arcsec,
                  backlash_limit_arcsec=config.backlash_limit_arcsec, refine=False)
    maxima(g[:8], 0.0, 360.0, **limits)  # JIT warm-up
    t = time.process_time()
    r = maxima(g, 0.0, 360.0, **limits)
    cpu = time.process_time() - t
    angles = int(round(360.0 / SCREEN_STEP_DEG)) + 1
    return {"screen_ms_per_reducer": cpu / g.n * 1e3, "screen_ms_per_angle": cpu / g.n / angles * 1e3,
            "screen_reducers": g.n, "screen_undecided": int(np.sum(np.asarray(r["passes_limits"]) < 0))}


def bench_verify(quick: bool = False, threads: int = 2) -> dict:
    screen = bench_screen(1024 if quick else 4096)
    sets = [f"optimize.threads={threads}"] + (["optimize.max_failure_rate=0.001"] if quick else [])
    _, config = load_optimize_config(CONFIG, sets)
    plan = config.verification_plan()
    mod = Modification(0.02, 0.03)
    with LocalExecutor(threads) as ex:
        small = dataclasses.replace(config, verify_max_failure_rate=0.1)
        fresh_verification(small, RECOMMENDATION, mod, attempt=998, executor=ex)  # JIT warm-up
        cpu0, t0 = _cpu_s(), time.perf_counter()
        v = fresh_verification(config, RECOMMENDATION, mod, attempt=999, executor=ex)
        seconds, cpu = time.perf_counter() - t0, _cpu_s() - cpu0
    return {"verify_plan_s": seconds, "verify_plan_n": plan.n, "verify_plan_c": plan.c,
            "verify_plan_judged": v.n, "verify_plan_ke_failures": v.ke.failures,
            "verify_plan_backlash_failures": v.backlash.failures, "verify_plan_verdict": v.verdict,
            "verify_plan_reducers_per_s": v.n / seconds, "verify_plan_cpu_s": cpu,
            # on a shared machine wall time is inflated; CPU seconds / threads is what 2 free cores take
            "verify_plan_cpu_per_thread_s": cpu / threads, **screen}


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime
