"""cyclo optimize / verify through the real CLI: bad configs fail before computing; JSON; Table 4-10."""
from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake

runner = CliRunner()
TINY = ["--set", "sampling.samples=30", "--set", "sampling.step_deg=30", "--evaluations", "25",
        "--set", "optimize_bounds.D_A=[0.01,0.02]", "--set", "optimize_bounds.Fp=[0.01,0.02]",
        "--set", "optimize_bounds.A_Rrp=[0.001,0.004]"]


def cyclo(*args, code=0):
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code == code, (result.stdout, result.stderr)
    return result


@pytest.mark.parametrize("toml, words", [
    ("[optimize]\nevaluationz = 5\n", ["[optimize] evaluationz", "unknown key"]),
    ("[optimize_bounds]\nA_Rrp = [0.01, 0.001]\n", ["[optimize_bounds] A_Rrp", "lower bound 0.01 > upper bound 0.001"]),
    ("[optimize_weights]\nD_A = -2\n", ["[optimize_weights] D_A", ">= 0"]),
    ("[optimize]\nproblem_class = 3\n", ["[optimize] problem_class"]),
    ("[optimize]\ndriver = \"nelder-mead\"\n", ["[optimize] driver"]),
    ("[optimise]\nevaluations = 5\n", ["[optimise]", "unknown section"]),
    ("[optimize]\nevaluations = \"many\"\n", ["[optimize] evaluations", "integer"]),
    ("[design]\ne = 2.9\n", ["[design] e", "K1 = ", "curtate"]),
])
def test_bad_config__exit_2_naming_file_and_key_before_computing(tmp_path, toml, words):
    path = tmp_path / "bad.toml"
    path.write_text(toml)
    lake = tmp_path / "lake"
    result = cyclo("optimize", "--config", path, "--lake", lake, code=2)
    assert str(path) in result.stderr
    for w in words:
        assert w in result.stderr
    assert not lake.exists()  # no journal, no run: nothing was computed


def test_optimize_json_then_verify_table(tmp_path):
    lake = tmp_path / "lake"
    out = cyclo("optimize", *TINY, "--lake", lake, "--json")
    s = json.loads(out.stdout)  # stdout is only JSON
    assert s["evaluations"] == 25 and s["committed"]
    assert s["optimum"]["n_ke_failures"] == 0
    v = json.loads(cyclo("verify", s["run_id"], "--samples", 60, "--step-deg", 10, "--lake", lake, "--json").stdout)
    t = v["table_4_10"]
    assert t["n_samples"] == 60 and t["step_deg"] == 10
    assert v["seed"] != s["seed"]  # fresh draws: another stream, recorded
    assert 0 <= t["ke_reliability_pct"] <= 100
    runs = Lake(lake).runs()
    assert set(runs["kind"]) == {"optimize", "sample", "evaluate", "verify"}
    g = v["target"]  # Pc = 0.0001 of 60 fresh samples: no failure allowed
    assert g["max_failure_rate"] == 0.0001 and g["allowed_failures"] == 0
    assert (g["ke_met"], g["backlash_met"]) == (t["n_ke_failures"] == 0, t["n_backlash_failures"] == 0)
    text = cyclo("verify", s["run_id"], "--samples", 20, "--step-deg", 30, "--lake", lake).stdout
    assert "未達目標數量" in text and "可靠度" in text
    assert "meets Pc = 0.01 % (<= 0 failed)" in text
    from pipelines.queries import run_query

    row = run_query(Lake(lake), "optimize_summary", {"run_id": s["run_id"]}).row(0, named=True)
    assert row["objective_mm"] == s["optimum"]["objective_mm"]
    assert row["verification_samples"] == 20  # the latest verification
    history = run_query(Lake(lake), "optimize_history", {"run_id": s["run_id"]})
    assert history.height == 25
    assert history["best_feasible_objective_mm"].drop_nulls().to_list() == sorted(
        history["best_feasible_objective_mm"].drop_nulls().to_list())
    replay = cyclo("optimize", "--replay", s["run_id"], "--lake", lake).stdout
    assert "identical" in replay


def test_optimize_progress__fits_an_80_column_terminal(tmp_path):
    """The display keeps evaluations done, best feasible objective, feasible count and rate at 80 columns."""
    result = runner.invoke(app, ["optimize", *TINY, "--lake", str(tmp_path / "lake")], env={"COLUMNS": "80"})
    assert result.exit_code == 0, result.stderr
    line = next(x for x in result.stderr.splitlines() if "evals" in x)
    assert len(line.rstrip()) <= 80
    assert "optimize class 1 25/25 evals, best f " in line and " feasible, " in line and "/s" in line
    summary = result.stdout.splitlines()
    n_feasible = int(next(x for x in summary if "feasible points" in x).split()[2].rstrip(","))
    assert f", {n_feasible} feasible, " in line


def test_verify__unknown_run_is_exit_2(tmp_path):
    result = cyclo("verify", "optimize-nope", "--lake", tmp_path, code=2)
    assert "optimize-nope" in result.stderr


def test_optimize_help__explains_every_option():
    text = cyclo("optimize", "--help").stdout
    for option in ("--config", "--set", "--evaluations", "--samples", "--seed", "--driver", "--fresh", "--replay",
                   "--lake", "--json"):
        assert option in text
