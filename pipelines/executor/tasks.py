"""Task functions run on executor slots (a local thread or a Dask worker), importable by reference.

Each task uses one numba thread (``threads=1``): the executor, not the kernel, spreads work over
cores, so a worker with k Dask threads runs k kernels and never oversubscribes its cores.
"""
from __future__ import annotations

import asyncio

import numpy as np

from engine.analysis import SOLVERS
from engine.geometry import Design, Modification, ReducerGeometry



def _one_numba_thread() -> None:
    """numba's thread count is per calling thread: keep any parallel kernel to one thread here."""
    import numba

    if numba.get_num_threads() != 1:
        numba.set_num_threads(1)


def evaluate_partition(geometry: ReducerGeometry, input_deg: np.ndarray, solver: str,
                       profiles=None) -> dict[str, np.ndarray]:
    """``engine.batch.evaluate`` of one partition on the calling thread (``profiles``: per reducer its
    measured disk profile or None, carried by the partition)."""
    from engine.batch import evaluate

    _one_numba_thread()
    return evaluate(geometry, input_deg, solver, chunk=max(1, geometry.n), profiles=profiles)


def assembly_partition(geometry, input_deg: np.ndarray, solver: str, refine: bool,
                       profiles=None) -> dict[str, np.ndarray]:
    """``engine.assembly_batch.evaluate_assemblies`` of one partition of assemblies on the calling thread
    (``profiles``: per assembly, per disk its measured profile or None, carried by the partition)."""
    from engine.assembly_batch import evaluate_assemblies

    return evaluate_assemblies(geometry, input_deg, solver, refine=refine, row_profiles=profiles)


def loaded_partition(geometry, input_deg: np.ndarray, spec, Rp_mm: float, profiles=None) -> dict[str, np.ndarray]:
    """``engine.loaded.geometry_loaded_summaries`` of one partition (one-disk reducers or assemblies) on
    the calling thread: the loaded summary per reducer (``profiles`` carried by the partition)."""
    from engine.loaded import geometry_loaded_summaries

    return geometry_loaded_summaries(geometry, input_deg, spec, Rp_mm, profiles=profiles)


def maxima_partition(geometry: ReducerGeometry, start_deg: float, stop_deg: float | None,
                     options: dict, profiles=None) -> dict[str, np.ndarray]:
    """``engine.maxima.maxima`` of one partition on the calling thread (without its ``method`` string);
    ``profiles`` carried by the partition (:func:`pipelines.model.reducer_batch.one_disk_maxima`)."""
    from ..model.reducer_batch import one_disk_maxima

    return one_disk_maxima(geometry, start_deg, stop_deg, options, profiles)


def reducer_partition(geometry, job, profiles=None) -> dict[str, np.ndarray]:
    """THE task of an evaluation, every reducer kind: :func:`pipelines.model.reducer_batch.evaluate_batch`
    of one partition (one disk or assemblies, parametric or traced: ``profiles``, per reducer what it
    references, travel with the partition) on the calling thread, one numba thread."""
    from ..model.reducer_batch import evaluate_batch

    _one_numba_thread()
    return evaluate_batch(geometry, job, profiles)


def sample_partition(design: Design, modification: Modification, tolerances, seed: int, start: int,
                     count: int) -> ReducerGeometry:
    """Monte Carlo geometry of samples start..start+count−1 (partition-independent draws)."""
    from ..model.sampling import sample_geometry

    return sample_geometry(design, modification, tolerances, seed, start=start, count=count)


def engine_fingerprint() -> str:
    """12 hex of the engine's source digest (the name of its numba cache): equal means the same kernels."""
    from engine.accelerate import engine_source_digest

    return engine_source_digest()[:12]


def software_versions() -> dict[str, str]:
    """What must match between the client and every worker for bit-identical results."""
    import numba

    return {"engine": engine_fingerprint(), "numba": numba.__version__, "numpy": np.__version__}


def warm_kernels() -> dict[str, str]:
    """Load (or compile, once per machine: ``cache=True``) both solvers on a tiny input; versions."""
    from engine.geometry import geometry_from_errors

    g = geometry_from_errors(Design(10, 30.0, 3.0, 1.1), Modification(0.01, 0.03))
    grid = np.array([0.0, 10.0])
    for solver in SOLVERS:
        evaluate_partition(g, grid, solver)
    return software_versions()


async def warm_worker() -> dict[str, str]:
    """``warm_kernels`` off the worker's event loop (for ``Client.run``; compiling may take a while)."""
    return await asyncio.get_running_loop().run_in_executor(None, warm_kernels)
