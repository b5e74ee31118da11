"""Size guards: a command that cannot fit on the disk or in the memory, or whose grid is absurd, is refused
before anything is written, with the estimate and what is free; the estimates bound the real bytes."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from engine.analysis import MAX_INPUT_ANGLES, input_angle_count, input_grid_deg
from pipelines.jobs import guards
from pipelines.cli import app

runner = CliRunner()


def _run(*args, code=0):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == code, (r.stdout, r.stderr)
    return r


def _one_line(stderr: str) -> str:
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in stderr, stderr
    return lines[0]


def _written(lake: Path) -> list[Path]:
    return [p for p in lake.rglob("*") if p.is_file() and p.name != "_lock"] if lake.exists() else []


def test_sample_too_large_for_any_disk__refused_with_the_estimate_and_nothing_written(tmp_path):
    lake = tmp_path / "lake"
    msg = _one_line(_run("sample", "--samples", 10 ** 12, "--lake", lake, code=2).stderr)
    assert "1,000,000,000,000 samples need about" in msg and "TiB on disk" in msg and "are free there" in msg
    free = float(msg.split("on disk, ")[1].split()[0])  # the free space, as df would say it
    unit = msg.split("on disk, ")[1].split()[1]
    real = guards.free_disk_bytes(tmp_path) / {"MiB": 2 ** 20, "GiB": 2 ** 30, "TiB": 2 ** 40}[unit]
    assert abs(free - real) < 0.1 * real + 0.2
    assert _written(lake) == []


@pytest.mark.parametrize("key, value", [("sampling.step_deg", "1e-9"), ("sampling.start_deg", "-1e308"),
                                        ("sampling.stop_deg", "1e308")])
def test_absurd_grids__refused_by_the_config_naming_the_key(tmp_path, key, value):
    msg = _one_line(_run("sample", "--samples", 3, "--lake", tmp_path / "lake", "--set", f"{key}={value}",
                         code=2).stderr)
    assert "[sampling] step_deg:" in msg and f"{MAX_INPUT_ANGLES:,} allowed per reducer" in msg
    assert _written(tmp_path / "lake") == []


def test_absurd_grid__evaluate_and_analyze_refuse_before_allocating(tmp_path):
    lake = tmp_path / "lake"
    run = json.loads(_run("sample", "--samples", 3, "--lake", lake, "--json").stdout)["run_id"]
    before = _written(lake)
    msg = _one_line(_run("evaluate", run, "--lake", lake, "--step-deg", "1e-9", code=2).stderr)
    assert "step_deg" in msg and "3.6e+11 angles" in msg
    assert _written(lake) == before
    case = Path(__file__).parent / "data" / "reference" / "cases" / "table2-3_set1.json"
    r = _run("analyze", "--case", case, "--step-deg", "1e-9", code=2)
    assert "step_deg" in _one_line(r.stderr)


def test_nc_1e20__one_line_naming_the_key(tmp_path):
    for value in ("100000000000000000000", "1e20"):
        msg = _one_line(_run("sample", "--samples", 3, "--lake", tmp_path / "lake", "--set", f"design.nc={value}",
                             code=2).stderr)
        assert "[design] nc:" in msg


def test_evaluate_that_needs_more_memory_than_available__refused(tmp_path, monkeypatch):
    lake = tmp_path / "lake"
    run = json.loads(_run("sample", "--samples", 3, "--lake", lake, "--json").stdout)["run_id"]
    before = _written(lake)
    monkeypatch.setattr(guards, "available_bytes", lambda: 10 * 2 ** 20)
    msg = _one_line(_run("evaluate", run, "--lake", lake, "--step-deg", "0.001", "--threads", "4", code=2).stderr)
    assert "360,001 angles need about" in msg and "of memory, 10.0 MiB are available" in msg
    assert _written(lake) == before
    monkeypatch.setattr(guards, "available_bytes", lambda: 2 ** 40)
    _run("evaluate", run, "--lake", lake, "--step-deg", "10", "--json")


def test_estimates_bound_the_bytes_really_written(tmp_path):
    lake = tmp_path / "lake"
    n = 5000
    run = json.loads(_run("sample", "--samples", n, "--lake", lake, "--json").stdout)["run_id"]
    ev = json.loads(_run("evaluate", run, "--lake", lake, "--step-deg", "30", "--json").stdout)["run_id"]

    def size(run_id, table):
        return sum(f.stat().st_size for f in (lake / "runs" / f"run_id={run_id}" / table).glob("*.parquet"))

    written, estimated = size(run, "samples"), guards.sample_need(n, 10, 65536).disk_bytes
    assert written <= estimated <= 1.5 * written
    assert size(ev, "results") <= guards.evaluate_need(n, 10, 13, 65536, 1).disk_bytes


def test_input_angle_count_matches_the_grid_and_caps_it():
    for args in [(0.0, 360.0, 10.0), (0.0, 360.0, 0.7), (-5.0, 5.0, 0.001), (1.0, 1.0, 3.0)]:
        assert input_angle_count(*args) == input_grid_deg(*args).size
    assert input_angle_count(0.0, MAX_INPUT_ANGLES - 1.0, 1.0) == MAX_INPUT_ANGLES
    with pytest.raises(ValueError, match="input.step_deg"):
        input_angle_count(0.0, float(MAX_INPUT_ANGLES), 1.0)


def test_ingest_that_cannot_fit_on_the_disk__refused_before_writing(tmp_path, monkeypatch):
    from test_ingest_sets import known_errors, write_set

    lot = tmp_path / "lot"
    write_set(lot, known_errors(3, seed=29))
    lake = tmp_path / "lake"
    monkeypatch.setattr(guards, "free_disk_bytes", lambda path: guards.DISK_MARGIN_BYTES + 1000)
    msg = _one_line(_run("ingest", lot, "-c", lot / "cyclo.toml", "--lake", lake, code=2).stderr)
    assert "ingest of" in msg and "reducers need about" in msg and "on disk" in msg
    assert not (lake / "runs").exists()
    monkeypatch.undo()
    _run("ingest", lot, "-c", lot / "cyclo.toml", "--lake", lake)
