"""The margin-guided optimise-then-verify procedure on a limit state with a closed-form failure rate.

``LinearGaussianLimitState``: g = a − Σ b_j·x_j·Z_j, P(fail | x) = Φ(−a/‖b∘x‖). The procedure
(``sound_optimize`` then ``verify_and_repair``, repair steps included) is the one the reducer runs
(``pipelines.jobs.optimize.runner.optimize_margin``); only the limit state differs. Risks are checked by
repeating it with independent seeds: an observed acceptance count is refused when an exact binomial
test at the declared risk rejects it at level 1e-3 (the Monte Carlo error).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import ndtr, ndtri
from scipy.stats import binom

from pipelines.jobs.optimize.margin import (DesignGrid, LinearGaussianLimitState, MarginModels, MemoryStore, back_off,
                                       choose_start, priority, sound_optimize, stream_allowance, verify_and_repair)
from pipelines.model.bounds import upper_bound
from pipelines.jobs.reliability.plan import choose_plan, split_consumer_risk

PC, MARGIN, ALPHA, BETA, ATTEMPTS = 0.05, 0.5, 0.10, 0.05, 3
PLAN = choose_plan(PC, MARGIN, ALPHA, split_consumer_risk(BETA, ATTEMPTS))
B = np.array([1.0, 2.0, 3.0])
LO, HI, W, STEP = np.full(3, 0.1), np.ones(3), np.array([1.0, 1.0, 2.0]), 0.05
LEVEL = 1e-3  # the binomial test's level: a correct procedure fails this test once in 1000 runs
ALLOW = stream_allowance(PLAN.n, PLAN)


def a_for(p: float, x) -> float:
    """The a that gives failure rate p at design x."""
    return -ndtri(p) * math.sqrt(float(np.sum((B * np.asarray(x)) ** 2)))


def limit_state(p_at, x_at, seed, n_stream=PLAN.n):
    return LinearGaussianLimitState(a_for(p_at, x_at), B, LO, HI, W, STEP, n_stream, seed)


def procedure(ls):
    """Optimise, then verify with repair: (accepted, design, its true failure rate)."""
    o = sound_optimize(ls, PLAN)
    if not o.feasible:
        return False, None, None
    r = verify_and_repair(ls, o.x, PLAN, ATTEMPTS, o.allowed)
    return r.passed, r.x, ls.p_fail(r.x)


def test_plan_and_stream_allowance__as_documented():
    assert (PLAN.n, PLAN.c) == (681, 22)
    k = stream_allowance(PLAN.n, PLAN)
    assert upper_bound(k, PLAN.n) <= PLAN.aql < upper_bound(k + 1, PLAN.n)
    assert 0 <= k < PLAN.c


def test_margin_models__exact_for_a_linear_limit_state_and_the_minimum_of_their_cuts():
    ls = limit_state(0.01, HI, seed=1)
    idx = np.arange(50)
    x0, x1 = np.array([0.2, 0.3, 0.4]), np.array([0.5, 0.1, 0.9])
    models = MarginModels(1, 3, ls.modes, ls.margin_scales)
    base, grad = ls.models(x0, idx)
    models.add(idx, x0, base, grad)
    m, reducers = models.margins(x1)
    np.testing.assert_allclose(m[0, :, 0], ls.decide(x1, idx)[1][:, 0], rtol=1e-12, atol=1e-12)
    assert np.array_equal(reducers, idx)
    models.add(idx[:10], x1, base[:10] - 1.0, grad[:10])  # a tighter cut on ten reducers
    m2, _ = models.margins(x0)
    np.testing.assert_allclose(m2[0, :10, 0], np.minimum(base[:10, 0], base[:10, 0] - 1.0 + grad[:10, 0] @ (x0 - x1)))
    np.testing.assert_allclose(m2[0, 10:, 0], base[10:, 0])


def test_priority__ranks_by_each_margin_column_not_by_a_scaled_minimum():
    # reducer 0 has the least clearance though the most backlash margin; reducer 3 unseen
    m = np.array([[0.001, 400.0], [0.009, 10.0], [0.005, 200.0], [np.inf, np.inf], [np.nan, 300.0]])
    order = priority(m)
    assert order[0] == 4 and set(order[1:3]) == {0, 1} and order[-1] == 3


def test_design_grid__multiples_of_the_step_inside_the_box():
    g = DesignGrid.of([0.001, 0.01], [0.0104, 0.05], 0.001)
    assert g.x(g.k_lo).tolist() == [0.001, 0.01] and g.x(g.k_hi).tolist() == [0.01, 0.05]
    assert g.x(g.k_down([0.00549, 0.2])).tolist() == [0.005, 0.05]


def test_back_off__shrinks_the_zone_of_most_margin_per_unit_weight_first():
    # zone 2 (b = 3, weight 2: 1.5 margin per unit weight) and zone 1 (2, 1: 2.0) against zone 0 (1, 1: 1.0)
    ls = LinearGaussianLimitState(a_for(0.2, HI), B, LO, HI, W, STEP, PLAN.n, seed=3)
    x = HI.copy()
    c = ls.fresh(x, 0, PLAN)
    assert not c.passed
    x2 = back_off(ls, x, c, ALLOW)
    cut = (x - x2) / (x - LO)
    assert (x2 <= x).all() and W @ x2 < W @ x
    assert cut[1] > cut[0] and cut[2] > cut[0]
    assert ls.p_fail(x2) < ls.p_fail(x)


@pytest.mark.slow
def test_verify_and_repair__designs_at_the_ltpd_pass_at_most_beta_over_all_attempts():
    """Every design the repair can reach fails at ≥ Pc (the lower corner exactly Pc): all three
    attempts run, each on its own fresh stream with β/3; P(accept) ≤ β."""
    runs = 2000
    accepted = 0
    for seed in range(runs):
        ls = limit_state(PC, LO, seed, n_stream=1)
        r = verify_and_repair(ls, LO + 2 * STEP, PLAN, ATTEMPTS, ALLOW)
        assert all(ls.p_fail(x) >= PC - 1e-12 for x in r.designs)
        accepted += r.passed
    assert binom.sf(accepted - 1, runs, BETA) >= LEVEL, f"{accepted} of {runs} bad designs accepted"
    assert accepted > 0  # the bound is sharp: attempts do get accepted at rate ~β


def test_verify_and_repair__a_design_at_the_aql_passes_with_at_least_one_minus_alpha():
    runs = 1000
    accepted = sum(verify_and_repair(limit_state(PC * MARGIN, HI, seed, n_stream=1), HI, PLAN, ATTEMPTS,
                                     ALLOW).passed for seed in range(runs))
    assert binom.cdf(accepted, runs, 1 - ALPHA) >= LEVEL, f"only {accepted} of {runs} good designs accepted"


@pytest.mark.slow
def test_whole_procedure__every_design_at_or_above_pc__accepts_at_most_beta():
    """Optimise then verify with repair, the box's best design (lower corner) failing at exactly Pc."""
    runs = 150
    outcomes = [procedure(limit_state(PC, LO, 1000 + s)) for s in range(runs)]
    accepted = sum(a for a, _, _ in outcomes)
    assert all(p >= PC - 1e-12 for a, _, p in outcomes if a)
    assert binom.sf(accepted - 1, runs, BETA) >= LEVEL, f"{accepted} of {runs} accepted"


