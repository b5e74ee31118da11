"""Run ids are taken exactly or refused (issue 23.1): a trailing newline once overwrote any run.

``re.match`` with ``$`` admits ``"ing1\\n"``; the conflict checks then compared ``"ing1\\n"`` with ``"ing1"``
and the commit journal's ``.strip()`` renamed the staged run onto ``runs/run_id=ing1``.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipelines.lake import Lake, LakeError
from pipelines.lake.store import check_run_id

REPO = Path(__file__).resolve().parents[1]
CSV_LOT = REPO / "data" / "examples" / "inspection" / "csv"
ALLOWED = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-")


def _cyclo(*args, lake: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pipelines.cli", *map(str, args), "--lake", str(lake)],
                          capture_output=True, text=True, cwd=REPO, timeout=600)


def _valid(run_id: str) -> bool:
    return 1 <= len(run_id) <= 128 and run_id[0].isascii() and run_id[0].isalnum() and set(run_id) <= ALLOWED


@settings(max_examples=400, deadline=None)
@given(st.one_of(st.text(max_size=140),
                 st.from_regex(r"[A-Za-z0-9][A-Za-z0-9._-]{0,127}", fullmatch=True).flatmap(
                     lambda s: st.sampled_from([s, s + "\n", s + "\r\n", " " + s, s + " ", s + "\x00"]))))
def test_check_run_id__refuses_or_returns_the_identical_string(run_id):
    if _valid(run_id):
        assert check_run_id(run_id) == run_id
    else:
        with pytest.raises(LakeError, match="run id"):
            check_run_id(run_id)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(suffix=st.sampled_from(["", "\n", "\r\n", " ", "\t", "\x00", "/", "\n\n"]),
       stem=st.from_regex(r"[A-Za-z0-9][A-Za-z0-9._-]{0,20}", fullmatch=True))
def test_commit_under_an_odd_id__never_touches_the_run_of_the_stripped_id(tmp_path_factory, stem, suffix):
    lake = Lake(tmp_path_factory.mktemp("lake"))
    with lake.run("sample", {"v": 1}, run_id=stem):
        pass
    odd = stem + suffix
    if suffix:
        with pytest.raises(LakeError, match="run id"):
            with lake.run("sample", {"v": 2}, run_id=odd):
                pass
    else:  # the same id: an allowed replacement, round-tripping exactly
        with lake.run("sample", {"v": 1}, run_id=odd):
            pass
    assert lake.runs()["run_id"].to_list() == [stem]
    assert '"v":1' in lake.runs()["parameters_json"][0]


def test_a_journal_naming_an_odd_id_is_not_rolled_onto_another_run(tmp_path):
    lake = Lake(tmp_path)
    with lake.run("sample", {"v": 1}, run_id="ing1"):
        pass
    staged = tmp_path / "_staging" / "x.1.deadbeef"
    staged.mkdir(parents=True)
    (staged.parent / (staged.name + ".commit")).write_text("ing1\n")
    with pytest.raises(LakeError, match="run id"):
        lake.recover()
    assert lake.has_run("ing1") and staged.is_dir()  # nothing renamed, nothing deleted


@pytest.mark.parametrize("command", ["evaluate", "ingest"])
def test_cli_run_id_with_a_trailing_newline__exit_2_and_the_other_run_is_intact(tmp_path, command):
    lake = tmp_path / "lake"
    r = _cyclo("ingest", CSV_LOT, "-c", CSV_LOT / "cyclo.toml", "--run-id", "ing1", "--json", lake=lake)
    assert r.returncode == 0, r.stderr
    before = Lake(lake).runs()
    if command == "evaluate":
        r = _cyclo("evaluate", "ing1", "--run-id", "ing1\n", "--step-deg", "30", lake=lake)
    else:
        r = _cyclo("ingest", CSV_LOT, "-c", CSV_LOT / "cyclo.toml", "--force", "--run-id", "ing1\n", lake=lake)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.startswith("error: --run-id: run id 'ing1\\n'") and "Traceback" not in r.stderr
    after = Lake(lake).runs()
    assert after["run_id"].to_list() == before["run_id"].to_list() == ["ing1"]
    assert after["created_at_utc"].to_list() == before["created_at_utc"].to_list()
    assert Lake(lake).read("samples", "ing1").height == 20
