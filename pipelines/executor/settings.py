"""The ``[executor]`` config section, ``--executor`` / ``--scheduler`` and ``$CYCLO_EXECUTOR`` /
``$CYCLO_SCHEDULER``: precedence flag > environment > config file > default (``local``).

The executor changes only where the work runs, never the results, so the section is not recorded
in run parameters (``record_in_runs = False``) and a run id does not depend on it.
"""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from typing import Mapping

from ..config import register_section
from .base import Executor
from .dask_executor import DaskExecutor, ExecutorSetupError
from .local import LocalExecutor

KINDS = ("local", "dask")
ENV_EXECUTOR = "CYCLO_EXECUTOR"
ENV_SCHEDULER = "CYCLO_SCHEDULER"


def _help(text: str, **kw):
    return field(metadata={"help": text}, **kw)


@register_section("executor")
@dataclass(frozen=True)
class ExecutorSection:
    """Where evaluate, sample and each optimisation pass run (docs/scale-out.md)."""

    kind: str = _help("local (threads in this process) or dask (a dask.distributed cluster)", default="local")
    scheduler: str = _help("dask scheduler address (tcp://host:8786) or scheduler JSON file; "
                           "empty: kind = dask starts a local cluster", default="")
    connect_timeout_s: float = _help("seconds to wait for the scheduler and its first worker", default=10.0)
    retries: int = _help("re-runs of a partition whose task raised (worker deaths are re-run by Dask)",
                         default=2)
    partition_rows: int = _help("reducers per partition (0: about 4 per worker thread, 64..8192)", default=0)
    workers: int = _help("worker processes of the local cluster started when scheduler is empty "
                         "(0: one per core)", default=0)

    record_in_runs = False  # not a key: pipelines.config leaves this section out of run parameters

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"kind: must be local or dask, got {self.kind!r}")
        if not self.connect_timeout_s > 0:
            raise ValueError(f"connect_timeout_s: must be > 0 s, got {self.connect_timeout_s}")
        for name in ("retries", "partition_rows", "workers"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")


def resolve(section: ExecutorSection | None = None, executor: str | None = None, scheduler: str | None = None,
            environ: Mapping[str, str] = os.environ) -> ExecutorSection:
    """The settings in force: flag > environment > ``section`` (the config file) > default.

    A scheduler given by flag or environment implies ``dask`` unless the kind is given there too.
    """
    section = section or ExecutorSection()
    kind_src, kind = ("--executor", executor) if executor else (ENV_EXECUTOR, environ.get(ENV_EXECUTOR) or None)
    sched_src, sched = ("--scheduler", scheduler) if scheduler else (ENV_SCHEDULER, environ.get(ENV_SCHEDULER) or None)
    if kind is not None and kind not in KINDS:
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
