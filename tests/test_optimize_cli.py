"""cyclo optimize / verify through the real CLI: bad configs fail before computing; JSON; Table 4-10."""
from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake

runner = CliRunner()
TINY = ["--set", "optimize.max_failure_rate=0.1", "--evaluations", "25",
        "--set", "optimize_bounds.D_A=[0.01,0.02]", "--set", "optimize_bounds.Fp=[0.01,0.02]",
        "--set", "optimize_bounds.A_Rrp=[0.001,0.004]"]


def cyclo(*args, code=0):
    result = runner.invoke(app, [str(a) for a in args])
    if code is None:  # a verdict: PASS (0) or FAIL (3)
        assert result.exit_code in (0, 3), (result.stdout, result.stderr)
        return result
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
    ("[optimize]\nsamples = 100\n", ["[optimize] samples", "demonstrate Pc"]),
    ("[verify]\nsamples = 2000\n", ["[verify] samples", "cannot demonstrate"]),
    ("[verify]\nmargin = 1.5\n", ["[verify] margin", "(0, 1)"]),
    ("[verify]\nproducer_risk = 0.6\n", ["[verify] producer_risk", "(0, 0.5)"]),
    ("[verify]\nconsumer_risk = 0\n", ["[verify] consumer_risk", "(0, 0.5)"]),
    ("[verify]\nmax_attempts = 0\n", ["[verify] max_attempts", ">= 1"]),
    ("[verify]\nmax_failure_rate = 1.5\n", ["[verify] max_failure_rate", "(0, 1)"]),
    ("[verify]\nmargin = 0.95\nconsumer_risk = 0.001\nproducer_risk = 0.001\n",
     ["[verify] margin", "no sampling plan"]),
    ("[sampling]\nmaxima = \"dense\"\n", ["[sampling] maxima", "refined"]),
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


def test_optimize_json_then_verify_gate(tmp_path):
    lake = tmp_path / "lake"
    s = json.loads(cyclo("optimize", *TINY, "--lake", lake, "--json").stdout)  # stdout is only JSON
    assert s["evaluations"] == 25 and s["committed"] and s["run_id"].startswith("optimize-")
    assert s["samples"] == 29 and s["maxima_method"] == "refined"  # N to demonstrate Pc = 0.1
    r = s["recommendation"]
    assert r["verdict"] == "PASS" and r["verifications"][-1]["verdict"] == "PASS"
    assert r["objective_mm"] <= s["optimum"]["objective_mm"]
    for v in r["tolerance_zones_mm"].values():  # rounded down to 1 µm
        assert abs(v / 0.001 - round(v / 0.001)) < 1e-9
    row = Lake(lake).read("optimize_results", s["run_id"]).row(0, named=True)
    assert {k: row[f"tz_{k}_mm"] for k in r["tolerance_zones_mm"]} == r["tolerance_zones_mm"]
    assert row["verify_verdict"] == "PASS" and row["maxima_method"] == "refined"
    result = runner.invoke(app, ["verify", s["run_id"], "--lake", str(lake), "--json"])
    v = json.loads(result.stdout)
    assert result.exit_code == (0 if v["verdict"] == "PASS" else 3)
    plan = v["plan"]  # Pc = 0.1, margin 0.5, α 10 %, β 5 %: the smallest single sampling plan
    assert (plan["n"], plan["c"], plan["ltpd"], plan["aql"]) == (326, 21, 0.1, 0.05)
    assert plan["producer_risk"] == 0.1 and plan["consumer_risk"] == pytest.approx(0.05 / 3)  # β over 3 attempts
    assert plan["p_accept_at_aql"] >= 0.9 and plan["p_accept_at_ltpd"] <= 0.05
    assert v["samples"] == 326 or v["verification"]["is_curtailed"]
    assert v["maxima_method"] == "refined"
    assert v["seed"] not in {s["seed"], *(w["seed"] for w in r["verifications"])}  # a fresh stream
    again = json.loads(runner.invoke(app, ["verify", s["run_id"], "--lake", str(lake), "--json"]).stdout)
    assert again["seed"] != v["seed"]  # every verification draws a new stream
    # 5 reducers cannot demonstrate LTPD 0.1 at the declared risks: said so (exit 2), not a silent FAIL
    bad = cyclo("verify", s["run_id"], "--samples", 5, "--lake", lake, code=2)
    assert "--samples 5: 5 fresh reducers cannot demonstrate LTPD 0.1" in bad.stderr and "n = 326" in bad.stderr
    text = cyclo("verify", s["run_id"], "--lake", lake, code=None).stdout
    lines = text.splitlines()
    assert lines[-1] in ("verdict: PASS", "verdict: FAIL")
    assert "n = 326, c = 21" in text and "P(accept) = " in text and "Clopper–Pearson interval" in text
    assert "pin diameter Ø6 ±" in text and "position ⌖ Ø" in text  # the zones in drawing form
    assert [d["zone"] for d in v["drawing"]] == list(r["tolerance_zones_mm"])
    assert {d["zone"]: d["it_grade"] for d in r["drawing"] if d["kind"] == "size"} == r["it_grades"]
    assert not any("\u4e00" <= ch <= "\u9fff" for ch in text)  # no thesis labels in Chinese
    assert "every verification of this recommendation's run (4)" in text and "pooled over the 4" in text
    from pipelines.lake.queries import run_query

    q = run_query(Lake(lake), "optimize_summary", {"run_id": s["run_id"]})
    assert q.height == 4  # the optimisation's own verification and the three `cyclo verify` runs
    assert q["objective_mm"].to_list() == [r["objective_mm"]] * 4
    assert q["verification_recorded_by"].to_list() == ["optimisation"] + ["verify run"] * 3
    assert q["verification_attempt"].to_list() == [0, 1000, 1001, 1002]
    assert q["verification_acceptance_number"].to_list() == [21] * 4
    assert q["pooled_samples"][0] == sum(q["verification_samples"])
    assert q["n_verifications"][0] == 4
    history = run_query(Lake(lake), "optimize_history", {"run_id": s["run_id"]})
    assert history.height == 25
    replay = cyclo("optimize", "--replay", s["run_id"], "--lake", lake).stdout
    assert "identical" in replay
    # `cyclo report` of a verify or optimize run says what works instead (and that advice runs)
    verify_run = v["run_id"]
    advice = cyclo("report", verify_run, "--lake", lake, "-o", tmp_path / "rep", code=2).output
    assert f"verify run of {s['run_id']}" in advice and "cyclo query optimize_summary" in advice
    # `cyclo report` of the optimize run: the recommendation's page, linked from index.html
    cyclo("report", s["run_id"], "--lake", lake, "-o", tmp_path / "rep")
    page = (tmp_path / "rep" / s["run_id"] / "report.html").read_text()
    assert "pin diameter Ø6 ±" in page and "ISO 286-1" in page and "position <svg class=\"sym\"" in page  # drawing form (⌖ drawn)
    assert "Every verification of this run (4)" in page and "Pooled over the 4 fresh streams" in page
    assert f'href="{s["run_id"]}/report.html"' in (tmp_path / "rep" / "index.html").read_text()
    assert s["run_id"] in cyclo("query", "optimize_summary", "-p", f"run_id={s['run_id']}", "--lake", lake).stdout


