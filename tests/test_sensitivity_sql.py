"""queries/sensitivity*.sql on a real lake: slopes, R², sides and local slopes equal numpy's."""
from __future__ import annotations

import numpy as np
import polars as pl
import pytest

from pipelines.lake import Lake
from pipelines.jobs.sensitivity.queries import run_query
from pipelines.jobs.sensitivity.run import InputOverride, run_sweeps
from pipelines.jobs.sensitivity.spec import parse_sweep
from pipelines.jobs.sensitivity.thesis import thesis_sweep

COARSE = InputOverride(step_deg=5.0)


def _spec(name, axes, modification=None):
    raw = {"name": name, "axis": axes}
    if modification is not None:
        raw["base"] = {"modification": modification}
    return parse_sweep(raw, f"<{name}>")


@pytest.fixture(scope="module")
def lake(tmp_path_factory):
    lake = Lake(tmp_path_factory.mktemp("lake"))
    # interferes above the nominal radius: pins bigger than the unmodified profile allows
    mixed = _spec("mixed", [{"parameter": "pin_radius", "start": 2.995, "stop": 3.003, "step": 0.001}])
    grid = _spec("grid", [{"parameter": "Fp", "start": -0.004, "stop": 0.004, "step": 0.002},
                          {"parameter": "A_A", "start": -0.002, "stop": 0.002, "step": 0.001}],
                 {"dRp": 0.01, "dRrp": 0.03})
    first = run_sweeps(lake, [thesis_sweep("pitch_error"), mixed, grid], override=COARSE, progress=False)
    other = run_sweeps(lake, [thesis_sweep("crank_eccentricity")], override=COARSE, progress=False)
    return lake, first, other


def _data(lake, run_id, sweep, target):
    sp = lake.read("sweep_points", run_id).filter((pl.col("sweep_name") == sweep) & (pl.col("target") == target))
    res = lake.read("results", run_id)
    return sp.join(res, on="sample_index").sort("value")


def _r2(x, y):
    return np.corrcoef(x, y)[0, 1] ** 2


def test_slopes_and_r2_equal_numpy(lake):
    lake, run_id, _ = lake
    fits = run_query(lake, "sensitivity", run_id=run_id)
    d = _data(lake, run_id, "pitch_error", "Fp")
    x_um = d["value"].to_numpy() * 1000.0
    for side, mask in (("all", np.ones(len(x_um), bool)), ("below_base", x_um <= 0), ("above_base", x_um >= 0)):
        row = fits.filter((pl.col("sweep_name") == "pitch_error") & (pl.col("side") == side)).row(0, named=True)
        for short, col in (("ke", "max_ke_arcsec"), ("backlash", "max_backlash_arcsec")):
            y = d[col].to_numpy()[mask]
            slope = np.polyfit(x_um[mask], y, 1)[0]
            assert row[f"slope_{short}_arcsec_per_um"] == pytest.approx(slope, rel=1e-9, abs=1e-12)
            assert row[f"r2_{short}"] == pytest.approx(_r2(x_um[mask], y), rel=1e-9, abs=1e-12)
        assert row["n_points"] == mask.sum()


def test_interfering_points_are_counted_and_left_out(lake):
    lake, run_id, _ = lake
    row = run_query(lake, "sensitivity", run_id=run_id, sweep="mixed").row(0, named=True)
    d = _data(lake, run_id, "mixed", "pin_radius")
    bad = d["is_interfering"].to_numpy()
    assert bad.sum() == 3 and row["n_interfering"] == 3 and row["n_points"] == d.height
    ok = ~bad
    x_um = d["value"].to_numpy()[ok] * 1000.0
    expected = np.polyfit(x_um, d["max_backlash_arcsec"].to_numpy()[ok], 1)[0]
    assert row["slope_backlash_arcsec_per_um"] == pytest.approx(expected, rel=1e-9)
    assert row["side"] == "all"  # rows come whole-sweep first, then each side of the base value
    points = run_query(lake, "sensitivity_points", run_id=run_id, sweep="mixed")
    assert points.filter(pl.col("is_interfering"))["max_ke_arcsec"].null_count() == 3


def test_a_full_grid_gives_each_axis_its_additive_slope(lake):
    """Full factorial: the pooled slope on one axis equals its coefficient in y ~ a + b·x1 + c·x2."""
    lake, run_id, _ = lake
    fits = run_query(lake, "sensitivity", run_id=run_id, sweep="grid").filter(pl.col("side") == "all")
    sp = lake.read("sweep_points", run_id).filter(pl.col("sweep_name") == "grid")
    wide = (sp.pivot(on="target", index="sample_index", values="value")
            .join(lake.read("results", run_id), on="sample_index"))
    X = np.column_stack([np.ones(wide.height), wide["Fp"].to_numpy() * 1000, wide["A_A"].to_numpy() * 1000])
    coef = np.linalg.lstsq(X, wide["max_ke_arcsec"].to_numpy(), rcond=None)[0]
    for target, c in (("Fp", coef[1]), ("A_A", coef[2])):
        assert fits.filter(pl.col("target") == target)["slope_ke_arcsec_per_um"][0] == pytest.approx(c, rel=1e-9)


def test_local_slope_is_the_central_difference(lake):
    lake, run_id, _ = lake
    points = run_query(lake, "sensitivity_points", run_id=run_id, sweep="pitch_error").sort("step_index")
    x = points["value"].to_numpy() * 1000.0
    y = points["max_ke_arcsec"].to_numpy()
    central = (y[2:] - y[:-2]) / (x[2:] - x[:-2])
    np.testing.assert_allclose(points["local_slope_ke_arcsec_per_um"].to_numpy()[1:-1], central, rtol=1e-12)
    assert points["local_slope_ke_arcsec_per_um"][0] == pytest.approx((y[1] - y[0]) / (x[1] - x[0]))
    grid = run_query(lake, "sensitivity_points", run_id=run_id, sweep="grid")
    assert grid.filter(pl.col("axis") == 1)["other_step_index"].n_unique() == 5


def test_queries_keep_runs_apart(lake):
    lake, first, other = lake
    both = run_query(lake, "sensitivity")
    assert set(both["run_id"]) == {first, other}
    only = run_query(lake, "sensitivity", run_id=other)
    assert set(only["sweep_name"]) == {"crank_eccentricity"}
    assert only.filter(pl.col("side") == "all")["n_points"][0] == thesis_sweep("crank_eccentricity").n_points


def test_results_record_the_grid_and_point_to_their_own_samples(lake):
    lake, run_id, _ = lake
    res = lake.read("results", run_id)
    assert (res["sample_run_id"] == run_id).all() and (res["step_deg"] == 5.0).all()
    assert res["sample_index"].sort().to_list() == lake.read("samples", run_id)["sample_index"].sort().to_list()
    assert lake.read("designs", run_id).height == 0  # sweeps with different modifications: no single design row
