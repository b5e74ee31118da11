"""CLI habits: --version, -h, --quiet, exit codes in every command's help, progress lines off a terminal."""
from __future__ import annotations

import io
import re

import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.support.progress import LineProgress, progress_bar, set_verbosity

runner = CliRunner()
COMMANDS = ["analyze", "bench", "sample", "evaluate", "ingest", "query", "nightly", "report", "sensitivity",
            "show", "export-case"]


def test_version_and_short_help():
    r = runner.invoke(app, ["--version"])
    assert r.exit_code == 0 and re.fullmatch(r"cyclo \S+\n", r.stdout)
    r = runner.invoke(app, ["-h"])
    assert r.exit_code == 0 and "Exit codes" in r.stdout and "--quiet" in r.stdout


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_documents_its_exit_codes(command):
    r = runner.invoke(app, [command, "-h"], terminal_width=200)
    assert r.exit_code == 0, r.output
    assert "Exit codes" in r.stdout, command
    assert "(or )" not in r.stdout and "DESIGN.md §7" not in r.stdout


def test_progress_lines_come_every_interval_and_at_the_end():
    now = [0.0]
    out = io.StringIO()
    p = LineProgress("evaluate R", 100, "reducers", stream=out, interval_s=10.0, clock=lambda: now[0])
    for _ in range(29):  # 29 updates over 29 s: lines at 10 s and 20 s, then the closing one
        now[0] += 1.0
        p.update(advance=2)
    p.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == 3
    assert lines[0].startswith("evaluate R 20/100 reducers, 0:10, eta 0:40")
    assert lines[-1].startswith("evaluate R 58/100 reducers, 0:29")


def test_quiet_turns_progress_off(capsys):
    set_verbosity(0)
    try:
        with progress_bar(True, "x", 10) as advance:
            advance(10)
    finally:
        set_verbosity(1)
    assert capsys.readouterr().err == ""


def test_progress_off_a_terminal_is_lines_not_a_bar(capsys):
    with progress_bar(True, "evaluate Q", 10) as advance:  # pytest's stderr is not a terminal
        advance(10)
    err = capsys.readouterr().err
    assert err.strip() == "evaluate Q 10/10 reducers, 0:00"