@pytest.mark.slow
def test_whole_procedure__every_design_at_or_below_aql__accepts_at_least_one_minus_alpha():
    """The box's worst design (upper corner) fails at exactly AQL: the procedure accepts ≥ 1 − α."""
    runs = 150
    outcomes = [procedure(limit_state(PC * MARGIN, HI, 2000 + s)) for s in range(runs)]
    accepted = sum(a for a, _, _ in outcomes)
    assert binom.cdf(accepted, runs, 1 - ALPHA) >= LEVEL, f"only {accepted} of {runs} accepted"


@pytest.mark.slow
def test_whole_procedure__boundary_inside_the_box__accepts_good_designs_near_the_true_optimum():
    """Pc reached at the box centre: accepted designs fail at ≥ Pc at most β of the runs, the
    procedure accepts ≥ 1 − α of them, and f is within 10 % of the best grid point of rate ≤ AQL."""
    runs = 150
    xc = 0.5 * (LO + HI)
    a = a_for(PC, xc)
    outcomes = [procedure(LinearGaussianLimitState(a, B, LO, HI, W, STEP, PLAN.n, 3000 + s)) for s in range(runs)]
    accepted = [x for ok, x, _ in outcomes if ok]
    bad = sum(1 for ok, _, p in outcomes if ok and p >= PC)
    assert binom.sf(bad - 1, runs, BETA) >= LEVEL
    assert binom.cdf(len(accepted), runs, 1 - ALPHA) >= LEVEL
    grid = np.stack(np.meshgrid(*[np.arange(0.1, 1.0001, STEP)] * 3, indexing="ij"), -1).reshape(-1, 3)
    p = ndtr(-a / np.sqrt(((B * grid) ** 2).sum(axis=1)))
    best = (grid[p <= PC * MARGIN] @ W).max()
    assert np.median([W @ x for x in accepted]) >= 0.9 * best


