"""Kernel benchmark: exact and TPDPM per analysis, against the classic fsolve TCA.

The classic TCA is the test oracle ``tests/fsolve_tca.py`` (thesis §2.4, Eq. 2.23–2.24, written
plainly with scipy.optimize.fsolve); here it is timed and compared with the kernels' answers.
"""
from __future__ import annotations

import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from engine.analysis import RAD_TO_ARCSEC, analyze, input_grid_deg
from engine.casefile import load_case

from . import test_oracle

EXAMPLE_CASE = Path(__file__).resolve().parents[1] / "data" / "examples" / "cases" / "appendix1_set1.json"


def _median_ms(fn, repeat: int) -> float:
    fn()  # JIT warm-up / cache load
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times) * 1e3


def _cpu_ms(fn, repeat: int) -> float:
    """Mean CPU ms of ``fn`` on this process (after a warm-up)."""
    fn()
    t = time.process_time()
    for _ in range(repeat):
        fn()
    return (time.process_time() - t) / repeat * 1e3


def _process_start_seconds(case: Path) -> dict:
    """Wall time of two fresh `cyclo analyze` processes, one after the other (both load the JIT cache
    written by the warm-up above): start-up, imports, cache load and one 361-angle analysis."""
    cmd = [sys.executable, "-m", "pipelines.cli", "analyze", "--case", str(case), "--json"]
    out = {}
    for key in ("analyze_process_run1_s", "analyze_process_run2_s"):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, env={**os.environ, "NUMBA_NUM_THREADS": "1"})
        out[key] = time.perf_counter() - t
    return out


def _analyze_dir_per_case_ms(case: Path, cases: int = 200) -> float:
    """CPU ms per case of ``cyclo analyze --case DIR --json --maxima grid`` (issue 19, item 7): a directory
    of ``cases`` copies of ``case`` less a directory of one, both in fresh processes (start-up cancels)."""
    def run(folder: Path) -> float:  # CPU seconds of the process (wall time is load-sensitive here)
        cmd = [sys.executable, "-m", "pipelines.cli", "analyze", "--case", str(folder), "--json", "--maxima", "grid"]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env={**os.environ, "NUMBA_NUM_THREADS": "1"})
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)

    with tempfile.TemporaryDirectory(prefix="cyclo-bench-cases-") as tmp:
        one, many = Path(tmp, "one"), Path(tmp, "many")
        one.mkdir(), many.mkdir()
        shutil.copy(case, one / "c0.json")
        for i in range(cases + 1):
            shutil.copy(case, many / f"c{i}.json")
        run(one)  # the JIT cache is warm before either is timed
        return (min(run(many) for _ in range(2)) - min(run(one) for _ in range(2))) / cases * 1e3


def bench_kernels(case_path: Path = EXAMPLE_CASE, repeat: int = 30) -> dict:
    """Median ms per analysis (single thread, after warm-up) and the speed-ups over fsolve TCA."""
    g = load_case(case_path).geometry
    grid_1 = input_grid_deg(0.0, 360.0, 1.0)
    grid_10 = input_grid_deg(0.0, 360.0, 10.0)
    result = {
        "case": case_path.stem,
        "exact_360_ms": _median_ms(lambda: analyze(g, grid_1, "exact"), repeat),
        "exact_36_ms": _median_ms(lambda: analyze(g, grid_10, "exact"), repeat),
        "tpdpm_360_ms": _median_ms(lambda: analyze(g, grid_1, "tpdpm"), max(3, repeat // 5)),
        "tpdpm_36_ms": _median_ms(lambda: analyze(g, grid_10, "tpdpm"), repeat),
    }
    t = time.perf_counter()
    lag, lead = test_oracle("fsolve_tca").fsolve_tca(g, grid_1)
    result["fsolve_tca_360_ms"] = (time.perf_counter() - t) * 1e3
    exact = analyze(g, grid_1, "exact")
    result["fsolve_vs_exact_max_diff_arcsec"] = float(max(
        np.max(np.abs(lag * RAD_TO_ARCSEC - exact.lag_arcsec)), np.max(np.abs(lead * RAD_TO_ARCSEC - exact.lead_arcsec))
    ))
    result["speedup_exact_vs_fsolve"] = result["fsolve_tca_360_ms"] / result["exact_360_ms"]
    result["speedup_tpdpm_vs_fsolve"] = result["fsolve_tca_360_ms"] / result["tpdpm_360_ms"]
    result.update(_process_start_seconds(case_path))
    # a directory of cases is kernel-bound when its CPU time per case is close to one analysis (<= 1.5x)
    kernel_cpu_ms = _cpu_ms(lambda: analyze(g, grid_1, "exact"), repeat)
    result["analyze_dir_per_case_cpu_ms"] = _analyze_dir_per_case_ms(case_path)
    result["analyze_dir_per_case_vs_kernel"] = result["analyze_dir_per_case_cpu_ms"] / kernel_cpu_ms
    return result


if __name__ == "__main__":
    print(json.dumps(bench_kernels(), indent=1))
