"""The lake after a year of nights (issue 21), on real parquet files and real processes: the index of
committed runs, never a silent partial answer, no lost run under concurrent writers, replaced runs
kept and restorable, a SIGKILL at every step of a commit, object-store URLs refused."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake, LakeError
from pipelines.lake import catalog
from pipelines.lake.check import check_lake

REPO = Path(__file__).resolve().parents[1]
runner = CliRunner()


def cyclo(*args, code=0):
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code == code, (result.stdout, result.stderr)
    return result


def _env():
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    env.pop("CYCLO_LAKE", None)
    return env


def _one_line_error(stderr: str) -> str:
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert "Traceback" not in stderr, stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), stderr
    return lines[0]


def _runs(lake, *extra) -> tuple[list[str], str]:
    r = cyclo("query", "runs", "--lake", lake, "-f", "json", *extra)
    return sorted(row["run_id"] for row in json.loads(r.stdout)), r.stderr


def _index_matches_disk(root: Path) -> None:
    """The stored index lists exactly the committed run directories, each with its inode and files."""
    stored = catalog.read_index(root)
    assert stored is not None, "no index"
    table = stored[0]
    on_disk = {p.name.split("=", 1)[1]: p.stat().st_ino for p in (root / "runs").iterdir()
               if (p / "manifest.parquet").is_file()} if (root / "runs").is_dir() else {}
    assert dict(zip(table.column("run_id").to_pylist(), table.column("inode").to_pylist())) == on_disk
    for rid, files in zip(table.column("run_id").to_pylist(), table.column("files").to_pylist()):
        listed = sorted(f"{f['table']}/{f['name']}" for f in files)
        have = sorted(str(p.relative_to(root / "runs" / f"run_id={rid}"))
                      for p in (root / "runs" / f"run_id={rid}").glob("*/*.parquet"))
        assert listed == have, rid


@pytest.fixture(scope="module")
def base_lake(tmp_path_factory):
    """A sample run S (designs, samples) and two evaluations A, B of it (designs, results)."""
    lake = tmp_path_factory.mktemp("base") / "lake"
    cyclo("sample", "--samples", 40, "--seed", 4, "--run-id", "S", "--lake", lake)
    for run in ("A", "B"):
        cyclo("evaluate", "S", "--run-id", run, "--step-deg", 60, "--lake", lake)
    return lake


@pytest.fixture
def lake(base_lake, tmp_path):
    copy = tmp_path / "lake"
    shutil.copytree(base_lake, copy)  # new inodes (runs/ too): the copied index is re-checked at the first open
    assert sorted(Lake(copy).runs()["run_id"].to_list()) == ["A", "B", "S"]
    _index_matches_disk(copy)
    return copy


# -- 1. the index -------------------------------------------------------------------------------
def test_index__written_at_each_commit_and_matches_the_runs(lake):
    _index_matches_disk(lake)
    rows = Lake(lake).runs()
    assert sorted(rows["run_id"].to_list()) == ["A", "B", "S"]
    assert json.loads(rows.filter(rows["run_id"] == "A")["tables_json"][0]) == {"designs": 1, "results": 40}


def test_index__missing_or_torn_is_rebuilt_from_the_runs(lake):
    (lake / "_index.parquet").unlink()
    assert _runs(lake) == (["A", "B", "S"], "")
    _index_matches_disk(lake)  # the reader stored it again (the lock was free)
    (lake / "_index.parquet").write_bytes(b"PAR1 torn")
    assert _runs(lake) == (["A", "B", "S"], "")
    _index_matches_disk(lake)


def test_index__a_run_renamed_in_without_an_index_update_is_seen(lake):
    """The state a crash between a run's rename and the index update leaves: the run is not lost."""
    stale = (lake / "_index.parquet").read_bytes()
    cyclo("evaluate", "S", "--run-id", "C", "--step-deg", 60, "--lake", lake)
    (lake / "_index.parquet").write_bytes(stale)
    os.utime(lake / "runs", ns=(0, 0))  # even with runs/ looking unchanged ...
    (lake / "_staging" / "C.1.deadbeef.commit").write_text("C")  # ... the journal names the run
    ids = catalog.reconcile(lake).table.column("run_id").to_pylist()
    assert sorted(ids) == ["A", "B", "C", "S"]
    (lake / "_staging" / "C.1.deadbeef.commit").unlink()
    (lake / "_index.parquet").write_bytes(stale)  # and without the journal: runs/ changed
    assert _runs(lake)[0] == ["A", "B", "C", "S"]


def test_index__a_read_only_lake_is_read_without_writing(lake):
    (lake / "_index.parquet").unlink()
    os.chmod(lake, 0o555)
    try:
        if os.access(lake, os.W_OK):
            pytest.skip("running as a user who may write anyway")
        assert _runs(lake) == (["A", "B", "S"], "")
        assert not (lake / "_index.parquet").exists()
    finally:
        os.chmod(lake, 0o755)