class ModifiedLimitState(LinearGaussianLimitState):
    """The linear-Gaussian limit state with a fourth variable outside f (weight 0, like the class-2
    modification): g = a − Σ b_j·x_j·Z_j − k·x_3. At x_3's box centre every reducer fails; at its
    lower end the problem is the plain one."""

    def __init__(self, a, k, seed, n_stream=PLAN.n):
        super().__init__(a, B, np.r_[LO, 0.0], np.r_[HI, 1.0], np.r_[W, 0.0], STEP, n_stream, seed)
        self.k = float(k)

    def p_fail(self, x) -> float:
        x = np.asarray(x, float)
        return float(ndtr(-(self.a - self.k * x[3]) / math.sqrt(float(np.sum((self.b * x[:3]) ** 2)))))

    def _g(self, Z, x):
        x = np.asarray(x, float)
        return self.a - Z @ (self.b * x[:3]) - self.k * x[3]

    def _grad(self, Z):
        return np.concatenate([-Z * self.b, np.full((Z.shape[0], 1), -self.k)], axis=1)[:, None, :]

    def models(self, x, idx):
        Z = self.Z[idx]
        return self._g(Z, x)[:, None], self._grad(Z)

    def fresh_models(self, x, attempt: int, idx):
        Z = self._draws(1 + attempt, int(np.max(idx)) + 1)[idx]
        return self._g(Z, x)[:, None], self._grad(Z)


def test_start__a_weight_zero_variable_whose_box_centre_fails_everything__starts_where_it_does_not():
    """The class-2 defect: the modification at its box centre failed every reducer, so the search
    returned "no point accepted" at once. The start screen picks the weight-0 value of fewest failures."""
    a = a_for(PC * MARGIN, HI)
    ls = ModifiedLimitState(a, k=4 * a, seed=5)
    assert ls.p_fail(np.r_[LO, 0.5]) > 0.5  # the old start: the box centre of x_3
    grid = DesignGrid.of(ls.lower, ls.upper, ls.step)
    x0, note = choose_start(ls, grid, ALLOW)
    assert x0[3] == 0.0 and np.array_equal(x0[:3], LO) and "fewest estimated failures" in note
    o = sound_optimize(ls, PLAN)
    assert o.feasible, o.message
    assert ls.p_fail(o.x) <= PC and W @ o.x[:3] > W @ LO
    r = verify_and_repair(ls, o.x, PLAN, ATTEMPTS, o.allowed)
    assert r.passed


