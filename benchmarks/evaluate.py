"""Benchmarks of the batch pipeline (``cyclo bench --only evaluate``).

``bench_evaluate()`` returns
* ``evaluate_reducers_per_s``: end-to-end ``evaluate_run`` throughput (parquet in, parquet out),
  exact solver, 0..360° by 10° (37 angles), ``threads`` threads, after a JIT warm-up;
* ``evaluate_1e6_peak_rss_mb``: peak resident memory of a fresh process that samples
  ``rss_samples`` reducers into a lake and evaluates them (target ≤ 1024 MiB at 10⁶).
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_RSS_SCRIPT = """
import json, resource, sys, time
from pipelines.jobs.sample import write_samples
from pipelines.settings.config import load_config
from pipelines.jobs.evaluate import EvaluationSettings, evaluate_run
from pipelines.lake import Lake
root, n, threads = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
lake = Lake(root)
t0 = time.perf_counter()
s = write_samples(lake, load_config(assignments=[f"sampling.samples={n}", "sampling.seed=1"]), run_id="bench-samples")
t1 = time.perf_counter()
e = evaluate_run(lake, "bench-samples", EvaluationSettings("exact", 0.0, 360.0, 10.0, 150.0, 500.0),
                 threads=threads, run_id="bench-results")
t2 = time.perf_counter()
print(json.dumps({"peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
                  "sample_s": t1 - t0, "evaluate_s": t2 - t1, "n": e["n_samples"]}))
"""


def measure_peak_rss(samples: int, threads: int = 2, root: str | Path | None = None, timeout_s: float = 3600) -> dict:
    """Sample + evaluate ``samples`` reducers in a subprocess; its peak RSS (MiB) and timings."""
    repo = Path(__file__).resolve().parents[2]
    with tempfile.TemporaryDirectory(prefix="cyclo-bench-", dir=root) as tmp:
        out = subprocess.run([sys.executable, "-c", _RSS_SCRIPT, tmp, str(samples), str(threads)], cwd=repo,
                             capture_output=True, text=True, timeout=timeout_s, check=False)
        if out.returncode != 0:
            raise RuntimeError(f"peak-RSS benchmark failed:\n{out.stderr[-2000:]}")
        return json.loads(out.stdout.strip().splitlines()[-1])


def bench_evaluate(reducers: int = 20_000, rss_samples: int = 1_000_000, threads: int = 2) -> dict:
    """Throughput on ``reducers`` reducers and peak RSS on ``rss_samples`` (set 0 to skip)."""
    from pipelines.jobs.sample import write_samples
    from pipelines.settings.config import load_config
    from pipelines.jobs.evaluate import EvaluationSettings, evaluate_run
    from pipelines.lake import Lake

    settings = EvaluationSettings("exact", 0.0, 360.0, 10.0, 150.0, 500.0)
    with tempfile.TemporaryDirectory(prefix="cyclo-bench-") as tmp:
        lake = Lake(tmp)
        write_samples(lake, load_config(assignments=["sampling.samples=256", "sampling.seed=2"]), run_id="warm")
        evaluate_run(lake, "warm", settings, threads=threads, run_id="warm-e")  # JIT compile / cache load
        write_samples(lake, load_config(assignments=[f"sampling.samples={reducers}", "sampling.seed=1"]),
                      run_id="s")
        t0 = time.perf_counter()
        evaluate_run(lake, "s", settings, threads=threads, run_id="e")
        elapsed = time.perf_counter() - t0
    out = {"evaluate_reducers_per_s": reducers / elapsed, "evaluate_threads": threads,
           "evaluate_bench_reducers": reducers}
    if rss_samples:
        rss = measure_peak_rss(rss_samples, threads)
        out.update({"evaluate_1e6_peak_rss_mb": rss["peak_rss_mb"], "evaluate_rss_samples": rss["n"],
                    "evaluate_rss_sample_s": rss["sample_s"], "evaluate_rss_evaluate_s": rss["evaluate_s"]})
    return out


if __name__ == "__main__":
    args = [int(a) for a in sys.argv[1:]]
    print(json.dumps(bench_evaluate(*args), indent=1))
