"""The ``[executor]`` config section, ``--executor`` / ``--scheduler`` and ``$CYCLO_EXECUTOR`` /
``$CYCLO_SCHEDULER``: precedence flag > environment > config file > default (``local``).

The executor changes only where the work runs, never the results, so the section is not recorded
in run parameters (``record_in_runs = False``) and a run id does not depend on it.
"""
from __future__ import annotations

import dataclasses
import os
from typing import Mapping

from ..settings.sections import EXECUTOR_KINDS
from ..settings.sections import ExecutorSection
from .base import Executor
from .dask_executor import DaskExecutor, ExecutorSetupError
from .local import LocalExecutor

ENV_EXECUTOR = "CYCLO_EXECUTOR"
ENV_SCHEDULER = "CYCLO_SCHEDULER"


def resolve(section: ExecutorSection | None = None, executor: str | None = None, scheduler: str | None = None,
            environ: Mapping[str, str] = os.environ) -> ExecutorSection:
    """The settings in force: flag > environment > ``section`` (the config file) > default.

    A scheduler given by flag or environment implies ``dask`` unless the kind is given there too.
    """
    section = section or ExecutorSection()
    kind_src, kind = ("--executor", executor) if executor else (ENV_EXECUTOR, environ.get(ENV_EXECUTOR) or None)
    sched_src, sched = ("--scheduler", scheduler) if scheduler else (ENV_SCHEDULER, environ.get(ENV_SCHEDULER) or None)
    if kind is not None and kind not in EXECUTOR_KINDS:
        raise ExecutorSetupError(f"{kind_src}: must be local or dask, got {kind!r}")
    if kind == "local" and scheduler:
        raise ExecutorSetupError("--scheduler: only used with --executor dask (got --executor local)")
    if kind is None:
        kind = "dask" if sched is not None else section.kind
    return dataclasses.replace(section, kind=kind, scheduler=section.scheduler if sched is None else sched)


def open_executor(settings: ExecutorSection | None = None, threads: int | None = None) -> Executor:
    """A started executor (use as a context manager); ``threads`` sizes the local one."""
    s = settings or ExecutorSection()
    if s.kind == "local":
        return LocalExecutor(threads, partition_rows=s.partition_rows)
    return DaskExecutor.connect(s.scheduler or None, timeout_s=s.connect_timeout_s, retries=s.retries,
                                partition_rows=s.partition_rows, workers=s.workers or (threads or 0))