class Interrupted(Exception):
    pass


def test_journal__an_interrupted_search_resumes_from_its_last_completed_pass_to_the_same_result():
    def search(store, stop_after=None, computed=None):
        ls = limit_state(PC, 0.5 * (LO + HI), seed=11)
        decide = ls.decide

        def counted(x, idx):
            computed.append(tuple(x))
            return decide(x, idx)

        if computed is not None:
            ls.decide = counted

        def on_pass(p):
            if stop_after is not None and len(passes) == stop_after:
                raise Interrupted
            passes.append(p)

        passes = []
        return sound_optimize(ls, PLAN, on_pass=on_pass, store=store), passes

    whole, whole_passes = search(None)
    assert whole.feasible and len(whole.passes) >= 3
    store = MemoryStore()
    with pytest.raises(Interrupted):
        search(store, stop_after=2)
    assert {"pass-0", "pass-1", "pass-2"} <= set(store.saved)  # saved before the interruption
    computed = []
    again, again_passes = search(store, computed=computed)
    assert np.array_equal(again.x, whole.x) and again.message == whole.message
    assert [p.x.tolist() for p in again.passes] == [p.x.tolist() for p in whole.passes]
    assert [p.failures.tolist() for p in again.passes] == [p.failures.tolist() for p in whole.passes]
    assert [p.replayed for p in again.passes[:3]] == [True] * 3 and not any(p.replayed for p in again.passes[3:])
    assert {tuple(x) for x in computed} == {tuple(p.x) for p in whole.passes[3:]}  # the three not recomputed


# --- the same procedure on the reducer, through the CLI -------------------------------------------
def _cyclo(*args, code=0):
    from typer.testing import CliRunner

    from pipelines.cli import app

    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == code, (result.stdout, result.stderr)
    return result


EXAMPLE = "data/examples/optimize_class1_set1.toml"
SMALL = ["--set", "optimize.max_failure_rate=0.05", "--set", "optimize_bounds.D_A=[0.01,0.03]",
         "--set", "optimize_bounds.Fp=[0.01,0.03]"]


@pytest.mark.slow
def test_margin_driver__reducer_recommendation_verified_under_the_plan_and_recorded(tmp_path):
    import json

    from pipelines.lake import Lake

    lake = tmp_path / "lake"
    s = json.loads(_cyclo("optimize", "--config", EXAMPLE, *SMALL, "--lake", lake, "--json").stdout)
    plan = choose_plan(0.05, consumer_risk=split_consumer_risk(0.05, 3))
    assert s["driver"] == "margin" and s["samples"] >= plan.n
    assert (s["plan"]["n"], s["plan"]["c"]) == (plan.n, plan.c) and s["stream_allowance"] == stream_allowance(s["samples"], plan)
    assert s["optimum"] is not None
    r = s["recommendation"]
    v = r["verifications"][-1]
    assert r["verdict"] == "PASS" == v["verdict"] and v["n"] == plan.n and v["plan"]["n"] == plan.n
    assert v["ke"]["failures"] <= plan.c and v["backlash"]["failures"] <= plan.c
    seeds = [w["seed"] for w in r["verifications"]]
    assert len(set(seeds)) == len(seeds)  # every attempt its own fresh stream
    assert abs(r["objective_mm"] - sum(W * v for W, v in zip([10, 1, 1, 2, 2, 3], r["tolerance_zones_mm"].values()))) < 1e-9
    rows = Lake(lake).read("optimize_evaluations", s["run_id"])
    assert rows.height == s["evaluations"] and rows["is_feasible"].any()


def test_margin_driver__nothing_feasible_says_so_and_exits_3(tmp_path):
    out = _cyclo("optimize", "--config", EXAMPLE, *SMALL, "--set", "limits.backlash_arcsec=50", "--lake",
                 tmp_path / "lake", code=3).stdout
    assert "no feasible point found" in out


