"""Benchmark of one fresh verification by the default acceptance-sampling plan (Pc = 1e-4, 2 cores).

Target (issue 18): ``verify_plan_s`` ≤ 120 s — the default plan of one attempt (n = 355 674, c = 23:
LTPD 1e-4, AQL 5e-5, α 10 %, β 5 % split over the default 3 attempts; 254 989, c = 17 with one) on the
class 1 set 1 recommendation of the README (f = 0.0700 mm), refined maxima screened by proven bounds
(the staged 15° → 10° screen of ``pipelines.jobs.reliability.screened``), curtailed at c + 1 failures (here
it runs to the end unless it fails).
``--quick``: Pc = 1e-3 (n = 25 495).
"""
from __future__ import annotations

import dataclasses
import resource
import time
from pathlib import Path

from engine.geometry import Modification
from pipelines.executor import LocalExecutor
from pipelines.jobs.optimize.config import load_optimize_config
from pipelines.jobs.optimize.fresh import fresh_verification
from pipelines.model.sampling import Tolerances

CONFIG = Path(__file__).resolve().parents[1] / "data" / "examples" / "optimize_class1_set1.toml"
#: the README's class 1 set 1 recommendation, mm
RECOMMENDATION = Tolerances(A_Rrp=0.001, A_Rp=0.001, Re=0.002, D_A=0.013, Fp=0.011, A_A=0.003)


def bench_verify(quick: bool = False, threads: int = 2) -> dict:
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
            "verify_plan_cpu_per_thread_s": cpu / threads}


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime
