"""Evaluate many reducers at once: KE/backlash maxima per reducer, on the calling thread.

The kernels release the GIL; spreading calls over threads or processes is the job of
``pipelines.executor`` (``LocalExecutor`` for threads here), never of this module.
"""
from __future__ import annotations

import os

import numpy as np

from .analysis import SOLVERS
from .geometry import ReducerGeometry

SUMMARY_COLUMNS = ("max_ke_arcsec", "max_backlash_arcsec", "n_interfering_angles", "min_clearance_mm")


def default_threads() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def evaluate(geometry: ReducerGeometry, input_deg, solver: str = "exact", chunk: int = 256) -> dict[str, np.ndarray]:
    """Per-reducer summaries of ``geometry`` over ``input_deg`` (degrees).

    Returns numpy arrays of length n: ``max_ke_arcsec`` and ``max_backlash_arcsec`` (NaN when every
    angle interferes), ``n_interfering_angles``, ``min_clearance_mm`` and ``is_interfering``
    (any interfering angle). Runs on the calling thread, ``chunk`` reducers per kernel call; the
    results do not depend on ``chunk``.
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {SOLVERS}, got {solver!r}")
    from .batch_numba import evaluate_batch

    g = geometry
    n = g.n
    input_rad = np.ascontiguousarray(np.deg2rad(np.asarray(input_deg, dtype=float)))
    out = {
        "max_ke_arcsec": np.empty(n),
        "max_backlash_arcsec": np.empty(n),
        "n_interfering_angles": np.empty(n, np.int64),
        "min_clearance_mm": np.empty(n),
    }
    use_tpdpm = solver == "tpdpm"

    def run(lo: int, hi: int) -> None:
        s = slice(lo, hi)
        evaluate_batch(*g.batch_kernel_args(s), input_rad, use_tpdpm, *(out[c][s] for c in SUMMARY_COLUMNS))

    chunk = max(1, int(chunk))
    for lo in range(0, n, chunk):
        run(lo, min(lo + chunk, n))
    out["is_interfering"] = out["n_interfering_angles"] > 0
    return out
