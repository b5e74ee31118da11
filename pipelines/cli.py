"""The ``cyclo`` command line: one typer app, one module per command under ``pipelines/commands``.

Conventions (frictionless-style): ``--json`` prints only JSON on stdout; progress and logs go to
stderr. Exit codes: 0 ok, 1 unexpected, 2 bad input, 3 a reliability target not met.
"""
import typer

from .commands import analyze as _analyze
from .commands import bench as _bench

app = typer.Typer(
    name="cyclo",
    help="Kinematic error, backlash, reliability and tolerance design of cycloidal speed reducers.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

app.command("analyze")(_analyze.analyze_command)
app.command("bench")(_bench.bench_command)


def main() -> None:
    app()
