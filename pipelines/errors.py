"""Turning bad input into a clear message and exit code 2 (never a traceback)."""
from __future__ import annotations

from contextlib import contextmanager

import typer

EXIT_BAD_INPUT = 2
EXIT_TARGET_NOT_MET = 3


class InputError(ValueError):
    """Bad user input; the message names the file, row and field."""


def fail(message: str, code: int = EXIT_BAD_INPUT) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


@contextmanager
def bad_input_exits():
    """Map ValueError subclasses raised by validation to ``error: ...`` on stderr and exit 2."""
    try:
        yield
    except (InputError, ValueError, FileNotFoundError) as exc:
        fail(str(exc))
