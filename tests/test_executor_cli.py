"""``cyclo sample`` / ``cyclo evaluate`` with ``--executor`` / ``--scheduler`` through the real CLI."""
import json

import pytest
from typer.testing import CliRunner

pytest.importorskip("distributed")

from pipelines.cli import app  # noqa: E402
from pipelines.executor.dask_executor import start_local_cluster  # noqa: E402
from pipelines.lake import Lake  # noqa: E402

runner = CliRunner()
SAMPLE = ["--samples", 900, "--seed", 13]


def cyclo(*args, code=0):
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code == code, (result.stdout, result.stderr)
    return result


def cyclo_json(*args):
    return json.loads(cyclo(*args, "--json").stdout)


@pytest.fixture(scope="module")
def scheduler():
    c = start_local_cluster(2, timeout_s=60)
    yield c.scheduler_address
    c.close()


def test_sample_and_evaluate__dask_run_equals_local_run(scheduler, tmp_path):
    lake = Lake(tmp_path)
    s_local = cyclo_json("sample", "--lake", tmp_path, *SAMPLE, "--run-id", "s-local")
    s_dask = cyclo_json("sample", "--lake", tmp_path, *SAMPLE, "--run-id", "s-dask", "--scheduler", scheduler)
    assert lake.run_info("s-local")["parameters"] == lake.run_info("s-dask")["parameters"]
    assert lake.read("samples", "s-local").drop("run_id").equals(lake.read("samples", "s-dask").drop("run_id"))
    e_local = cyclo_json("evaluate", s_local["run_id"], "--lake", tmp_path, "--run-id", "e-local", "--threads", 2)
    e_dask = cyclo_json("evaluate", s_dask["run_id"], "--lake", tmp_path, "--run-id", "e-dask",
                        "--executor", "dask", "--scheduler", scheduler)
    assert e_dask["executor"] == {"executor": "dask", "scheduler": scheduler, "workers": 2, "slots": 2}
    for key in ("n_samples", "n_interfering", "n_ke_failures", "n_backlash_failures"):
        assert e_dask[key] == e_local[key]
    cols = ["sample_index", "max_ke_arcsec", "max_backlash_arcsec", "min_clearance_mm", "is_ke_failure"]
    assert lake.read("results", "e-local").select(cols).equals(lake.read("results", "e-dask").select(cols))


def test_executor_from_config_file_and_environment(scheduler, tmp_path, monkeypatch):
    cfg = tmp_path / "c.toml"
    cfg.write_text(f'[executor]\nkind = "dask"\nscheduler = "{scheduler}"\n')
    s = cyclo_json("sample", "--lake", tmp_path, "--samples", 300, "--config", cfg)
    monkeypatch.setenv("CYCLO_SCHEDULER", scheduler)
    e = cyclo_json("evaluate", s["run_id"], "--lake", tmp_path)
    assert e["executor"]["executor"] == "dask" and e["n_samples"] == 300


def test_bad_executor_and_unreachable_scheduler__exit_2_naming_it(tmp_path):
    s = cyclo_json("sample", "--lake", tmp_path, "--samples", 50)
    r = cyclo("evaluate", s["run_id"], "--lake", tmp_path, "--executor", "spark", code=2)
    assert "--executor: must be local or dask, got 'spark'" in r.stderr
    r = cyclo("evaluate", s["run_id"], "--lake", tmp_path, "--scheduler", "tcp://127.0.0.1:9",
              "--set", "executor.connect_timeout_s=1", code=2)
    assert "scheduler tcp://127.0.0.1:9: cannot connect within 1 s" in r.stderr
    r = cyclo("sample", "--lake", tmp_path, "--samples", 50, "--set", "executor.kind=yarn", code=2)
    assert "[executor] kind: must be local or dask" in r.stderr
    assert Lake(tmp_path).runs().height == 1  # only the first sample run