def test_verification_plan__from_the_verify_keys_with_the_consumer_risk_split_over_attempts(tmp_path):
    from pipelines.jobs.optimize.config import load_optimize_config

    path = tmp_path / "v.toml"
    path.write_text("[optimize]\nmax_failure_rate = 0.01\n[verify]\nmargin = 0.3\nmax_attempts = 5\n")
    _, c = load_optimize_config(path)
    plan = c.verification_plan()
    assert (plan.ltpd, plan.aql, plan.consumer_risk) == (0.01, 0.003, 0.01)  # β = 5 % over 5 attempts
    one = c.verification_plan(attempts=1)
    assert one.consumer_risk == 0.05 and one.n < plan.n
    path.write_text("[optimize]\nmax_failure_rate = 0.01\n[verify]\nmax_failure_rate = 0.001\n")
    assert load_optimize_config(path)[1].verification_plan().n == 35_562  # the [verify] LTPD wins (β over 3 attempts)
    assert load_optimize_config(None)[1].verification_plan().n == 355_674  # Pc = 1e-4 defaults
    assert load_optimize_config(None)[1].verification_plan(attempts=1).n == 254_989  # one attempt: all of β


def test_verify_help__documents_the_exit_codes():
    text = cyclo("verify", "--help").stdout
    assert "Exit codes" in text and "3 FAIL" in text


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


def test_it_grade__caps_the_size_type_zones_and_the_output_names_the_grades():
    from pipelines.jobs.optimize.config import load_optimize_config

    c = load_optimize_config(None, ["optimize.it_grade=6"])[1]
    assert c.bounds_mm["A_Rrp"] == (0.001, 0.004)  # IT6 at 6 mm: 8 µm on the diameter
    assert c.bounds_mm["A_Rp"] == (0.001, 0.01)  # a radial position of the pin centre, not a size
    assert c.bounds_mm["Re"] == (0.001, 0.01)  # not a size


def test_optimize_output__says_the_stream_size_and_where_f_went(tmp_path):
    """The stream's N and why (samples = "auto", below the plan's n for DIRECT); the optimum → rounded →
    repaired path of f, so a drop from the optimum is never unexplained."""
    s = json.loads(cyclo("optimize", *TINY, "--lake", tmp_path / "lake", "--json").stdout)
    assert s["stream"].startswith("stream of N = 29 reducers: the fewest that can show Pc = 0.1 at 95 %")
    assert "below the verification plan's n = 326" in s["stream"]
    r, o = s["recommendation"], s["optimum"]
    assert r["rounded_objective_mm"] == r["verifications"][0]["objective_mm"] <= o["objective_mm"]
    assert r["objective_path"].startswith(f"optimum f = {o['objective_mm']:.4f} mm")
    if abs(r["rounded_objective_mm"] - o["objective_mm"]) > 1e-12:  # a DIRECT optimum off the 1 µm grid
        assert f"rounded down to the 1 µm zone grid: f = {r['rounded_objective_mm']:.4f} mm" in r["objective_path"]
    assert f"{r['repair_steps']} repair step" in r["objective_path"]
    text = cyclo("optimize", *TINY, "--lake", tmp_path / "lake2").stdout
    assert "  stream of N = 29 reducers" in text and "recommendation f = " in text and "repair step" in text


def test_margin_driver_progress__counts_exact_passes_not_the_direct_budget(tmp_path):
    result = runner.invoke(app, ["optimize", *TINY, "--set", "optimize.driver=\"margin\"",
                                 "--lake", str(tmp_path / "lake")], env={"COLUMNS": "100"})
    assert result.exit_code in (0, 3), result.stderr
    line = next(x for x in result.stderr.splitlines() if "optimize class 1" in x)
    assert "/10 exact passes" in line and "/25 evals" not in line
    assert "stream of N = 326 reducers: at least the verification plan's n = 326" in result.stdout