CLASS2 = "data/examples/optimize_class2.toml"


@pytest.mark.slow
def test_margin_driver__class2_whose_modification_box_centre_fails_every_reducer__finds_a_feasible_point(tmp_path):
    """The defect of docs/recommendations_measured.md §2: at the box centre of the modification
    (dRrp − dRp = 0.016 mm) every reducer fails backlash, and the driver said "no feasible point"."""
    import json

    lake = tmp_path / "lake"
    s = json.loads(_cyclo("optimize", "--config", CLASS2, *SMALL, "--lake", lake, "--json").stdout)
    assert s["optimum"] is not None and s["recommendation"]["verdict"] == "PASS"
    assert "start: the lowest zones with dRp" in s["driver_message"]
    r = s["recommendation"]
    assert r["dRrp_mm"] - r["dRp_mm"] < 0.016  # not the box centre's clearance


def _margin_config(tmp_path):
    from pipelines.jobs.optimize.config import load_optimize_config

    return load_optimize_config(EXAMPLE, [o for o in SMALL if o != "--set"])[1]


class Stop(Exception):
    pass


@pytest.mark.slow
def test_margin_driver__interrupted_run_resumes_from_its_journal_to_the_same_result(tmp_path):
    from pipelines.lake import Lake
    from pipelines.jobs.optimize.recorder import PassStore
    from pipelines.jobs.optimize.runner import optimize

    config = _margin_config(tmp_path)
    whole = optimize(config, Lake(tmp_path / "whole"))
    assert len(whole.records) >= 2

    def stop_after_first(progress):
        if progress.done == 1:
            raise Stop

    lake = Lake(tmp_path / "lake")
    with pytest.raises(Stop):
        optimize(config, lake, on_progress=stop_after_first)
    journal = [p for p in (lake.root / "_journal").glob("margin-*") if p.is_dir()]
    assert len(journal) == 1 and "pass-0" in PassStore(journal[0]).keys()
    again = optimize(config, lake)
    assert again.n_hot_start == 1 and [r[2] for r in again.records][:1] == [True]
    assert [r[0].x for r in again.records] == [r[0].x for r in whole.records]
    assert [(r[0].n_ke_failures, r[0].n_backlash_failures) for r in again.records] == \
        [(r[0].n_ke_failures, r[0].n_backlash_failures) for r in whole.records]
    assert again.recommendation.objective_mm == whole.recommendation.objective_mm
    assert again.committed and not list((lake.root / "_journal").glob("margin-*/*.npz"))  # removed once committed


@pytest.mark.slow
def test_margin_driver__an_uncommitted_run_is_answered_from_its_journal_fresh_verifications_included(tmp_path, monkeypatch):
    import pipelines.jobs.optimize.fresh as fresh
    from pipelines.lake import Lake
    from pipelines.jobs.optimize.runner import optimize

    config = _margin_config(tmp_path)
    lake = Lake(tmp_path / "lake")
    first = optimize(config, lake, commit=False)  # not committed: the journal stays
    assert first.n_hot_start == 0 and first.recommendation.verifications

    def no_fresh(*args, **kwargs):
        raise AssertionError("a journalled fresh verification was computed again")

    monkeypatch.setattr(fresh, "fresh_verification", no_fresh)
    again = optimize(config, lake)
    assert again.run_id == first.run_id and again.n_hot_start == len(again.records) == len(first.records)
    a, b = first.recommendation, again.recommendation
    assert (a.objective_mm, a.tolerances, a.modification) == (b.objective_mm, b.tolerances, b.modification)
    assert [(v.seed, v.n, v.ke.failures, v.backlash.failures, v.verdict, v.failed[0].tolist(), v.failed[1].tolist())
            for v in a.verifications] == \
        [(v.seed, v.n, v.ke.failures, v.backlash.failures, v.verdict, v.failed[0].tolist(), v.failed[1].tolist())
         for v in b.verifications]
    assert again.committed
