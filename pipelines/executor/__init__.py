"""Where batch work runs: local threads or a Dask cluster, one code path (docs/scale-out.md).

``open_executor(settings)`` gives an :class:`Executor` with ``evaluate(geometry, grid, solver)``
(= ``engine.batch.evaluate``), ``maxima(...)`` (= ``engine.maxima.maxima``),
``evaluate_assemblies(geometry, grid, solver, refine=...)`` (= ``engine.assembly_batch.evaluate_assemblies``)
and ``sample_geometry(...)`` (= ``sampling.sample_geometry``), all bit-identical to the local functions; the caller commits results through ``lake.run`` as before.
"""
from .base import Executor, ExecutorError
from .dask_executor import DaskExecutor, ExecutorSetupError
from .local import LocalExecutor, executor_or_local
from .settings import ExecutorSection, open_executor, resolve

__all__ = ["DaskExecutor", "Executor", "ExecutorError", "ExecutorSection", "ExecutorSetupError", "LocalExecutor",
           "executor_or_local", "open_executor", "resolve"]
