"""The local executor: a thread pool over partitions (nogil numba kernels, one thread each)."""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager

from engine.batch import default_threads

from .base import Executor


class LocalExecutor(Executor):
    """``threads`` worker threads in this process (default: every core it may use)."""

    kind = "local"
    min_partition_rows = 16

    def __init__(self, threads: int | None = None, partition_rows: int = 0):
        threads = default_threads() if threads is None else max(1, int(threads))
        pool = ThreadPoolExecutor(threads, thread_name_prefix="cyclo")
        super().__init__(pool, threads, partition_rows)
        self.threads = threads

    def describe(self) -> dict:
        return {"executor": "local", "threads": self.threads}


@contextmanager
def executor_or_local(executor: Executor | None, threads: int | None = None):
    """``executor`` as given, or for None a :class:`LocalExecutor` of ``threads`` threads, closed on exit.

    Every library function that takes ``executor=None`` runs through this: None means local threads.
    """
    if executor is not None:
        yield executor
        return
    with LocalExecutor(threads) as local:
        yield local
