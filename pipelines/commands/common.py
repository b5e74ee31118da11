"""What every command shares: the exit codes, ``fail``, the common options, the executor of a command.

Bad input exits 2 with one line ``error: ...`` on stderr naming the file/field (never a traceback);
3 is a reliability target not met; 1 an unexpected failure (a lost Dask partition: nothing committed).

Usage in a command (``threads`` sizes the local executor)::

    with cli_executor(cfg, executor, scheduler, threads) as ex:
        summary = evaluate_run(..., executor=ex)
"""
from __future__ import annotations

import functools
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Iterator, Optional

import typer

from ..executor.base import Executor, ExecutorError
from ..executor.dask_executor import ExecutorSetupError
from ..executor.settings import open_executor, resolve
from ..jobs.ingest.problems import printable
from ..lake.store import LakeError, check_run_id

EXIT_BAD_INPUT = 2
EXIT_TARGET_NOT_MET = 3


def fail(message: str, code: int = EXIT_BAD_INPUT) -> None:
    """Print ``error: message`` on stderr (its lines kept, anything unprintable in them escaped) and exit
    with ``code`` (2: bad input)."""
    typer.echo("error: " + "\n".join(printable(line) for line in str(message).split("\n")), err=True)
    raise typer.Exit(code)


def bad_input_exits(*errors: type[BaseException], interrupted: str = "interrupted: nothing was written to the lake"):
    """Decorator of a command: any of ``errors`` becomes ``fail(str(exc))`` (exit 2); Ctrl-C prints
    ``interrupted`` and exits 130."""

    def decorate(command):
        @functools.wraps(command)
        def wrapper(*args, **kwargs):
            try:
                return command(*args, **kwargs)
            except errors as exc:
                fail(str(exc))
            except KeyboardInterrupt:
                fail(interrupted, code=130)

        return wrapper

    return decorate


def checked_run_id(run_id: str | None) -> str | None:
    """Typer callback of every ``--run-id``: refuse a bad id (a trailing newline included) before any work, exit 2."""
    if run_id is not None:
        try:
            check_run_id(run_id)
        except LakeError as exc:
            fail(f"--run-id: {exc}")
    return run_id


LakeOption = Annotated[Optional[Path], typer.Option(help="Lake root directory (default $CYCLO_LAKE, else data/lake).")]
ReplaceOption = Annotated[bool, typer.Option("--replace", help="Let --run-id replace a run of another kind, or one other runs were derived from (never the command's own input).")]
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
