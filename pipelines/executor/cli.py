"""``--executor`` / ``--scheduler`` for commands, and the executor a command runs on.

Usage in a command (``threads`` sizes the local executor)::

    with cli_executor(cfg, executor, scheduler, threads) as ex:
        summary = evaluate_run(..., executor=ex)

Bad settings or an unusable cluster exit 2 naming the address; a partition lost mid-run exits 1
(nothing was committed). The summary's ``executor`` entry comes from ``ex.describe()``.
"""
from __future__ import annotations

from contextlib import contextmanager
from typing import Annotated, Iterator, Optional

import typer

from ..errors import fail
from .base import Executor, ExecutorError
from .dask_executor import ExecutorSetupError
from .settings import open_executor, resolve

ExecutorOption = Annotated[Optional[str], typer.Option(
    "--executor", help="local (threads here) or dask (a dask.distributed cluster; docs/scale-out.md). "
                       "Default: $CYCLO_EXECUTOR, else \\[executor] kind, else local.")]
SchedulerOption = Annotated[Optional[str], typer.Option(
    "--scheduler", help="Dask scheduler address (tcp://host:8786) or scheduler JSON file; implies --executor dask. "
                        "Default: $CYCLO_SCHEDULER, else \\[executor] scheduler; none: start a local cluster.")]


@contextmanager
def cli_executor(config=None, executor: str | None = None, scheduler: str | None = None,
                 threads: int | None = None) -> Iterator[Executor]:
    """The executor of a command: flags > environment > ``config['executor']`` > local."""
    section = config.get("executor") if config is not None else None
    try:
        ex = open_executor(resolve(section, executor, scheduler), threads)
    except ExecutorSetupError as exc:
        fail(str(exc))
    try:
        with ex:
            yield ex
    except ExecutorError as exc:
        fail(str(exc), code=1)