# -- 2. never a silent partial answer -------------------------------------------------------------
TABLE_FILES = [("S", "samples"), ("S", "designs"), ("A", "designs"), ("A", "results")]


def _part(lake, run, table) -> Path:
    return lake / "runs" / f"run_id={run}" / table / "part-00000.parquet"


def _damage(lake, run, table, how) -> Path:
    part = _part(lake, run, table)
    if how == "deleted":
        part.unlink()
        return part
    if how == "extra":
        extra = part.with_name("part-00001.parquet")
        shutil.copy(part, extra)
        return extra
    if how == "truncated":
        data = part.read_bytes()
        part.write_bytes(data[: len(data) // 2])
        return part
    if how == "fewer rows":  # a valid parquet file, not the committed one
        t = pq.read_table(part)
        pq.write_table(t.slice(0, max(t.num_rows - 1, 0)), part)
        return part
    raise AssertionError(how)


@pytest.mark.parametrize("how", ["deleted", "extra", "truncated", "fewer rows"])
@pytest.mark.parametrize("run,table", TABLE_FILES)
def test_damaged_file__run_left_out_with_a_warning_naming_it_others_answer(lake, run, table, how):
    path = _damage(lake, run, table, how)
    ids, err = _runs(lake)
    assert ids == sorted({"A", "B", "S"} - {run})
    assert f"warning: run {run} is damaged" in err and str(path) in err, err
    r = cyclo("query", "reliability", "--lake", lake, "-f", "json")
    rel = json.loads(r.stdout)
    assert sorted(row["run_id"] for row in rel) == sorted({"A", "B"} - {run})
    assert all(row["n_samples"] == 40 for row in rel)
    assert f"run {run} is damaged" in r.stderr
    r = cyclo("query", "reliability", "-p", f"run_id={run}", "--lake", lake, code=2)
    assert f"run '{run}' is damaged" in _one_line_error(r.stderr) and str(path) in r.stderr
    with pytest.raises(LakeError, match="damaged"):
        Lake(lake).read(table, run)
    assert Lake(lake).read("results").height == (40 if run == "A" else 80)


@pytest.mark.parametrize("how", ["deleted", "truncated"])
def test_damaged_manifest__run_left_out_with_a_warning_naming_it(lake, how):
    manifest = lake / "runs" / "run_id=B" / "manifest.parquet"
    if how == "deleted":
        manifest.unlink()
    else:
        manifest.write_bytes(manifest.read_bytes()[:40])
    ids, err = _runs(lake)
    assert ids == ["A", "S"] and "warning: run B is damaged" in err and str(manifest) in err
    rel = json.loads(cyclo("query", "reliability", "--lake", lake, "-f", "json").stdout)
    assert [row["run_id"] for row in rel] == ["A"]


def test_damage_then_repair__the_index_follows(lake):
    _damage(lake, "A", "results", "truncated")
    cyclo("lake", "repair", "--lake", lake)
    assert _runs(lake) == (["B", "S"], "")
    _index_matches_disk(lake)


# -- 3. concurrent writers of one run id --------------------------------------------------------
_WRITER = textwrap.dedent("""
    import sys, time
    import pyarrow as pa
    from pipelines.lake import Lake, LakeError
    from pipelines.lake.schema import file_schema
    root, tag, start = sys.argv[1], sys.argv[2], float(sys.argv[3])
    lake = Lake(root)
    while time.time() < start:
        time.sleep(0.001)
    row = {f.name: [None] for f in file_schema("lots")}
    row["lot"] = [tag]
    try:
        with lake.run("sample", {"writer": tag}, seed=1, run_id="same") as w:
            w.write("lots", pa.table(row))
            time.sleep(0.2)
    except LakeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    print(tag)
""")


def test_concurrent_same_run_id__one_wins_the_other_exits_2_naming_it_20_times(tmp_path):
    script = tmp_path / "writer.py"
    script.write_text(_WRITER)
    outcomes = []
    for attempt in range(20):
        root = tmp_path / f"lake{attempt}"
        start = time.time() + 1.5
        procs = [subprocess.Popen([sys.executable, str(script), str(root), tag, str(start)], cwd=REPO, env=_env(),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for tag in "xy"]
        outs = [p.communicate(timeout=120) for p in procs]
        codes = [p.returncode for p in procs]
        lake = Lake(root)
        lots = lake.read("lots", "same")["lot"].to_list()
        kept = [rid for rid, _, _ in lake.history()]
        if sorted(codes) == [0, 2]:
            winner = outs[codes.index(0)][0].strip()
            loser = outs[codes.index(2)][1]
            assert "run same" in loser and "nothing was" in loser and "Traceback" not in loser, loser
            assert lots == [winner] and kept == []
            outcomes.append("refused")
        else:  # one after the other: the second replaced the first, which is kept in _history
            assert codes == [0, 0], outs
            assert len(lots) == 1 and kept == ["same"], (lots, kept)
            outcomes.append("replaced")
        _index_matches_disk(root)
        assert check_lake(lake) == []
    assert "refused" in outcomes, outcomes  # the writers did overlap


def test_concurrent_same_run_id__two_cyclo_processes(tmp_path):
    root = tmp_path / "lake"
    cmd = [sys.executable, "-m", "pipelines.cli", "sample", "--samples", "2000", "--run-id", "S", "--lake", str(root),
           "--json"]
    procs = [subprocess.Popen([*cmd, "--seed", str(seed)], cwd=REPO, env=_env(), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for seed in (1, 2)]
    outs = [p.communicate(timeout=300) for p in procs]
    codes = sorted(p.returncode for p in procs)
    lake = Lake(root)
    assert lake.runs()["run_id"].to_list() == ["S"]
    if codes == [0, 2]:
        err = next(e for (o, e), p in zip(outs, procs) if p.returncode == 2)
        assert "'S'" in _one_line_error(err)
        assert lake.history() == []
    else:
        assert codes == [0, 0] and [h[0] for h in lake.history()] == ["S"]


# -- 4. replaced runs kept, restored, collected ----------------------------------------------------
def test_replace_history_restore_round_trip(tmp_path):
    root = tmp_path / "lake"
    cyclo("sample", "--samples", 5, "--seed", 1, "--run-id", "S", "--lake", root)
    first = Lake(root).read("samples", "S")
    cyclo("sample", "--samples", 7, "--seed", 2, "--run-id", "S", "--lake", root)
    assert Lake(root).read("samples", "S").height == 7
    r = cyclo("query", "runs", "--history", "--lake", root, "-f", "json")
    kept = json.loads(r.stdout)
    assert [(k["run_id"], k["seed"], k["status"]) for k in kept] == [("S", 1, "replaced")] and kept[0]["replaced_utc"]
    assert "S" in cyclo("query", "runs", "--history", "--lake", root).stdout
    assert [row["seed"] for row in json.loads(cyclo("query", "runs", "--lake", root, "-f", "json").stdout)] == [2]
    cyclo("lake", "restore", "S", "--lake", root)
    assert Lake(root).read("samples", "S").equals(first)
    kept = json.loads(cyclo("query", "runs", "--history", "--lake", root, "-f", "json").stdout)
    assert [(k["run_id"], k["seed"]) for k in kept] == [("S", 2)]  # the restore can be undone
    _index_matches_disk(root)
    assert check_lake(Lake(root)) == []
    r = cyclo("lake", "restore", "nope", "--lake", root, code=2)
    assert "nope" in _one_line_error(r.stderr)
    r = cyclo("lake", "gc", "--lake", root, "--json")
    assert json.loads(r.stdout) == []  # replaced today: kept for 30 days
    r = cyclo("lake", "gc", "--lake", root, "--keep-days", 0, "--json")
    assert len(json.loads(r.stdout)) == 1 and Lake(root).history() == []
    assert json.loads(cyclo("query", "runs", "--history", "--lake", root, "-f", "json").stdout) == []


def test_gc__keep_replaced_days_from_the_config(tmp_path):
    root = tmp_path / "lake"
    for seed in (1, 2):
        cyclo("sample", "--samples", 3, "--seed", seed, "--run-id", "S", "--lake", root)
    (tmp_path / "c.toml").write_text("[lake]\nkeep_replaced_days = 0\n")
    assert len(json.loads(cyclo("lake", "gc", "--lake", root, "-c", tmp_path / "c.toml", "--json").stdout)) == 1
    (tmp_path / "bad.toml").write_text("[lake]\nkeep_replaced_days = -1\n")
    r = cyclo("lake", "gc", "--lake", root, "-c", tmp_path / "bad.toml", code=2)
    assert "keep_replaced_days" in _one_line_error(r.stderr)


# -- crash at every step of a commit ---------------------------------------------------------------
STEPS = ["tables written", "manifest written", "journal written", "old run moved to history",
         "run renamed into place", "index written"]
_CRASH = textwrap.dedent("""
    import os, signal, sys
    import pyarrow as pa
    from pipelines.lake import Lake, store
    from pipelines.lake.schema import file_schema
    root, step = sys.argv[1], sys.argv[2]
    def die(name):
        if name == step:
            os.kill(os.getpid(), signal.SIGKILL)
    store._step = die
    row = {f.name: [None] for f in file_schema("lots")}
    row["lot"] = ["new"]
    with Lake(root).run("sample", {"v": "new"}, seed=1, run_id="victim") as w:
        w.write("lots", pa.table(row))
""")


def _lots_run(lake: Lake, run_id: str, lot: str) -> None:
    from pipelines.lake.schema import file_schema

    row = {f.name: [None] for f in file_schema("lots")}
    row["lot"] = [lot]
    with lake.run("sample", {"v": lot}, seed=1, run_id=run_id) as w:
        w.write("lots", pa.table(row))


@pytest.mark.parametrize("step", STEPS)
def test_sigkill_at_every_step_of_a_commit__index_and_runs_consistent_after_the_next_command(tmp_path, step):
    root = tmp_path / "lake"
    lake = Lake(root)
    _lots_run(lake, "victim", "old")
    _lots_run(lake, "other", "other")
    script = tmp_path / "crash.py"
    script.write_text(_CRASH)
    proc = subprocess.run([sys.executable, str(script), str(root), step], cwd=REPO, env=_env(), capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    journaled = STEPS.index(step) >= STEPS.index("journal written")
    # a reader first (no lock taken): a whole run, old or new, never a mix, never missing
    reader = Lake(root)
    assert sorted(reader.runs()["run_id"].to_list()) == ["other", "victim"]
    seen = reader.read("lots", "victim")["lot"].to_list()
    assert seen in (["old"], ["new"])
    if STEPS.index(step) >= STEPS.index("run renamed into place"):
        assert seen == ["new"]
    # then the next command that writes
    _lots_run(Lake(root), "next", "next")
    after = Lake(root)
    assert after.read("lots", "victim")["lot"].to_list() == (["new"] if journaled else ["old"])
    assert sorted(after.runs()["run_id"].to_list()) == ["next", "other", "victim"]
    _index_matches_disk(root)
    assert check_lake(after) == []
    kept = [(rid, pq.read_table(d / "lots" / "part-00000.parquet").column("lot").to_pylist()) for rid, _, d in after.history()]
    assert kept == ([("victim", ["old"])] if journaled else [])


# -- 6. object storage -----------------------------------------------------------------------------
@pytest.mark.parametrize("args", [["query", "runs"], ["sample", "--samples", "2"], ["lake", "check"],
                                  ["lake", "gc"], ["evaluate", "S"], ["report", "S", "--out", "out"]])
@pytest.mark.parametrize("url", ["s3://bucket/x", "gs://b/lake", "az://c/l", "file:///tmp/l"])
def test_object_store_lake__refused_in_one_line_creating_nothing(tmp_path, monkeypatch, args, url):
    monkeypatch.chdir(tmp_path)
    r = cyclo(*args, "--lake", url, code=2)
    assert "object storage is not supported yet; use a local or network directory" in _one_line_error(r.stderr)
    assert list(tmp_path.iterdir()) == []


def test_object_store_lake__from_cyclo_lake_too(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("CYCLO_LAKE", "s3://bucket/x")
    r = cyclo("query", "runs", code=2)
    assert "object storage is not supported yet" in _one_line_error(r.stderr)
    assert list(tmp_path.iterdir()) == []


# -- 5. idempotent reruns --------------------------------------------------------------------------
def test_optimize_rerun__same_config_and_seed_is_a_no_op_naming_the_run_unless_replace(tmp_path):
    from test_optimize_cli import TINY

    root = tmp_path / "lake"
    first = json.loads(cyclo("optimize", *TINY, "--lake", root, "--json").stdout)
    again = runner.invoke(app, ["optimize", *map(str, TINY), "--lake", str(root), "--json"])
    assert json.loads(again.stdout)["run_id"] == first["run_id"]
    assert json.loads(again.stdout)["status"] == "already_committed"
    text = runner.invoke(app, ["optimize", *map(str, TINY), "--lake", str(root)]).stdout
    assert first["run_id"] in text and "nothing was run or written" in text
    assert Lake(root).runs(kind="optimize")["run_id"].to_list() == [first["run_id"]]
    other_seed = [*map(str, TINY), "--seed", "12345"]
    runner.invoke(app, ["optimize", *other_seed, "--lake", str(root), "--json"])
    assert Lake(root).runs(kind="optimize").height == 2  # another seed: another run
    runner.invoke(app, ["optimize", *map(str, TINY), "--lake", str(root), "--json", "--replace"])
    assert Lake(root).runs(kind="optimize").height == 3


def test_identical_run__by_kind_parameters_and_seed(tmp_path):
    lake = Lake(tmp_path)
    _lots_run(lake, "a", "x")
    assert lake.identical_run("sample", {"v": "x"}, 1) == "a"
    assert lake.identical_run("sample", {"v": "x"}, 2) is None
    assert lake.identical_run("sample", {"v": "y"}, 1) is None
    assert lake.identical_run("evaluate", {"v": "x"}, 1) is None
    _damage(tmp_path, "a", "lots", "truncated")
    assert lake.identical_run("sample", {"v": "x"}, 1) is None  # a damaged run is no earlier result
