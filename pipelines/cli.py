"""The ``cyclo`` command line: one typer app, one module per command under ``pipelines/commands``.

Conventions (frictionless-style): ``--json`` prints only JSON on stdout; progress and logs go to
stderr. Exit codes: 0 ok, 1 unexpected, 2 bad input, 3 a reliability target not met, 130 interrupted.
"""
from typing import Annotated

import re

import typer
from typer.core import TyperArgument, TyperGroup, TyperOption

from .commands import analyze as _analyze
from .commands import bench as _bench
from .commands import eol as _eol
from .commands import evaluate as _evaluate
from .commands import ingest as _ingest
from .commands import lake as _lake
from .commands import nightly as _nightly
from .commands import optimize as _optimize
from .commands import query as _query
from .commands import register as _register
from .commands import export as _export
from .commands import report as _report
from .commands import sample as _sample
from .commands import sensitivity as _sensitivity
from .commands import show as _show
from .commands import verify as _verify

#: options of every command that may also follow the command's name (``cyclo report RUN -q``)
GLOBAL_FLAGS = ("-q", "--quiet", "-v", "--verbose")


def _paragraphs(text: str | None) -> str | None:
    """Help text as paragraphs: a docstring's line breaks inside a paragraph joined (no ragged wrapping),
    source backticks dropped (``cyclo query runs`` reads as a command, not as markup)."""
    if not text:
        return text
    paras = [" ".join(line.strip() for line in p.splitlines()) for p in text.split("\n\n")]
    return "\n\n".join(paras).replace("`", "")


def _type_label(label: str | None) -> str | None:
    """``<list[str]>`` -> ``<str>``, ``<float range>`` -> ``<float>`` (the range follows in brackets)."""
    if label is None:
        return None
    return re.sub(r"<list\[(\w+)\]>", lambda m: f"<{m.group(1).lower()}>", label).replace(" range>", ">")


def _tidy(command) -> None:
    """Once per command: paragraphs in its help and its options' help; flags without a type."""
    if getattr(command, "_cyclo_tidy", False):
        return
    command._cyclo_tidy = True
    command.help = _paragraphs(command.help)
    for param in command.params:
        if getattr(param, "help", None):
            param.help = _paragraphs(param.help)
    for sub in getattr(command, "commands", {}).values():
        _tidy(sub)


_OPTION_TYPE, _ARGUMENT_TYPE = TyperOption.display_type_rich, TyperArgument.display_type_rich


def _option_type(self, ctx):
    if self.is_flag and not self.count:  # a flag takes no value: no "<bool>" after it
        return None
    return _type_label(_OPTION_TYPE(self, ctx))


def _argument_type(self, ctx):
    label = _type_label(_ARGUMENT_TYPE(self, ctx))
    return label if label is None or self.nargs == 1 or label.endswith("...") else label + "..."


def _argument_usage(self, ctx):
    """``RUN``, ``[NAME]``, ``PATHS...`` on the usage line (not ``{run}``)."""
    name = (self.display_name_raw or "").upper()
    return [(name if self.required else f"[{name}]") + ("..." if self.nargs != 1 else "")]


# cyclo's help everywhere (its commands, groups and -h options): flags without "<bool>", plain types
TyperOption.display_type_rich = _option_type
TyperArgument.display_type_rich = _argument_type
TyperArgument.get_usage_pieces = _argument_usage


class _Cyclo(TyperGroup):
    """``cyclo``: its own flags ``-q``/``-v`` are accepted after the command too (moved before it); a
    ``--`` ends the options, and nothing after it moves. Help is tidied (:func:`_tidy`)."""

    def get_command(self, ctx, cmd_name):
        command = super().get_command(ctx, cmd_name)
        if command is not None:
            _tidy(command)
        return command

    def format_help(self, ctx, formatter):
        self.help = _paragraphs(self.help)
        return super().format_help(ctx, formatter)

    def parse_args(self, ctx, args):
        if args and not args[0].startswith("-"):
            end = args.index("--") if "--" in args else len(args)
            moved = [a for a in args[1:end] if a in GLOBAL_FLAGS]
            if moved:
                args = moved + [args[0]] + [a for a in args[1:end] if a not in GLOBAL_FLAGS] + args[end:]
        return super().parse_args(ctx, args)


app = typer.Typer(
    cls=_Cyclo,
    name="cyclo",
    help="Kinematic error, backlash, reliability and tolerance design of cycloidal speed reducers.\n\n"
         "Exit codes: 0 ok, 1 unexpected failure, 2 bad input (one line on stderr naming the file or field), "
         "3 a reliability target not met, 130 interrupted. Help on a command: cyclo COMMAND -h.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("cyclo")
    except PackageNotFoundError:
        return "unknown (not installed)"


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"cyclo {_version()}")
        raise typer.Exit()


#: commands that run the numba kernels (the first of them after an install compiles them)
COMPUTING = {"analyze", "bench", "sample", "evaluate", "optimize", "verify", "nightly", "sensitivity", "show",
             "register", "export-case"}


@app.callback()
def _options(
    ctx: typer.Context,
    version: Annotated[bool, typer.Option("--version", callback=_print_version, is_eager=True, help="Print the version and exit.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress display on stderr.")] = False,
    verbose: Annotated[bool, typer.Option("--verbose", "-v", help="Progress lines every second when stderr is not a terminal (default: every 10 s).")] = False,
) -> None:
    """Options of every command: the version, and how much progress goes to stderr."""
    from .support.progress import set_verbosity

    set_verbosity(0 if quiet else 2 if verbose else 1)
    if ctx.invoked_subcommand in COMPUTING and not ctx.resilient_parsing:
        from .support.progress import compile_notice

        compile_notice()

app.command("analyze")(_analyze.analyze_command)
app.command("bench")(_bench.bench_command)
app.command("sample")(_sample.sample_command)
app.command("evaluate")(_evaluate.evaluate_command)
app.command("ingest")(_ingest.ingest_command)
app.command("eol")(_eol.eol_command)
app.command("query")(_query.query_command)
app.command("register")(_register.register_command)
app.command("optimize")(_optimize.optimize_command)
app.command("verify")(_verify.verify_command)
app.command("nightly")(_nightly.nightly_command)
app.command("report")(_report.report_command)
app.command("sensitivity")(_sensitivity.sensitivity_command)
app.command("show")(_show.show_command)
app.command("export-case")(_show.export_case_command)
app.command("export")(_export.export_command)
app.add_typer(_lake.app, name="lake")


def main() -> None:
    app()


if __name__ == "__main__":
    main()
