"""cyclo nightly: every stage recorded, unchanged stages skipped, a failed stage stops the chain."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake

runner = CliRunner()
EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples"
CONFIG = """
[sampling]
seed = 3
[optimize]
evaluations = 30
max_failure_rate = 0.1
samples = 40
[optimize_bounds]
D_A = [0.01, 0.02]
Fp = [0.01, 0.02]
[verify]
samples = "auto"
[nightly]
inspection = {lots}
report_dir = "{reports}"
"""


def nightly(config: Path, lake: Path, *extra, code=0) -> dict:
    result = runner.invoke(app, ["nightly", "--config", str(config), "--lake", str(lake), "--json", *map(str, extra)])
    assert result.exit_code == code, (result.stdout, result.stderr)
    return json.loads(result.stdout), result.stderr


def statuses(summary) -> list[tuple[str, str]]:
    return [(r["stage"] + (f" {r['lot']}" if r["lot"] else ""), r["status"]) for r in summary["stages"]]


@pytest.fixture()
def site(tmp_path):
    shutil.copytree(EXAMPLES / "inspection" / "csv", tmp_path / "lotA")
    shutil.copytree(EXAMPLES / "inspection" / "aqdef", tmp_path / "lotB")

    def write(lots):
        path = tmp_path / "nightly.toml"
        path.write_text(CONFIG.format(lots=json.dumps(lots), reports=tmp_path / "reports"))
        return path

    return tmp_path, write


def test_nightly__runs_every_stage_then_skips_them_all(site):
    root, write = site
    config, lake = write(["lotA"]), root / "lake"
    first, _ = nightly(config, lake)
    assert all(s == "ran" for _, s in statuses(first))
    assert [n for n, _ in statuses(first)] == ["ingest lotA", "evaluate lotA", "reliability lotA", "optimize",
                                               "verify", "report"]
    second, _ = nightly(config, lake)
    assert all(s == "skipped" for _, s in statuses(second))
    assert [r["output_run_id"] for r in second["stages"]] == [r["output_run_id"] for r in first["stages"]]
    kinds = Lake(lake).runs()["kind"].to_list()
    assert kinds.count("nightly") == 2 and kinds.count("optimize") == 1 and kinds.count("ingest") == 1
    stages = Lake(lake).read("nightly_stages")
    assert stages.height == 12 and set(stages["status"]) == {"ran", "skipped"}
    assert Path(first["stages"][-1]["summary"]["pages"][0]).is_file()

    # a new lot and a bigger budget: only what depends on them runs again
    third, _ = nightly(write(["lotA", "lotB"]), lake, "--set", "optimize.evaluations=35")
    assert statuses(third) == [("ingest lotA", "skipped"), ("evaluate lotA", "skipped"),
                               ("reliability lotA", "skipped"), ("ingest lotB", "ran"), ("evaluate lotB", "ran"),
                               ("reliability lotB", "ran"), ("optimize", "ran"), ("verify", "ran"), ("report", "ran")]


def test_nightly__failed_stage_stops_the_chain_and_keeps_earlier_runs(site):
    root, write = site
    shutil.copytree(root / "lotA", root / "broken")
    pins = root / "broken" / "pins.csv"
    lines = pins.read_text().splitlines()
    lines[1] = ",".join(["not-a-number" if i == len(lines[1].split(",")) - 1 else c
                         for i, c in enumerate(lines[1].split(","))])
    pins.write_text("\n".join(lines) + "\n")
    lake = root / "lake"
    summary, stderr = nightly(write(["lotA", "broken"]), lake, code=2)
    assert statuses(summary)[:3] == [("ingest lotA", "ran"), ("evaluate lotA", "ran"), ("reliability lotA", "ran")]
    assert statuses(summary)[3] == ("ingest broken", "failed")
    assert len(summary["stages"]) == 4  # nothing after the failure
    assert "stage ingest (broken) failed" in stderr and "pins.csv" in stderr
    assert "Earlier stages are committed" in stderr
    runs = Lake(lake).runs()
    assert sorted(runs["kind"].to_list()) == ["evaluate", "ingest", "nightly"]
    recorded = Lake(lake).read("nightly_stages", summary["run_id"])
    assert recorded["status"].to_list() == ["ran", "ran", "ran", "failed"]


def test_nightly__bad_config_is_exit_2_before_any_stage(site):
    root, write = site
    config = write(["lotA"])
    config.write_text(config.read_text() + "\n[optimize_weights]\nA_A = -1\n")
    result = runner.invoke(app, ["nightly", "--config", str(config), "--lake", str(root / "lake")])
    assert result.exit_code == 2
    assert "[optimize_weights] A_A" in result.stderr
    assert not (root / "lake").exists()


def test_nightly__reuses_an_optimize_run_of_the_same_problem(site):
    from pipelines.settings.config import load_config
    from pipelines.jobs.optimize.config import optimize_config
    from pipelines.jobs.optimize.runner import optimize

    root, write = site
    config, lake = write([]), root / "lake"
    earlier = optimize(optimize_config(load_config(config)), Lake(lake))
    summary, _ = nightly(config, lake)
    assert statuses(summary) == [("optimize", "skipped"), ("verify", "ran"), ("report", "ran")]
    assert summary["stages"][0]["output_run_id"] == earlier.run_id


def test_nightly__verify_stage_is_a_fresh_verification_of_its_own_and_prints_the_verdict_last(site):
    root, write = site
    config, lake = write([]), root / "lake"
    result = runner.invoke(app, ["nightly", "--config", str(config), "--lake", str(lake)])
    assert result.exit_code == 0, (result.stdout, result.stderr)
    assert result.stdout.splitlines()[-1] == "verdict: PASS"
    # the optimize stage says where f went from the optimum and the stream's size and why
    stage = next(x for x in result.stdout.splitlines() if "recommendation f = " in x and "optimum f = " in x)
    assert "repair step" in stage and "stream of N = " in stage, stage
    the_lake = Lake(lake)
    verify_runs = the_lake.runs(kind="verify")["run_id"].to_list()
    assert len(verify_runs) == 1  # its own run, not the optimisation's check restated
    row = the_lake.read("optimize_verifications", verify_runs[0]).row(0, named=True)
    opt = the_lake.runs(kind="optimize")["run_id"][0]
    own = the_lake.read("optimize_verifications", opt)
    assert row["optimize_run_id"] == opt and row["attempt"] >= 1000
    assert row["seed"] not in set(own["seed"].to_list())  # a new stream
    assert (row["plan_samples"], row["acceptance_number"]) == (326, 21)  # Pc 0.1, default risks, β over 3 attempts
    # unchanged: the recorded verification is reused, nothing is redrawn
    again = runner.invoke(app, ["nightly", "--config", str(config), "--lake", str(lake)])
    assert again.exit_code == 0 and again.stdout.splitlines()[-1] == "verdict: PASS"
    assert Lake(lake).runs(kind="verify").height == 1


def test_nightly__recommendation_failing_its_fresh_verification_is_exit_3_with_verdict_fail_last(site):
    root, write = site
    config = write([])
    # the optimisation does not verify; the gate's plan demands LTPD 0.005 of a design chosen for Pc 0.1
    config.write_text(config.read_text().replace("[verify]\n", "[verify]\nmax_failure_rate = 0.005\n")
                      .replace("[optimize]\n", "[optimize]\nverify = false\n"))
    lake = root / "lake"
    result = runner.invoke(app, ["nightly", "--config", str(config), "--lake", str(lake)])
    assert result.exit_code == 3, (result.stdout, result.stderr)
    assert result.stdout.splitlines()[-1] == "verdict: FAIL"
    assert "stage verify failed" in result.stderr and "failed its fresh verification" in result.stderr
    v = Lake(lake).read("optimize_verifications").row(0, named=True)
    assert v["verdict"] == "FAIL" and v["is_curtailed"]  # stopped once a mode exceeded c
    assert v["n_ke_failures"] > v["acceptance_number"] or v["n_backlash_failures"] > v["acceptance_number"]


def test_a_stage_held_by_a_concurrent_nightly_is_said_in_words_exit_2():
    """Issue 23.10: two concurrent nightlies: the loser exits 2 with a sentence, never 1 with class names."""
    from pipelines.jobs.ingest.lake_io import AlreadyIngested
    from pipelines.flows.nightly import stage_error
    from pipelines.jobs.optimize.recorder import JournalBusy

    for exc in (JournalBusy("optimisation journal data/lake/_optimize/x.jsonl is in use"),
                AlreadyIngested("already ingested as run ingest-1", "ingest-1")):
        message, code = stage_error(exc)
        assert code == 2 and "concurrent nightly" in message and type(exc).__name__ not in message
    assert stage_error(RuntimeError("disk on fire")) == ("disk on fire", 1)
