"""``cyclo bench``: the speed and memory targets, measured (never asserted in unit tests)."""
from __future__ import annotations

import importlib
import json
import os
import time
from typing import Annotated, Optional

import typer

from .common import fail

#: name -> (module:function, keyword arguments for the full run, for the --quick run)
BENCHMARKS = {
    "kernels": ("benchmarks.kernels:bench_kernels", {}, {}),
    "analyze_dir": ("benchmarks.analyze_dir:bench_analyze_dir", {"cases": 500}, {"cases": 100, "rounds": 1}),
    "assembly": ("benchmarks.assembly:bench_assembly", {}, {}),
    "assembly_batch": ("benchmarks.assembly:bench_assembly_batch", {}, {"count": 40}),
    "evaluate": ("benchmarks.evaluate:bench_evaluate",
                 {"reducers": 20_000, "rss_samples": 1_000_000, "threads": 2},
                 {"reducers": 5_000, "rss_samples": 100_000, "threads": 2}),
    "optimize": ("benchmarks.optimize:bench_optimize", {"quick": False}, {"quick": True}),
    "verify": ("benchmarks.verify:bench_verify", {"quick": False}, {"quick": True}),
    "dask": ("benchmarks.dask_bench:bench_dask", {"quick": False}, {"quick": True}),
    "measured": ("benchmarks.measured:bench_measured", {}, {"repeat": 5}),
    "loaded": ("benchmarks.loaded:bench_loaded", {}, {"rounds": 2}),
    "lake": ("benchmarks.lake:bench_lake", {"runs": 10_000, "rows": 1_000}, {"runs": 1_000, "rows": 1_000}),
}


def _load(spec: str):
    module, _, name = spec.partition(":")
    return getattr(importlib.import_module(module), name)


def bench_command(
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object with every figure, nothing else.")] = False,
    quick: Annotated[bool, typer.Option(help="Scaled-down variants of the long benchmarks (CI); kernels are never scaled.")] = False,
    only: Annotated[Optional[list[str]], typer.Option(help=f"Run only these benchmarks (repeatable): {', '.join(BENCHMARKS)}.")] = None,
) -> None:
    """Benchmark kernels (exact, TPDPM, classic fsolve TCA), batch evaluation, optimisation, Dask.

    Kernel figures are medians per analysis of the thesis design with reference error set 1
    (appendix 1, set 1), single thread, after JIT warm-up. Evaluation: reducers/s at 10° steps on
    2 threads and the peak RSS of 10^6 samples (about 3 minutes; --quick: 10^5). The full run takes
    several minutes on 2 cores; ratios are only comparable within one run.

    Exit codes: 0 done, 2 bad option.
    """
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    names = only or list(BENCHMARKS)
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:

        fail(f"--only: unknown benchmark {unknown[0]!r} (known: {', '.join(BENCHMARKS)})")
    figures: dict = {"quick": quick}
    for name in names:
        spec, full_kwargs, quick_kwargs = BENCHMARKS[name]
        t = time.perf_counter()
        try:
            fn = _load(spec)
        except (ImportError, AttributeError) as exc:
            figures[f"{name}_error"] = f"not available: {exc}"
            continue
        result = fn(**(quick_kwargs if quick else full_kwargs))
        figures.update(result)
        figures[f"{name}_bench_s"] = time.perf_counter() - t
        if not as_json:
            typer.echo(f"[{name}]", err=True)
            for key, value in result.items():
                typer.echo(f"  {key:34s} {value:.4g}" if isinstance(value, float) else f"  {key:34s} {value}", err=True)
    if as_json:
        typer.echo(json.dumps(figures))
