"""Lake integrity on real parquet, real DuckDB and real `cyclo` processes: no run destroyed by a run id,
no lot ingested twice (also by two processes at once or in another form), no staging left by a write
error, no silent empty answer for a mistyped lake or run, and one damaged file never takes the lake down."""
from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake, LakeError
from pipelines.jobs.ingest.source import iter_physical_lines, physical_lines
from pipelines.lake import store
from test_ingest_sets import known_errors, replace_cell, write_set

REPO = Path(__file__).resolve().parents[1]
runner = CliRunner()


def cyclo(*args, code=0):
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code == code, (result.stdout, result.stderr)
    return result


def cyclo_json(*args):
    return json.loads(cyclo(*args, "--json").stdout)


def _env():
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    env.pop("CYCLO_LAKE", None)
    return env


def cyclo_process(*args, cwd=None) -> subprocess.Popen:
    """A real `cyclo` process (stdout and stderr piped)."""
    return subprocess.Popen([sys.executable, "-m", "pipelines.cli", *map(str, args)], cwd=cwd or REPO, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _one_line_error(stderr: str) -> str:
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert "Traceback" not in stderr, stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), stderr
    return lines[0]


@pytest.fixture
def lot(tmp_path):
    d = tmp_path / "lot"
    write_set(d, known_errors(3, seed=29))
    return d


def _ingest(lot: Path, lake: Path, *extra):
    return cyclo_json("ingest", lot, "-c", lot / "cyclo.toml", "--lake", lake, *extra)


# -- 1. a run id never destroys another run ----------------------------------------------------------
def test_run_id__a_command_never_overwrites_its_own_input(tmp_path, lot):
    lake_root = tmp_path / "lake"
    run = _ingest(lot, lake_root)["run_id"]
    before = Lake(lake_root).read("inspections", run).height
    for extra in ((), ("--replace",)):
        r = cyclo("evaluate", run, "--run-id", run, "--lake", lake_root, *extra, code=2)
        assert f"run {run}" in r.stderr and "its own input" in r.stderr
    lake = Lake(lake_root)
    assert lake.run_info(run)["kind"] == "ingest" and lake.read("inspections", run).height == before


def test_run_id__another_kind_is_replaced_only_with_replace(tmp_path, lot):
    lake_root = tmp_path / "lake"
    run = _ingest(lot, lake_root)["run_id"]
    r = cyclo("sample", "--samples", 4, "--run-id", run, "--lake", lake_root, code=2)
    assert f"run {run} (kind ingest)" in r.stderr and "this sample run" in r.stderr and "--replace" in r.stderr
    assert Lake(lake_root).run_info(run)["kind"] == "ingest"
    cyclo("sample", "--samples", 4, "--run-id", run, "--lake", lake_root, "--replace")
    assert Lake(lake_root).run_info(run)["kind"] == "sample"


def test_run_id__a_run_others_derive_from_is_kept_a_same_kind_leaf_is_replaced(tmp_path):
    lake_root = tmp_path / "lake"
    cyclo("sample", "--samples", 6, "--seed", 1, "--run-id", "S", "--lake", lake_root)
    cyclo("evaluate", "S", "--run-id", "E", "--step-deg", 60, "--lake", lake_root)
    r = cyclo("sample", "--samples", 6, "--seed", 2, "--run-id", "S", "--lake", lake_root, code=2)
    assert "run S is the input of run(s) E" in r.stderr
    assert Lake(lake_root).run_info("S")["seed"] == 1
    again = cyclo_json("evaluate", "S", "--run-id", "E", "--step-deg", 30, "--lake", lake_root)  # a leaf: replaced
    assert again["run_id"] == "E" and Lake(lake_root).run_info("E")["parameters"]["step_deg"] == 30


# -- 2. concurrent commands -------------------------------------------------------------------------
def test_concurrent_ingests__two_processes_commit_the_lot_once(tmp_path, lot):
    for attempt in range(3):
        lake_root = tmp_path / f"lake{attempt}"
        procs = [cyclo_process("ingest", lot, "-c", lot / "cyclo.toml", "--lake", lake_root, "--json")
                 for _ in range(2)]
        outs = [p.communicate(timeout=180) for p in procs]
        assert [p.returncode for p in procs] == [0, 0], outs
        summaries = [json.loads(o) for o, _ in outs]
        assert sorted(s["status"] for s in summaries) == ["already_ingested", "ingested"], summaries
        assert summaries[0]["run_id"] == summaries[1]["run_id"]
        assert Lake(lake_root).runs(kind="ingest")["run_id"].to_list() == [summaries[0]["run_id"]]


