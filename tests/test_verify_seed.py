"""A re-run's fresh stream belongs to its recommendation: its design, modification and zones join the
verification seed's entropy (the content, not the run id: the same seed still gives the same table).

Before, ``cyclo verify RUN`` drew ``verification_seed(config seed, 1000 + k)``: the k-th re-run of any two
recommendations optimised with the same seed (the bundled problems all use the default) drew the same
reducers, so their re-runs were not independent of each other.
"""
from __future__ import annotations

import json
import shutil

import numpy as np
from typer.testing import CliRunner

from engine.geometry import Design, Modification
from pipelines.cli import app
from pipelines.jobs.optimize.fresh import VERIFY_STREAM, verification_seed
from pipelines.jobs.optimize.verify import CLI_ATTEMPTS
from pipelines.model.sampling import Tolerances, sample_geometry

runner = CliRunner()
TINY = ["--set", "optimize.max_failure_rate=0.1", "--evaluations", "25",
        "--set", "optimize_bounds.D_A=[0.01,0.02]", "--set", "optimize_bounds.Fp=[0.01,0.02]"]


def _json(*args):
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code in (0, 3), (result.stdout, result.stderr)
    return json.loads(result.stdout)


def _key(lake, run_id):
    """The recommendation of ``run_id`` as the seed's key (what `cyclo verify` mixes in)."""
    from engine.errors import ERRORS
    from pipelines.jobs.optimize.fresh import recommendation_key
    from pipelines.jobs.optimize.runner import load_run
    from pipelines.lake import Lake

    config, _, result = load_run(Lake(lake), run_id)
    tol = Tolerances(**{k: result[f"tz_{k}_mm"] for k in ERRORS.zone_names})
    return recommendation_key(config.design, Modification(result["dRp_mm"], result["dRrp_mm"]), tol.as_dict())


def test_verification_seed__without_a_run_id_is_the_seed_and_attempt_stream_as_before():
    """The optimisation's own attempts (made before the run has an id) keep their seeds: recorded runs replay."""
    for seed, attempt in ((12345, 0), (12345, 2), (3, 1000)):
        old = int(np.random.SeedSequence([seed, VERIFY_STREAM, attempt]).generate_state(1, np.uint32)[0])
        assert verification_seed(seed, attempt) == old


def test_verification_seed__the_run_id_separates_runs_and_the_same_run_and_attempt_repeat():
    a, b = "optimize-20261218T101333009-3af8d463", "optimize-20261218T105805712-902bb09a"
    seeds = {verification_seed(12345, CLI_ATTEMPTS + k, key=r) for r in (a, b) for k in range(10)}
    seeds |= {verification_seed(12345, CLI_ATTEMPTS + k) for k in range(10)}
    assert len(seeds) == 30  # every (run, attempt) its own stream, none the run-less one
    assert verification_seed(12345, CLI_ATTEMPTS, key=a) == verification_seed(12345, CLI_ATTEMPTS, key=a)


def test_verify__two_runs_first_re_runs_draw_different_streams_and_a_run_and_attempt_reproduce(tmp_path):
    """Two recommendations optimised with the same seed: their first `cyclo verify` draws different reducers
    (failed before: the same seed, 1000 + 0, for both); the same run's first re-run in a copy of the lake
    repeats the seed, the counts and the recorded row."""
    lake = tmp_path / "lake"
    runs = [_json("optimize", *TINY, "--set", f"optimize_bounds.A_Rrp=[0.001,{hi}]", "--lake", lake, "--json")
            for hi in (0.004, 0.003)]
    assert runs[0]["seed"] == runs[1]["seed"] and runs[0]["run_id"] != runs[1]["run_id"]
    copy = tmp_path / "copy"
    shutil.copytree(lake, copy)
    first = [_json("verify", r["run_id"], "--lake", lake, "--json") for r in runs]
    assert [v["verification"]["attempt"] for v in first] == [CLI_ATTEMPTS, CLI_ATTEMPTS]
    assert first[0]["seed"] != first[1]["seed"]
    keys = [_key(lake, r["run_id"]) for r in runs]
    assert keys[0] != keys[1]  # two different recommendations (the premise)
    for v, r, key in zip(first, runs, keys):
        assert v["seed"] == verification_seed(r["seed"], CLI_ATTEMPTS, key=key)  # recorded as drawn
    # different streams: the first fresh reducers of one design under the two seeds differ
    g = [sample_geometry(Design(10, 30.0, 3.0, 1.1), Modification(0.02, 0.03), Tolerances(0.002, 0.001, 0.001, 0.012, 0.010, 0.003),
                       v["seed"], count=8)
         for v in first]
    assert not np.array_equal(g[0].pin_radius_mm, g[1].pin_radius_mm)
    again = _json("verify", runs[0]["run_id"], "--lake", copy, "--json")
    assert again["seed"] == first[0]["seed"] and again["verification"]["attempt"] == CLI_ATTEMPTS
    same = ("seed", "samples", "n_ke_failures", "n_backlash_failures", "n_interfering", "verdict", "attempt")
    assert {k: again[k] for k in same} == {k: first[0][k] for k in same}
    second = _json("verify", runs[0]["run_id"], "--lake", lake, "--json")
    assert second["verification"]["attempt"] == CLI_ATTEMPTS + 1 and second["seed"] not in {v["seed"] for v in first}


def test_verify__an_explicit_seed_already_drawn_for_the_run_is_refused_naming_the_earlier_verification(tmp_path):
    """`cyclo verify RUN --seed S` twice (same n, same maxima method): before, the second recorded another
    verify run over the same reducers (attempt + 1), so the pooled count held them twice. Now: exit 2 naming
    the earlier run, nothing recorded; another seed, or another maxima method, is a new verification."""
    lake = tmp_path / "lake"
    run = _json("optimize", *TINY, "--lake", lake, "--json")["run_id"]
    first = _json("verify", run, "--seed", 777, "--lake", lake, "--json")
    again = runner.invoke(app, ["verify", run, "--seed", "777", "--lake", str(lake), "--json"])
    assert again.exit_code == 2, again.stdout
    assert "--seed 777" in again.stderr and first["run_id"] in again.stderr and "nothing recomputed" in again.stderr
    other = _json("verify", run, "--seed", 778, "--lake", lake, "--json")
    assert other["pooled"]["verifications"] == first["pooled"]["verifications"] + 1
    grid = _json("verify", run, "--seed", 777, "--maxima", "grid", "--lake", lake, "--json")  # a comparison
    assert grid["verification"]["method"] != first["verification"]["method"]
