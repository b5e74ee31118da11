"""Progress on long work as a log shows it (issue 22.8): report steps, register per disk, sensitivity sweeps
through pipelines.support.progress (lines off a terminal, nothing with -q), and a word before the first compilation."""
from __future__ import annotations

import io
from pathlib import Path

import numba
from typer.testing import CliRunner

from pipelines.support import progress
from pipelines.cli import app

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[1]
CSV_LOT = ROOT / "data" / "examples" / "inspection" / "csv"


def test_steps_print_one_line_each_and_nothing_when_quiet():
    out, t = io.StringIO(), iter([0.0, 2.0, 65.0])
    step = progress.Steps(True, "report R", stream=out, clock=lambda: next(t))
    step("histograms")
    step("page")
    assert out.getvalue() == "report R: histograms (0:02)\nreport R: page (1:05)\n"
    progress.set_verbosity(0)
    try:
        quiet = io.StringIO()
        progress.Steps(True, "x", stream=quiet)("y")
        assert quiet.getvalue() == ""
    finally:
        progress.set_verbosity(1)


def test_compile_notice_only_while_the_cache_is_empty(tmp_path, monkeypatch):
    import engine.accelerate  # noqa: F401  (its import sets numba's cache folder: before the patch, not over it)

    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path / "cold"))
    out = io.StringIO()
    assert progress.compile_notice(out) and out.getvalue().startswith("compiling cyclo's kernels, once")
    (tmp_path / "cold" / "k").mkdir(parents=True)
    (tmp_path / "cold" / "k" / "kernel.nbi").write_bytes(b"")
    assert not progress.compile_notice(io.StringIO())


def test_report_register_and_sensitivity_say_what_they_do(tmp_path):
    lake = tmp_path / "lake"
    r = runner.invoke(app, ["ingest", str(CSV_LOT), "-c", str(CSV_LOT / "cyclo.toml"), "--lake", str(lake),
                            "--run-id", "lot"])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["evaluate", "lot", "--lake", str(lake), "--step-deg", "30", "--maxima", "grid",
                            "--run-id", "ev"])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["report", "ev", "--lake", str(lake), "-o", str(tmp_path / "r")])
    assert r.exit_code == 0 and "report ev: histograms (" in r.stderr and "report ev: control charts (" in r.stderr
    quiet = runner.invoke(app, ["report", "ev", "--lake", str(lake), "-o", str(tmp_path / "r"), "-q"])
    assert quiet.exit_code == 0 and "report ev:" not in quiet.stderr
    traces = ROOT / "data" / "examples" / "inspection" / "traced" / "traces.csv"
    r = runner.invoke(app, ["register", str(traces), "-c", str(CSV_LOT / "cyclo.toml")])
    assert r.exit_code == 0, r.output
    assert "register: disk D-A01 (1 of " in r.stderr
    sweep = ROOT / "data" / "examples" / "sweeps"
    spec = next(p for p in sorted(sweep.glob("*.toml")) if "two_disk" not in p.name)
    r = runner.invoke(app, ["sensitivity", "--sweep", str(spec), "--lake", str(lake), "--step-deg", "30"])
    assert r.exit_code == 0, r.output
    assert "sweep " in r.stderr and " reducers" in r.stderr  # a line, not a live bar (stderr is no terminal)