def test_optimize__dask_passes_give_the_local_optimum(scheduler, tmp_path):
    args = ["optimize", "--evaluations", 7, "--samples", 200, "--seed", 2, "--set", "optimize.max_failure_rate=0.3"]
    local = cyclo_json(*args, "--lake", tmp_path / "a")
    remote = cyclo_json(*args, "--lake", tmp_path / "b", "--scheduler", scheduler)
    drop = {"run_id", "wall_seconds", "compute_seconds", "seconds", "elapsed_s"}
    assert local["optimum"] is not None
    for summary in (local, remote):
        for v in summary["recommendation"]["verifications"]:
            v.pop("seconds")
    assert {k: v for k, v in remote.items() if k not in drop} == {k: v for k, v in local.items() if k not in drop}
    rows = [Lake(tmp_path / d).read("optimize_evaluations").drop("run_id", "seconds", strict=False) for d in "ab"]
    assert rows[0].equals(rows[1])


NIGHTLY = """
[sampling]
samples = 40
seed = 3
step_deg = 30.0
[optimize]
evaluations = 20
max_failure_rate = 0.1
samples = 40
[optimize_bounds]
D_A = [0.01, 0.02]
Fp = [0.01, 0.02]
[verify]
samples = "auto"
[nightly]
inspection = [{lot}]
report_dir = "{reports}"
"""


def _nightly_site(tmp_path, name):
    import shutil
    from pathlib import Path

    site = tmp_path / name
    shutil.copytree(Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection" / "csv", site / "lot")
    (site / "n.toml").write_text(NIGHTLY.format(lot='"lot"', reports=site / "reports"))
    return site


def test_nightly__dask_stages_equal_local_and_unchanged_run_opens_no_cluster(scheduler, tmp_path):
    local, remote = _nightly_site(tmp_path, "local"), _nightly_site(tmp_path, "dask")
    a = cyclo_json("nightly", "--config", local / "n.toml", "--lake", local / "lake")
    b = cyclo_json("nightly", "--config", remote / "n.toml", "--lake", remote / "lake", "--scheduler", scheduler)
    assert [r["status"] for r in b["stages"]] == ["ran"] * 6
    assert b["stages"][1]["summary"]["executor"] == {"executor": "dask", "scheduler": scheduler, "workers": 2,
                                                     "slots": 2}
    assert "executor" not in a["stages"][1]["summary"]
    la, lb = Lake(local / "lake"), Lake(remote / "lake")
    cols = ["sample_index", "serial", "max_ke_arcsec", "max_backlash_arcsec", "min_clearance_mm", "is_ke_failure"]
    for table in ("results",):
        ids = [[r["output_run_id"] for r in s["stages"] if r["stage"] == "evaluate"][0] for s in (a, b)]
        assert la.read(table, ids[0]).select(cols).equals(lb.read(table, ids[1]).select(cols))
    drop = ["run_id", "seconds"]
    assert la.read("optimize_evaluations").drop(drop).equals(lb.read("optimize_evaluations").drop(drop))
    va, vb = (s["stages"][4]["summary"] for s in (a, b))
    keys = ("ke_failures", "backlash_failures", "seed", "samples", "verdict")  # the gate's own fresh stream
    assert [va[k] for k in keys] == [vb[k] for k in keys] and va["verdict"] == "PASS"
    # second pass: every stage skipped, so an unreachable scheduler is never contacted
    again = cyclo_json("nightly", "--config", remote / "n.toml", "--lake", remote / "lake",
                       "--scheduler", "tcp://127.0.0.1:9")
    assert [r["status"] for r in again["stages"]] == ["skipped"] * 6


def test_nightly__unreachable_scheduler_fails_the_first_stage_needing_it(tmp_path):
    site = _nightly_site(tmp_path, "site")
    r = cyclo("nightly", "--config", site / "n.toml", "--lake", site / "lake", "--scheduler", "tcp://127.0.0.1:9",
              code=2)
    assert "stage evaluate (lot) failed" in r.stderr and "scheduler tcp://127.0.0.1:9" in r.stderr
    assert sorted(Lake(site / "lake").runs()["kind"].to_list()) == ["ingest", "nightly"]  # ingest committed
    r = cyclo("nightly", "--config", site / "n.toml", "--lake", site / "lake", "--executor", "local",
              "--scheduler", "tcp://127.0.0.1:9", code=2)
    assert "--executor local" in r.stderr
