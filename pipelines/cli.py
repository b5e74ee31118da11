"""The ``cyclo`` command line: one typer app, one module per command under ``pipelines/commands``.

Conventions (frictionless-style): ``--json`` prints only JSON on stdout; progress and logs go to
stderr. Exit codes: 0 ok, 1 unexpected, 2 bad input, 3 a reliability target not met.
"""
import typer

from .commands import analyze as _analyze
from .commands import bench as _bench
from .commands import evaluate as _evaluate
from .commands import ingest as _ingest
from .commands import lake as _lake
from .commands import nightly as _nightly
from .commands import optimize as _optimize
from .commands import query as _query
from .commands import report as _report
from .commands import sample as _sample
from .commands import sensitivity as _sensitivity
from .commands import show as _show
from .commands import verify as _verify

app = typer.Typer(
    name="cyclo",
    help="Kinematic error, backlash, reliability and tolerance design of cycloidal speed reducers.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

app.command("analyze")(_analyze.analyze_command)
app.command("bench")(_bench.bench_command)
app.command("sample")(_sample.sample_command)
app.command("evaluate")(_evaluate.evaluate_command)
app.command("ingest")(_ingest.ingest_command)
app.command("query")(_query.query_command)
app.command("optimize")(_optimize.optimize_command)
app.command("verify")(_verify.verify_command)
app.command("nightly")(_nightly.nightly_command)
app.command("report")(_report.report_command)
app.command("sensitivity")(_sensitivity.sensitivity_command)
app.command("show")(_show.show_command)
app.command("export-case")(_show.export_case_command)
app.add_typer(_lake.app, name="lake")


def main() -> None:
    app()


if __name__ == "__main__":
    main()
