"""Help as a user reads it (issue 22.8): flags without "<bool>", paragraphs not ragged, no source backticks,
exit codes on every command, and cyclo's own -q/-v accepted after the command."""
from __future__ import annotations

import typer.main
from typer.testing import CliRunner

from pipelines.cli import _paragraphs, app

runner = CliRunner()


def _commands():
    group = typer.main.get_command(app)
    out = []

    def walk(g, prefix):
        for name, c in g.commands.items():
            if hasattr(c, "commands"):
                walk(c, prefix + [name])
            else:
                out.append(prefix + [name])
    walk(group, [])
    return out


def _help(args: list[str]) -> str:
    r = runner.invoke(app, [*args, "-h"], env={"COLUMNS": "200"}, terminal_width=200)
    assert r.exit_code == 0, r.output
    return r.output


def test_every_command_help_has_exit_codes_and_no_bool_backticks_or_list_types():
    commands = _commands()
    assert ["eol"] in commands and ["register"] in commands and ["lake", "check"] in commands
    for args in [[]] + commands:
        text = _help(args)
        assert "<bool>" not in text and "<list[" not in text and "`" not in text, (args, text)
        assert "range>" not in text and "{" not in text.splitlines()[1], args
        if args:
            assert "Exit codes" in text, args


def test_docstring_paragraphs_are_joined_not_ragged():
    assert _paragraphs("a b\nc d\n\ne\nf `g`") == "a b c d\n\ne f g"
    text = _help(["evaluate"])
    # this sentence had a docstring line break after "(their": rich printed it at that break
    assert "recorded with the samples (their [sampling] and [limits]); --config" in text


def test_quiet_and_verbose_are_accepted_after_the_command(tmp_path):
    for flag in ("-q", "--quiet", "-v"):
        r = runner.invoke(app, ["query", "runs", "--lake", str(tmp_path / "none"), flag])
        assert r.exit_code == 2 and "no such directory" in r.output and "No such option" not in r.output
    r = runner.invoke(app, ["query", "runs", "--lake", str(tmp_path / "none"), "--", "-q"])
    assert r.exit_code == 2  # after "--" nothing moves: -q is an argument there
