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
#: columns of the batch kernel's summary row (engine.assembly_numba.N_SUMMARY)
N_SUMMARY = 7


def default_threads() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def evaluate(geometry: ReducerGeometry, input_deg, solver: str = "exact", chunk: int = 256,
             profiles=None) -> dict[str, np.ndarray]:
    """Per-reducer summaries of ``geometry`` over ``input_deg`` (degrees).

    ``profiles``: per reducer its disk's measured profile (``engine.measured_profile.MeasuredProfile``)
    or None (its parametric profile); absent, every disk is parametric. A traced disk is a profile
    record of the same kernels (engine/records.py): one call evaluates both kinds, each once.

    Returns numpy arrays of length n: ``max_ke_arcsec`` and ``max_backlash_arcsec`` (NaN when every
    angle interferes), ``n_interfering_angles``, ``min_clearance_mm`` and ``is_interfering``
    (any interfering angle). Runs on the calling thread, ``chunk`` reducers per kernel call; the
    results do not depend on ``chunk``.
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {SOLVERS}, got {solver!r}")
    from .assembly_batch import evaluate_assemblies

    g = geometry
    n = g.n
    profiles = [None] * n if profiles is None else list(profiles)
    if len(profiles) != n:
        raise ValueError(f"profiles: needs {n} entries (one per reducer, None for parametric), got {len(profiles)}")
    input_deg = np.asarray(input_deg, dtype=float)
    out = {c: np.empty(n) for c in SUMMARY_COLUMNS}
    chunk = max(1, int(chunk))
    # the one batch path: these reducers as N = 1 geometries with the ideal output (their one-disk
    # summary is the assembly's columns 0, 1, 2 and 6), chunk by chunk (one traces table per chunk)
    for lo in range(0, n, chunk):
        s = slice(lo, min(lo + chunk, n))
        rows = evaluate_assemblies(g[s].as_assembly(), input_deg, solver,
                                   row_profiles=[None if p is None else [p] for p in profiles[s]])
        for c in SUMMARY_COLUMNS:
            out[c][s] = rows[c]
    out["n_interfering_angles"] = out["n_interfering_angles"].astype(np.int64)
    out["is_interfering"] = out["n_interfering_angles"] > 0
    return out