def test_concurrent_samples__two_processes_get_two_runs(tmp_path):
    lake_root = tmp_path / "lake"
    for _ in range(2):
        procs = [cyclo_process("sample", "--samples", 5, "--lake", lake_root, "--json") for _ in range(2)]
        outs = [p.communicate(timeout=180) for p in procs]
        assert [p.returncode for p in procs] == [0, 0], outs
    assert Lake(lake_root).runs(kind="sample").height == 4


def test_run_ids__two_runs_in_one_millisecond_get_two_ids(tmp_path, monkeypatch):
    frozen = datetime(2026, 1, 2, 3, 4, 5, 6000, tzinfo=timezone.utc)

    class Clock(datetime):
        @classmethod
        def now(cls, tz=None):
            return frozen

    monkeypatch.setattr(store, "datetime", Clock)
    lake = Lake(tmp_path)
    with lake.run("sample", {"same": 1}) as a, lake.run("sample", {"same": 1}) as b:
        pass
    assert a.run_id != b.run_id and a.run_id.startswith("sample-20260102T030405006-")
    assert sorted(lake.runs()["run_id"]) == sorted([a.run_id, b.run_id])


# -- 3. re-ingest detected on the normalised content --------------------------------------------------
def _crlf_bom(d: Path) -> None:
    for p in d.glob("*.csv"):
        p.write_bytes(b"\xef\xbb\xbf" + p.read_bytes().replace(b"\n", b"\r\n"))


def _padded(d: Path) -> None:
    """Hole numbers as 01, 02, ... and a space after every serial."""
    rings = d / "rings.csv"
    lines = rings.read_text().splitlines()
    out = []
    for line in lines:
        cells = line.split(",")
        if not line.startswith("#") and cells[1].isdigit():
            cells[0], cells[1] = cells[0] + " ", f"{int(cells[1]):02d}"
        out.append(",".join(cells))
    rings.write_text("\n".join(out) + "\n")
    pins = d / "pins.csv"
    pins.write_text("\n".join(ln if ln.startswith(("#", "pin_serial")) else ln.replace(",", " ,", 1)
                              for ln in pins.read_text().splitlines()) + "\n")


@pytest.mark.parametrize("form", ["crlf_bom", "padded", "inches"])
def test_reingest__the_same_lot_in_another_form_is_a_no_op(tmp_path, form):
    err = known_errors(3, seed=29)
    write_set(tmp_path / "mm", err)
    first = _ingest(tmp_path / "mm", tmp_path / "lake")
    other = tmp_path / form
    write_set(other, err, length_unit="in" if form == "inches" else "mm")
    {"crlf_bom": _crlf_bom, "padded": _padded, "inches": lambda d: None}[form](other)
    assert (other / "rings.csv").read_bytes() != (tmp_path / "mm" / "rings.csv").read_bytes()
    again = _ingest(other, tmp_path / "lake")
    assert again["status"] == "already_ingested" and again["run_id"] == first["run_id"]
    assert again["input_sha256"] == first["input_sha256"]
    assert Lake(tmp_path / "lake").runs(kind="ingest").height == 1


def test_reingest__serials_of_another_input_are_refused_unless_force(tmp_path, lot):
    first = _ingest(lot, tmp_path / "lake")
    replace_cell(lot / "pins.csv", "P-001-03", "diameter_mm", "6.0004")  # the lot re-measured, or edited
    r = cyclo("ingest", lot, "-c", lot / "cyclo.toml", "--lake", tmp_path / "lake", code=2)
    line = _one_line_error(r.stderr)
    assert "G-000, G-001, G-002" in line and first["run_id"] in line and "--force" in line
    assert Lake(tmp_path / "lake").runs(kind="ingest").height == 1
    forced = _ingest(lot, tmp_path / "lake", "--force")
    assert forced["status"] == "ingested" and Lake(tmp_path / "lake").runs(kind="ingest").height == 2


# -- 4 and 10. write errors: one line, no staging left ------------------------------------------------
def test_write_error__file_size_limit_gives_one_line_and_leaves_no_staging(tmp_path):
    lake_root = tmp_path / "lake"
    proc = subprocess.run(["bash", "-c", f'ulimit -f 64; exec "{sys.executable}" -m pipelines.cli sample '
                                         f'--samples 20000 --lake "{lake_root}" --json'],
                          cwd=REPO, env=_env(), capture_output=True, text=True, timeout=180)
    assert proc.returncode == 2, proc.stderr
    line = _one_line_error(proc.stderr)
    assert "File too large" in line and str(lake_root / "_staging") in line and "ulimit -f" in line
    assert list((lake_root / "_staging").iterdir()) == [] and not (lake_root / "runs").exists()


