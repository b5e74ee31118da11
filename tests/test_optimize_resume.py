"""Determinism, hot start after an interruption, replay, and re-evaluation of the optimum."""
import dataclasses
import json

import numpy as np
import pytest

from engine.maxima import maxima
from pipelines.model.bounds import max_allowed_failures
from pipelines.lake import Lake
from pipelines.jobs.optimize.config import load_optimize_config
from pipelines.jobs.optimize.problem import ToleranceProblem
from pipelines.jobs.optimize.recorder import Journal
from pipelines.jobs.optimize.runner import load_run, optimize, replay
from pipelines.model.sampling import sample_geometry


@pytest.fixture(scope="module")
def config():
    """A small 6-D class-1 problem (Pc 0.1, 40 reducers, 45 evaluations)."""
    sets = ["optimize.max_failure_rate=0.1", "optimize.samples=40", "sampling.seed=7", "optimize.evaluations=45",
            "optimize_bounds.D_A=[0.01,0.02]", "optimize_bounds.Fp=[0.01,0.02]", "optimize_bounds.A_Rrp=[0.001,0.004]"]
    return load_optimize_config(None, sets)[1]


def _trace(result):
    return [(e.x, m, e.n_ke_failures, e.n_backlash_failures, e.n_samples_evaluated) for e, m, _ in result.records]


@pytest.fixture(scope="module")
def uninterrupted(config, tmp_path_factory):
    lake = Lake(tmp_path_factory.mktemp("lake"))
    return lake, optimize(config, lake)


def test_same_config_and_seed__same_optimum(config, uninterrupted):
    _, first = uninterrupted
    second = optimize(config, lake=None)
    assert _trace(second) == _trace(first)
    assert second.best.x == first.best.x and second.best_index == first.best_index


def test_other_seed__other_draws(config, uninterrupted):
    _, first = uninterrupted
    other = optimize(dataclasses.replace(config, seed=8, evaluations=5), lake=None)
    assert [e.n_backlash_failures for e, _, _ in other.records] != [e.n_backlash_failures for e, _, _ in first.records[:5]]


def test_interrupted_run__resumes_without_recomputing_and_matches(config, uninterrupted, tmp_path):
    _, reference = uninterrupted
    lake = Lake(tmp_path)
    stop_after = 17

    def interrupt(progress):
        if progress.done == stop_after:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        optimize(config, lake, on_progress=interrupt)
    assert lake.runs().height == 0  # nothing committed
    journal = Journal.path_for(lake.root, config.fingerprint())
    assert len(journal.read_text().splitlines()) == 1 + stop_after
    with journal.open("a") as fh:  # a crash while writing the next line: torn, must be ignored
        fh.write('{"evaluation": {"x": [0.00')
    computed = []
    resumed = optimize(config, lake, on_progress=lambda p: computed.append(p.is_hot_start))
    assert computed[:stop_after] == [True] * stop_after and not any(computed[stop_after:])
    assert resumed.n_hot_start == stop_after
    assert _trace(resumed) == _trace(reference)
    assert resumed.best.x == reference.best.x
    assert not journal.exists()  # committed: journal removed
    rows = lake.read("optimize_evaluations", resumed.run_id)
    assert rows["is_hot_start"].to_list() == [True] * stop_after + [False] * (config.evaluations - stop_after)


def test_replay__reproduces_the_committed_run_without_computing(uninterrupted):
    lake, result = uninterrupted
    replayed = replay(lake, result.run_id)
    assert _trace(replayed) == _trace(result)
    assert replayed.best_index == result.best_index


def test_committed_run__rows_match_the_records(uninterrupted):
    lake, result = uninterrupted
    config, records, row = load_run(lake, result.run_id)
    assert config == result.config
    assert [e.x for e, _ in records] == [e.x for e, _, _ in result.records]
    assert row["best_evaluation_index"] == result.best_index
    assert row["optimum_objective_mm"] == result.best.objective_mm
    assert row["objective_mm"] == result.recommendation.objective_mm
    info = lake.run_info(result.run_id)
    assert info["seed"] == config.seed and info["kind"] == "optimize"
    df = lake.read("optimize_evaluations", result.run_id)
    partial = df.filter(df["is_count_partial"])
    assert (partial["n_samples_evaluated"] < config.samples).all()


def test_optimum__constraints_hold_on_independent_re_evaluation(uninterrupted):
    """Rebuild the optimum's samples with the public sampler and evaluate them with the engine."""
    _, result = uninterrupted
    c = result.config
    problem = ToleranceProblem(c)
    tol, mod = problem.split(result.best.x)
    g = sample_geometry(c.design, mod, tol, c.seed, count=c.samples)
    ours = problem.geometry(result.best.x)
    for name in ("pin_x_mm", "pin_y_mm", "pin_radius_mm", "profile_eg_mm", "crank_eccentricity_mm", "tooth_angle_rad"):
        np.testing.assert_array_equal(getattr(ours, name), getattr(g, name))
    r = maxima(g)  # refined in full, no screening
    ke = int((r["is_interfering"] | (r["max_ke_arcsec"] > c.ke_limit_arcsec)).sum())
    bl = int((r["is_interfering"] | (r["max_backlash_arcsec"] > c.backlash_limit_arcsec)).sum())
    allowed = max_allowed_failures(c.samples, c.max_failure_rate, c.confidence)
    assert ke <= allowed and bl <= allowed
    assert (ke, bl) == (result.best.n_ke_failures, result.best.n_backlash_failures)


def test_journal__of_another_problem_is_refused(config, tmp_path):
    path = Journal.path_for(tmp_path, config.fingerprint())
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"format": "cyclo-optimize-journal/1", "fingerprint": "other"}) + "\n")
    with pytest.raises(RuntimeError, match="not a journal of this problem"):
        optimize(config, Lake(tmp_path))


def test_journal__second_process_on_the_same_problem_is_refused(config, tmp_path):
    from pipelines.jobs.optimize.recorder import JournalBusy

    header = {"format": "cyclo-optimize-journal/1", "fingerprint": config.fingerprint(), "run_id": "optimize-x"}
    first = Journal(Journal.path_for(tmp_path, config.fingerprint()))
    first.open(header)
    try:
        with pytest.raises(JournalBusy, match="another 'cyclo optimize'"):
            Journal(first.path).open(header)
    finally:
        first.close()
    second = Journal(first.path)
    assert second.open(header)[0]["run_id"] == "optimize-x"  # free again once closed
    second.close(delete=True)
    assert not first.path.exists()
