"""Many reducers of one kind evaluated as one batch: the batch counterpart of :class:`.reducer.Reducer` (issue 19).

A batch is a geometry of any reducer kind — one disk with the ideal output
(``engine.geometry.ReducerGeometry``) or assemblies (``engine.assembly.AssemblyGeometry``: N disks,
output pins) — and, per reducer, the measured profiles it references (None: parametric; per
assembly a list per disk). :func:`evaluate_batch` is the one evaluation of a batch under an
:class:`EvaluationJob` (grid or refined maxima, and the loaded summary when asked), the one task the
executor runs on every partition, on local threads and on Dask workers alike; :func:`relative_cost`
sizes partitions and progress steps. This module is the one place where the batch's kind chooses
the engine function (the engine's one-disk branch-and-bound refinement is not yet the assemblies'
golden-section one, docs/ARCHITECTURE.md); the layers above hand it a batch and a job.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: cost of one assembly against one single disk (grid evaluation; 10–50 measured): sizes partitions
#: and progress steps, never results
ASSEMBLY_RELATIVE_COST = 32


@dataclass(frozen=True)
class EvaluationJob:
    """What to compute for every reducer of a batch.

    ``grid_deg``: the grid of grid maxima; ``refined``: maxima over the continuous input angle between
    ``start_deg`` and ``stop_deg`` (one disk: ``engine.maxima``; assemblies: the candidates of
    ``refine_grid_deg`` refined, ``engine.assembly_batch``); ``loaded``: (loaded grid, spec, Rp) of the
    loaded summary, or None."""

    solver: str
    grid_deg: np.ndarray
    refined: bool = False
    start_deg: float = 0.0
    stop_deg: float | None = None
    refine_grid_deg: np.ndarray | None = None
    loaded: tuple | None = None


def is_assemblies(geometry) -> bool:
    """Whether ``geometry`` holds assemblies (N disks or output pins), not one disk with the ideal output."""
    return hasattr(geometry, "disks")  # the one test of the batch's kind


def relative_cost(geometry) -> int:
    """Cost of one reducer of ``geometry`` in single disks (partition and progress sizes only)."""
    return ASSEMBLY_RELATIVE_COST if is_assemblies(geometry) else 1


def evaluate_batch(geometry, job: EvaluationJob, profiles=None) -> dict[str, np.ndarray]:
    """The summary columns of every reducer of ``geometry`` under ``job``, on the calling thread, each
    reducer once on its own profiles (``profiles``: per reducer what it references, None: parametric).

    Bit-identical to ``engine.batch.evaluate`` / ``engine.maxima.maxima`` (one disk) and
    ``engine.assembly_batch.evaluate_assemblies`` (assemblies), plus
    ``engine.loaded.geometry_loaded_summaries`` with ``job.loaded``."""
    grid = np.asarray(job.grid_deg, dtype=float)
    if is_assemblies(geometry):
        from engine.assembly_batch import evaluate_assemblies

        grid = grid if job.refine_grid_deg is None or not job.refined else np.asarray(job.refine_grid_deg, float)
        out = evaluate_assemblies(geometry, grid, job.solver, refine=job.refined, row_profiles=profiles)
    elif job.refined:
        out = one_disk_maxima(geometry, job.start_deg, job.stop_deg, {}, profiles)
    else:
        from engine.batch import evaluate

        out = evaluate(geometry, grid, job.solver, chunk=max(1, geometry.n), profiles=profiles)
    if job.loaded is not None:
        from engine.loaded import geometry_loaded_summaries

        loaded_grid, spec, Rp_mm = job.loaded
        out |= geometry_loaded_summaries(geometry, loaded_grid, spec, Rp_mm, profiles=profiles)
    return out


def one_disk_maxima(geometry, start_deg: float, stop_deg: float | None, options: dict,
                    profiles=None) -> dict[str, np.ndarray]:
    """``engine.maxima.maxima`` of one-disk reducers (without its ``method`` string).

    ``profiles`` (per reducer a measured disk profile or None): the reducers with one are refined on
    their trace (``engine.measured_maxima.traced_maxima``, on the exact solver as ``maxima`` is) and
    the others by ``maxima``, each once; the bounds of a traced reducer are unknown (NaN), it is never
    bounded only, and its limit decision is −1.
    """
    from engine.maxima import maxima
    from engine.measured_maxima import traced_maxima

    traced = np.array([p is not None for p in (profiles or [None] * geometry.n)], dtype=bool)
    if not traced.any():
        out = maxima(geometry, start_deg, stop_deg, **options)
        out.pop("method")
        return out
    plain = np.flatnonzero(~traced)
    out = maxima(geometry[plain], start_deg, stop_deg, **options)
    out.pop("method")
    full = {k: np.empty(geometry.n, dtype=v.dtype) for k, v in out.items()}
    for k, v in out.items():
        full[k][plain] = v
    rows = np.flatnonzero(traced)
    stop = stop_deg if stop_deg is not None else 360.0 * (geometry.nc if options.get("full_cycle") else 1)
    got = traced_maxima(geometry[rows], [profiles[int(i)] for i in rows], start_deg, stop)
    for k in full:
        if k in got:
            full[k][rows] = got[k]
        elif full[k].dtype == bool:
            full[k][rows] = False
        elif k == "passes_limits":
            full[k][rows] = -1
        else:  # the bounds: unknown on a trace
            full[k][rows] = np.nan
    return full