def test_write_error__a_close_that_fails_again_still_removes_the_staging(tmp_path, monkeypatch):
    real_close = pq.ParquetWriter.close

    def full(self, *args, **kwargs):  # every close fails to write the footer, the cleanup's too
        real_close(self, *args, **kwargs)
        raise OSError(errno.EFBIG, "File too large")

    monkeypatch.setattr(pq.ParquetWriter, "close", full)
    lake = Lake(tmp_path)
    with pytest.raises(LakeError, match="File too large.*ulimit -f"):
        with lake.run("sample", {}) as run:
            run.write("designs", _designs())
    assert list((tmp_path / "_staging").iterdir()) == [] and lake.runs().height == 0


def _designs():
    from engine.geometry import Design, Modification
    from pipelines.lake.convert import design_to_table

    return design_to_table(Design(10, 30.0, 3.0, 1.1), Modification(0.0, 0.0), None, None, None)


def test_read_only_lake__one_line_error_naming_the_lock(tmp_path, monkeypatch):
    cyclo("sample", "--samples", 3, "--lake", tmp_path / "lake")
    real_open = open

    def read_only(path, *args, **kwargs):
        if str(path).endswith("_lock"):
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(store, "open", read_only, raising=False)
    r = cyclo("sample", "--samples", 3, "--lake", tmp_path / "lake", code=2)
    assert str(tmp_path / "lake" / "_lock") in _one_line_error(r.stderr) and "read-only" in r.stderr


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores file permissions")
def test_read_only_lake__real_permissions(tmp_path):
    cyclo("sample", "--samples", 3, "--lake", tmp_path / "lake")
    (tmp_path / "lake" / "_lock").chmod(0o444)
    try:
        r = cyclo("sample", "--samples", 3, "--lake", tmp_path / "lake", code=2)
        assert "_lock" in _one_line_error(r.stderr)
    finally:
        (tmp_path / "lake" / "_lock").chmod(0o644)


def test_bad_paths_and_values__one_line_errors_exit_2(tmp_path, lot):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    r = cyclo("sample", "--samples", 3, "--lake", a_file, code=2)
    assert f"lake {a_file}: is a file" in _one_line_error(r.stderr)
    r = cyclo("sample", "-c", tmp_path, "--lake", tmp_path / "lake", code=2)
    assert f"{tmp_path}: is a directory, not a config file" in _one_line_error(r.stderr)
    for bad in ("inf", "1e999"):
        r = cyclo("ingest", lot, "-c", lot / "cyclo.toml", "--max-deviation-mm", bad, "--lake", tmp_path / "lake",
                  code=2)
        assert "--max-deviation-mm" in _one_line_error(r.stderr)
    assert not (tmp_path / "lake").exists()


