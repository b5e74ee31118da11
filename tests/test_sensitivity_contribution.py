"""Variance contributions of a Monte Carlo run: against a pick-freeze estimate, one-error runs,
errors read back from geometry, and queries/contribution.sql's Pareto order."""
from __future__ import annotations

import numpy as np
import polars as pl
import pytest

from engine.batch import evaluate
from engine.geometry import Design, Modification, geometry_from_errors
from pipelines.jobs.sample import write_samples
from pipelines.settings.config import load_config
from pipelines.jobs.evaluate import EvaluationSettings, evaluate_run
from pipelines.lake import Lake
from pipelines.lake.convert import design_to_table
from pipelines.model.sampling import Tolerances, errors_from_draws, standard_draws
from pipelines.jobs.sensitivity.contribution import ERRORS, contribution_run, contribution_table, errors_from_geometry
from pipelines.jobs.sensitivity.queries import run_query

N = 1000
SEED = 5
SETTINGS = EvaluationSettings(step_deg=10.0)  # the thesis's optimisation grid (§4.4)
CLASS1 = {"A_Rrp": 0.0025, "A_Rp": 0.0015, "Re": 0.0015, "D_A": 0.0122, "Fp": 0.0167, "A_A": 0.0043}


def _mc(lake, tolerances=CLASS1, samples=N, seed=SEED):
    sets = [f"tolerances.{k}={v}" for k, v in tolerances.items()]
    cfg = load_config(None, {"sampling.samples": samples, "sampling.seed": seed}, sets)
    run = write_samples(lake, cfg)["run_id"]
    evaluate_run(lake, run, SETTINGS)
    return run, cfg


@pytest.fixture(scope="module")
def class1(tmp_path_factory):
    lake = Lake(tmp_path_factory.mktemp("lake"))
    run, cfg = _mc(lake)
    out = contribution_run(lake, run)
    return lake, run, cfg, out


def _shares(df, response):
    rows = df.filter(pl.col("response") == response)
    return dict(zip(rows["error"], rows["share_of_variance"]))


def test_contribution_sql_is_pareto_sorted_and_adds_to_one(class1):
    lake, run, _, out = class1
    df = run_query(lake, "contribution", source_run_id=run)
    assert set(df["run_id"]) == {out}
    for response in ("max_ke_arcsec", "max_backlash_arcsec"):
        rows = df.filter(pl.col("response") == response).sort("pareto_rank")
        assert rows["error"].to_list()[-1] == "interactions"
        errors = rows.filter(pl.col("error") != "interactions")["share_of_variance"].to_numpy()
        assert np.all(np.diff(errors) <= 0)
        assert rows["cumulative_share_pct"][-1] == pytest.approx(100.0)
        assert rows["n_samples"][0] == N
        assert set(rows["error"]) == {*ERRORS, "interactions"}
    assert "errors from draws" in df["method"][0]


def test_shares_match_a_pick_freeze_estimate(class1):
    """S_G = Cov(Y, Y′)/Var(Y) where Y′ keeps error G and redraws the others (independent seed)."""
    lake, run, cfg, out = class1
    df = run_query(lake, "contribution", run_id=out)
    design = Design(10, 30.0, 3.0, 1.1)
    mod = Modification(cfg.modification.dRp, cfg.modification.dRrp)
    tol = Tolerances(**CLASS1)
    e = errors_from_draws(standard_draws(SEED, 0, N, design.np), tol)
    e2 = errors_from_draws(standard_draws(SEED + 1000, 0, N, design.np), tol)
    y = evaluate(geometry_from_errors(design, mod, **e), SETTINGS.grid_deg())
    for group, keep in (("Fp", ("Fp",)), ("D_A", ("D_A",)), ("A_Rrp", ("A_Rrp",))):
        mixed = {k: (e[k] if k in keep else e2[k]) for k in e}
        y2 = evaluate(geometry_from_errors(design, mod, **mixed), SETTINGS.grid_deg())
        for response in ("max_ke_arcsec", "max_backlash_arcsec"):
            a, b = y[response], y2[response]
            terms = (a - a.mean()) * (b - b.mean()) / a.var()
            estimate, se = terms.mean(), terms.std() / np.sqrt(N)
            assert abs(_shares(df, response)[group] - estimate) < 3 * se + 0.01, (group, response)


def test_a_run_with_one_error_gives_it_everything(tmp_path):
    """Only Fp has a tolerance zone: Fp explains max KE and max backlash (V-shaped, caught by |Fp|)."""
    lake = Lake(tmp_path / "lake")
    only = {k: (CLASS1[k] if k == "Fp" else 0.0) for k in CLASS1}
    run, _ = _mc(lake, only, samples=300)
    df = run_query(lake, "contribution", run_id=contribution_run(lake, run))
    for response in ("max_ke_arcsec", "max_backlash_arcsec"):
        shares = _shares(df, response)
        assert shares["Fp"] > 0.95
        assert all(abs(shares[k]) < 0.02 for k in ERRORS if k != "Fp")


def test_errors_read_back_from_geometry_agree_with_the_draws(class1, tmp_path):
    """An ingest-like run (same parts, no seed): D_A, Fp, A_A and A_Rrp are read back exactly from
    the geometry, A_Rp and Re as the radial and tangential deviations; the shares of the errors
    read back exactly agree with the Monte Carlo run's (the joint fit differs only through A_Rp, Re)."""
    lake, run, cfg, out = class1
    design = Design(10, 30.0, 3.0, 1.1)
    g = geometry_from_errors(design, Modification(0.02, 0.03), **(e := errors_from_draws(
        standard_draws(SEED, 0, 50, design.np), Tolerances(**CLASS1))))
    back = errors_from_geometry(g, design)
    for k in ("D_A", "Fp", "A_A", "A_Rrp"):
        np.testing.assert_allclose(back[k], e[k], rtol=0, atol=1e-12)
    np.testing.assert_allclose(back["A_Rp"], e["A_Rp"] - e["Re"] * np.sin(e["Re_theta"]), atol=1e-12)
    np.testing.assert_allclose(back["Re_t"], e["Re"] * np.cos(e["Re_theta"]), atol=1e-12)
    samples = lake.read("samples", run)
    design_row = lake.read("designs", run)
    with lake.run("ingest", {"copied_from": run}) as w:
        w.write("designs", design_row.drop("run_id"))
        w.write("samples", samples.drop("run_id"))
    evaluate_run(lake, w.run_id, SETTINGS)
    from_geometry = contribution_table(lake, w.run_id)
    assert "errors from geometry" in from_geometry.column("method")[0].as_py()
    geo = pl.from_arrow(from_geometry)
    ref = lake.read("contributions", out)
    for response in ("max_ke_arcsec", "max_backlash_arcsec"):
        a, b = _shares(geo, response), _shares(ref, response)
        for k in ("D_A", "Fp", "A_A", "A_Rrp"):
            assert a[k] == pytest.approx(b[k], abs=0.005)


def test_a_run_without_results_is_refused_with_a_hint(tmp_path):
    lake = Lake(tmp_path / "lake")
    cfg = load_config(None, {"sampling.samples": 60, "sampling.seed": 1}, [])
    run = write_samples(lake, cfg)["run_id"]
    with pytest.raises(ValueError, match=f"cyclo evaluate {run}"):
        contribution_run(lake, run)
    with lake.run("ingest", {}) as w:
        w.write("designs", design_to_table(Design(10, 30.0, 3.0, 1.1), Modification(0.02, 0.03)))
    with pytest.raises(ValueError, match="has no results"):
        contribution_run(lake, w.run_id)
    assert lake.runs("contribution").height == 0
