"""The executor interface: one code path for local threads and Dask workers.

An :class:`Executor` wraps a ``concurrent.futures`` executor — a ``ThreadPoolExecutor`` locally
(the kernels release the GIL), ``distributed.Client.get_executor()`` on Dask — and maps task
functions of :mod:`pipelines.executor.tasks` over partitions. Results come back to the calling
process in partition order; the caller writes them to the lake (inside ``lake.run``), so a run is
committed only when every partition is done and a failure leaves nothing visible.
"""
from __future__ import annotations

from collections import deque
from concurrent.futures import Executor as FuturesExecutor
from typing import Callable, Iterable, Iterator

import numpy as np

from engine.geometry import Design, Modification, ReducerGeometry

from ..model.reducer_batch import relative_cost
from . import tasks
from .partition import concat_geometry, concat_summaries, partition_rows_for, ranges


#: smallest automatic partition of assemblies: one costs about as much as 10–50 single disks
ASSEMBLY_MIN_PARTITION_ROWS = 4


class ExecutorError(RuntimeError):
    """The executor failed while running (a worker or the scheduler was lost); nothing was committed."""


class Executor:
    """Partitioned work on ``slots`` concurrent task slots of a ``concurrent.futures`` pool."""

    kind = "local"
    #: smallest automatic partition (reducers): a Dask task costs a few ms, a local one microseconds
    min_partition_rows = 64
    #: task functions (instance attributes may replace them, e.g. for fault-injection tests)
    evaluate_task: Callable = staticmethod(tasks.evaluate_partition)
    sample_task: Callable = staticmethod(tasks.sample_partition)
    maxima_task: Callable = staticmethod(tasks.maxima_partition)
    assembly_task: Callable = staticmethod(tasks.assembly_partition)
    loaded_task: Callable = staticmethod(tasks.loaded_partition)
    reducer_task: Callable = staticmethod(tasks.reducer_partition)

    def __init__(self, pool: FuturesExecutor, slots: int, partition_rows: int = 0):
        self.pool = pool
        self.slots = max(1, int(slots))
        self.partition_rows = int(partition_rows)

    # -- generic ---------------------------------------------------------------------------------
    def map(self, fn: Callable, arguments: Iterable[tuple]) -> Iterator:
        """``fn(*args)`` for each args, results in order; at most 2·slots tasks in flight."""
        pending: deque = deque()
        try:
            for args in arguments:
                pending.append(self.pool.submit(fn, *args))
                if len(pending) >= 2 * self.slots:
                    yield self._result(pending.popleft())
            while pending:
                yield self._result(pending.popleft())
        finally:
            for future in pending:
                future.cancel()

    def _result(self, future):
        return future.result()

    def _rows_for(self, n: int) -> int:
        return partition_rows_for(n, self.slots, self.partition_rows, self.min_partition_rows)

    # -- cyclo work ------------------------------------------------------------------------------
    # Every reducer kind is one partition type: a partition carries the measured profiles its reducers
    # reference (``profiles``, per reducer; per assembly a list per disk), so local threads and Dask
    # workers run the same task on it and each reducer, traced or not, is evaluated once.
    @staticmethod
    def _with(profiles, lo: int, count: int) -> tuple:
        """The partition's slice of ``profiles`` as a trailing task argument (none when absent; the
        engine checks its length)."""
        return (list(profiles[lo:lo + count]),) if profiles else ()

    def evaluate(self, geometry: ReducerGeometry, input_deg, solver: str = "exact", profiles=None) -> dict[str, np.ndarray]:
        """Same output as ``engine.batch.evaluate(geometry, input_deg, solver, profiles=profiles)``, bit for bit."""
        grid = np.asarray(input_deg, dtype=float)
        n = geometry.n
        if n == 0:
            return tasks.evaluate_partition(geometry, grid, solver)
        rows = self._rows_for(n)
        parts = ((geometry[lo:lo + count], grid, solver, *self._with(profiles, lo, count))
                 for lo, count in ranges(0, n, rows))
        return concat_summaries(list(self.map(self.evaluate_task, parts)))

    def maxima(self, geometry: ReducerGeometry, start_deg: float = 0.0, stop_deg: float | None = None,
               profiles=None, **options) -> dict:
        """Same output as ``engine.maxima.maxima(geometry, start_deg, stop_deg, **options)``, bit for bit;
        reducers with a measured profile in ``profiles`` are refined on it
        (:func:`pipelines.executor.tasks.maxima_partition`).

        Each reducer is refined independently, so partitions change only speed.
        """
        from engine.maxima import METHOD

        n = geometry.n
        if n == 0:
            return tasks.maxima_partition(geometry, start_deg, stop_deg, options) | {"method": METHOD}
        rows = self._rows_for(n)
        parts = ((geometry[lo:lo + count], start_deg, stop_deg, options, *self._with(profiles, lo, count))
                 for lo, count in ranges(0, n, rows))
        return concat_summaries(list(self.map(self.maxima_task, parts))) | {"method": METHOD}

    def evaluate_assemblies(self, geometry, input_deg, solver: str = "exact", *, refine: bool = False,
                            profiles=None) -> dict:
        """Same output as ``engine.assembly_batch.evaluate_assemblies(geometry, input_deg, solver, refine=refine,
        row_profiles=profiles)``, bit for bit: each assembly is evaluated (and refined) on its own, so
        partitions change only speed. ``profiles``: per assembly, per disk a measured profile or None."""
        grid = np.asarray(input_deg, dtype=float)
        n = geometry.n
        if n == 0:
            return tasks.assembly_partition(geometry, grid, solver, refine)
        rows = partition_rows_for(n, self.slots, self.partition_rows, ASSEMBLY_MIN_PARTITION_ROWS)
        parts = ((geometry[lo:lo + count], grid, solver, refine, *self._with(profiles, lo, count))
                 for lo, count in ranges(0, n, rows))
        return concat_summaries(list(self.map(self.assembly_task, parts)))

    def loaded(self, geometry, input_deg, spec, Rp_mm: float, profiles=None) -> dict:
        """Same output as ``engine.loaded.geometry_loaded_summaries(geometry, input_deg, spec, Rp_mm,
        profiles=profiles)``, bit for bit, for one-disk reducers and assemblies alike: each reducer is
        solved on its own, so partitions change only speed."""
        grid = np.asarray(input_deg, dtype=float)
        n = geometry.n
        if n == 0:
            return tasks.loaded_partition(geometry, grid, spec, Rp_mm)
        rows = partition_rows_for(n, self.slots, self.partition_rows, ASSEMBLY_MIN_PARTITION_ROWS)
        parts = ((geometry[lo:lo + count], grid, spec, float(Rp_mm), *self._with(profiles, lo, count))
                 for lo, count in ranges(0, n, rows))
        return concat_summaries(list(self.map(self.loaded_task, parts)))

    def evaluate_reducers(self, geometry, job, profiles=None) -> dict[str, np.ndarray]:
        """Same output as ``pipelines.model.reducer_batch.evaluate_batch(geometry, job, profiles)``, bit for
        bit, for every reducer kind: one partition type (a contiguous range of reducers with the measured
        profiles its rows reference) and one task (:func:`pipelines.executor.tasks.reducer_partition`),
        on local threads and Dask workers alike. Partitions are sized by the kind's cost
        (:func:`pipelines.model.reducer_batch.relative_cost`); each reducer is evaluated once, on its own."""
        n = geometry.n
        if n == 0:
            return tasks.reducer_partition(geometry, job)
        cost = relative_cost(geometry)
        rows = partition_rows_for(n, self.slots, self.partition_rows,
                                  max(ASSEMBLY_MIN_PARTITION_ROWS, self.min_partition_rows // cost))
        parts = ((geometry[lo:lo + count], job, *self._with(profiles, lo, count)) for lo, count in ranges(0, n, rows))
        return concat_summaries(list(self.map(self.reducer_task, parts)))

    def sample_geometry(self, design: Design, modification: Modification, tolerances, seed: int,
                        start: int = 0, count: int = 1000) -> ReducerGeometry:
        """Same output as ``pipelines.model.sampling.sample_geometry`` (draws are partition-independent)."""
        if count <= 0:
            return tasks.sample_partition(design, modification, tolerances, seed, start, count)
        rows = self._rows_for(count)
        parts = ((design, modification, tolerances, seed, lo, c) for lo, c in ranges(start, count, rows))
        return concat_geometry(list(self.map(self.sample_task, parts)))

    # -- lifetime --------------------------------------------------------------------------------
    def describe(self) -> dict:
        """JSON-able summary (recorded in command summaries, never in run parameters)."""
        return {"executor": self.kind, "slots": self.slots}

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