# -- 7. a mistyped lake or run id is an error ---------------------------------------------------------
def test_missing_lake_file_lake_and_unknown_run__exit_2_and_nothing_created(tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for lake, says in ((tmp_path / "does" / "not" / "exist", "no such directory"), (a_file, "is a file"),
                       (tmp_path, "not a cyclo lake")):
        r = cyclo("query", "runs", "--lake", lake, code=2)
        assert says in _one_line_error(r.stderr) and str(lake) in r.stderr
    assert not (tmp_path / "does").exists()
    empty_dir = tmp_path / "elsewhere"  # run from a directory without data/lake
    empty_dir.mkdir()
    proc = cyclo_process("query", "runs", cwd=empty_dir)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2 and "lake data/lake: no such directory" in _one_line_error(err)
    assert not (empty_dir / "data").exists()
    lake = tmp_path / "lake"
    cyclo("sample", "--samples", 3, "--lake", lake)
    r = cyclo("query", "reliability", "-p", "run_id=nope", "--lake", lake, code=2)
    assert "run 'nope' is not in the lake" in _one_line_error(r.stderr)
    r = cyclo("report", "nope", "--lake", lake, "--out", tmp_path / "out", code=2)
    assert "'nope'" in _one_line_error(r.stderr)


# -- 8. one bad file must not take the lake down ------------------------------------------------------
@pytest.fixture
def two_evaluations(tmp_path):
    lake = tmp_path / "lake"
    cyclo("sample", "--samples", 200, "--seed", 4, "--run-id", "S", "--lake", lake)
    for run in ("A", "B"):
        cyclo("evaluate", "S", "--run-id", run, "--step-deg", 60, "--lake", lake)
    return lake


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def test_truncated_results_of_one_run__queries_and_report_of_another_work_with_a_warning(two_evaluations, tmp_path):
    lake = two_evaluations
    _truncate(next((lake / "runs" / "run_id=A" / "results").glob("*.parquet")))
    r = cyclo("query", "runs", "--lake", lake, "-f", "json")
    assert sorted(row["run_id"] for row in json.loads(r.stdout)) == ["B", "S"]
    assert "warning: run A is damaged" in r.stderr and "results/part-00000.parquet" in r.stderr
    rel = json.loads(cyclo("query", "reliability", "-p", "run_id=B", "--lake", lake, "-f", "json").stdout)
    assert [row["n_samples"] for row in rel] == [200]
    cyclo("report", "B", "--lake", lake, "--out", tmp_path / "out")
    r = cyclo("query", "reliability", "-p", "run_id=A", "--lake", lake, code=2)
    assert "run 'A' is damaged" in _one_line_error(r.stderr)


def test_damaged_manifest__is_named(two_evaluations):
    lake = two_evaluations
    manifest = lake / "runs" / "run_id=B" / "manifest.parquet"
    manifest.write_bytes(b"PAR1 not really")
    r = cyclo("query", "runs", "--lake", lake, "-f", "json")
    assert sorted(row["run_id"] for row in json.loads(r.stdout)) == ["A", "S"] and str(manifest) in r.stderr
    with pytest.raises(LakeError, match=str(manifest)):
        Lake(lake).run_info("B")


def test_damaged_samples_file__evaluate_says_one_line(two_evaluations):
    lake = two_evaluations
    part = next((lake / "runs" / "run_id=S" / "samples").glob("*.parquet"))
    data = bytearray(part.read_bytes())
    data[200:4200] = b"\xff" * 4000  # the column chunks, not the footer: only decoding finds it
    part.write_bytes(bytes(data))
    proc = cyclo_process("evaluate", "S", "--lake", lake, "--step-deg", 60, "--json")
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 2
    line = _one_line_error(err)
    assert str(part) in line and "lake check" in line
    assert list((lake / "_staging").iterdir()) == []
    from pipelines.lake.check import check_lake

    kinds = {f.kind for f in check_lake(Lake(lake))}
    assert kinds == {"damaged"}


def test_lake_check_lists_damaged_inconsistent_and_leftovers_and_repair_quarantines_them(two_evaluations):
    lake = two_evaluations
    _truncate(next((lake / "runs" / "run_id=A" / "results").glob("*.parquet")))
    next((lake / "runs" / "run_id=B" / "results").glob("*.parquet")).unlink()  # manifest says 200 rows
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    leftover = lake / "_staging" / f"X.{dead.stdout.strip()}.deadbeef"
    (leftover / "samples").mkdir(parents=True)
    (leftover / "samples" / "part-00000.parquet").write_bytes(b"half a file")
    (leftover / "_writer.json").write_text(json.dumps({"pid": int(dead.stdout), "host": os.uname().nodename}))
    r = cyclo("lake", "check", "--lake", lake, code=1)
    assert "damaged: run A:" in r.stdout and "inconsistent: run B:" in r.stdout and "leftover" in r.stdout
    assert str(leftover) in r.stdout
    files_before = sorted(p.name for p in lake.rglob("*") if p.is_file() and "_lock" not in p.name)
    moves = cyclo_json("lake", "repair", "--lake", lake)
    moved = {Path(m["from"]).name for m in moves}
    assert moved == {"run_id=A", "run_id=B", leftover.name}
    files_after = sorted(p.name for p in lake.rglob("*") if p.is_file() and "_lock" not in p.name)
    assert files_after == files_before  # moved, never deleted
    assert all(Path(m["to"]).is_relative_to(lake / "_quarantine") and Path(m["to"]).exists() for m in moves)
    r = cyclo("lake", "check", "--lake", lake)
    assert "every run readable" in r.stdout
    r = cyclo("query", "runs", "--lake", lake, "-f", "json")
    assert [row["run_id"] for row in json.loads(r.stdout)] == ["S"] and "warning" not in r.stderr


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="ab \r\n\t#", max_size=40))
def test_physical_lines__one_at_a_time_equals_the_list(text):
    assert list(iter_physical_lines(text)) == physical_lines(text)


def test_ingest_too_large_for_the_memory__refused_before_reading(tmp_path, lot, monkeypatch):
    from pipelines.jobs.ingest import budget

    need = sum(p.stat().st_size for p in lot.glob("*.csv")) * budget.BYTES_PER_INPUT_BYTE
    monkeypatch.setattr(budget, "available_bytes", lambda: need // 2)
    r = cyclo("ingest", lot, "-c", lot / "cyclo.toml", "--lake", tmp_path / "lake", code=2)
    assert "GiB of memory" in r.stderr and str(lot / "assemblies.csv") in r.stderr
    monkeypatch.setattr(budget, "available_bytes", lambda: need * 2)
    assert cyclo_json("ingest", lot, "-c", lot / "cyclo.toml", "--lake", tmp_path / "lake")["status"] == "ingested"
