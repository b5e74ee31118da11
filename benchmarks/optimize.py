"""Benchmark of the sound tolerance optimisation: the four bundled class 1/2 problems (2 cores).

Each problem runs as bundled (``driver = "margin"``, Pc = 1e-4, refined maxima): the margin-guided
search on a stream of the plan's n reducers, the fresh verification under the plan (β split over
the declared attempts) and its repair steps. Targets (issue 18): every ``optimize_<problem>_s`` ≤
600 s on 2 cores; ``optimize_class1_set1_objective_mm`` ≥ 0.080 and
``optimize_class1_set3_objective_mm`` ≥ 0.073 with ``..._verdict`` PASS. Per problem: f, the zones,
the plan (n, c), the stream allowance, the exact passes and the reducers they evaluated, the
attempts and the verdict. ``load_1min`` is the machine's load average when each problem ended
(the timings of a shared machine are inflated by it).

``quick``: class 1 set 1 only, at Pc = 1e-3 (plan n 35 562).
"""
from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path

from pipelines.jobs.optimize.config import load_optimize_config
from pipelines.jobs.optimize.runner import optimize

EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples"
PROBLEMS = {"class1_set1": "optimize_class1_set1.toml", "class1_set2": "optimize_class1_set2.toml",
            "class1_set3": "optimize_class1_set3.toml", "class2": "optimize_class2.toml"}


def _load() -> float:
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")


def bench_problem(name: str, sets: list[str]) -> dict:
    _, config = load_optimize_config(EXAMPLES / PROBLEMS[name], ["optimize.threads=2", *sets])
    t0 = time.perf_counter()
    result = optimize(config, lake=None)
    seconds = time.perf_counter() - t0
    rec = result.recommendation
    records = [e for e, _, _ in result.records]
    key = f"optimize_{name}"
    out = {
        f"{key}_s": seconds,
        f"{key}_driver": result.config.driver,
        f"{key}_stream_reducers": result.config.samples,
        f"{key}_exact_passes": len(records),
        f"{key}_reducers_evaluated": sum(e.n_samples_evaluated for e in records),
        f"{key}_found_feasible": result.best is not None,
        f"{key}_objective_mm": None if rec is None else rec.objective_mm,
        f"{key}_zones_mm": None if rec is None else rec.tolerances.as_dict(),
        f"{key}_verdict": None if rec is None else rec.verdict,
        f"{key}_attempts": None if rec is None else len(rec.verifications),
        f"{key}_load_1min": _load(),
    }
    if result.plan is not None:
        out |= {f"{key}_plan_n": result.plan.n, f"{key}_plan_c": result.plan.c,
                f"{key}_stream_allowance": result.stream_allowance}
    if rec is not None and rec.verifications:
        out[f"{key}_fresh_failures"] = [(v.ke.failures, v.backlash.failures) for v in rec.verifications]
    return out


def bench_optimize(quick: bool) -> dict:
    """Full: the four bundled problems as bundled. ``quick``: class 1 set 1 at Pc = 1e-3."""
    _, config = load_optimize_config(EXAMPLES / PROBLEMS["class1_set1"], ["optimize.max_failure_rate=0.01"])
    optimize(dataclasses.replace(config, verify=False), lake=None)  # JIT warm-up on a small plan
    if quick:
        return bench_problem("class1_set1", ["optimize.max_failure_rate=0.001"])
    out: dict = {}
    for name in PROBLEMS:
        out |= bench_problem(name, [])
    return out
