"""queries/*.sql on real DuckDB over a real parquet lake, checked against polars / numpy."""
from __future__ import annotations


import numpy as np
import polars as pl
import pytest
import scipy.stats
from hypothesis import given, settings
from hypothesis import strategies as st

from pipelines.settings.config import load_config
from pipelines.jobs.evaluate import EvaluationSettings, evaluate_run
from pipelines.lake import Lake
from pipelines.lake.convert import results_to_table
from pipelines.lake.queries import QueryError, bind, convert_value, list_queries, load_query, run_query
from pipelines.jobs.sample import write_samples



def _synthetic(run, n, rng, ke_limit, bl_limit, interfering_fraction=0.1, all_bad=0):
    ke = rng.gamma(4.0, 12.0, n)
    bl = rng.normal(450.0, 25.0, n)
    n_bad = rng.binomial(3, interfering_fraction, n)
    ke[:all_bad], bl[:all_bad] = np.nan, np.nan  # every angle interferes: null maxima
    n_bad[:all_bad] = 37
    out = {"max_ke_arcsec": ke, "max_backlash_arcsec": bl, "n_interfering_angles": n_bad,
           "min_clearance_mm": rng.normal(0.01, 0.005, n), "is_interfering": n_bad > 0}
    run.write("results", results_to_table(out, sample_run_id="synthetic", sample_index=np.arange(n),
                                          serial=[None] * n, solver="exact", start_deg=0, stop_deg=360,
                                          step_deg=10, ke_limit_arcsec=ke_limit, backlash_limit_arcsec=bl_limit))


@pytest.fixture(scope="module")
def lake(tmp_path_factory):
    lake = Lake(tmp_path_factory.mktemp("lake"))
    rng = np.random.default_rng(20160101)
    with lake.run("synthetic", {"case": "mixed"}, run_id="syn-mixed") as run:
        _synthetic(run, 1500, rng, 60.0, 480.0, all_bad=7)
    with lake.run("synthetic", {"case": "clean"}, run_id="syn-clean") as run:
        _synthetic(run, 1000, rng, 1e6, 1e6, interfering_fraction=0.0)
    with lake.run("synthetic", {"case": "no limits"}, run_id="syn-nolimits") as run:
        _synthetic(run, 300, rng, None, None)
    cfg = load_config(assignments=["sampling.samples=150", "sampling.seed=3", "modification.dRp=0.005",
                                   "modification.dRrp=0.01"])
    s = write_samples(lake, cfg, run_id="mc")
    evaluate_run(lake, s["run_id"], EvaluationSettings("exact", 0, 360, 30, 60.0, 260.0), run_id="mc-eval")
    return lake


def _clopper_pearson(k, n, level=0.95):
    """Exact two-sided interval, independently of pipelines.jobs.reliability (scipy's binomtest)."""
    ci = scipy.stats.binomtest(k, n).proportion_ci(confidence_level=level, method="exact")
    return ci.low, ci.high


def _polars_reliability(df: pl.DataFrame) -> dict:
    """The same rates, computed independently from the raw columns (DESIGN.md §5 rule)."""
    out = {}
    for (run_id,), g in df.group_by("run_id"):
        ke_lim, bl_lim = g["ke_limit_arcsec"][0], g["backlash_limit_arcsec"][0]
        bad = g["is_interfering"]
        n = g.height
        ok = g.filter(~pl.col("is_interfering"))
        row = {"n_samples": n, "n_interfering": int(bad.sum())}
        for key, col, lim in (("ke", "max_ke_arcsec", ke_lim), ("backlash", "max_backlash_arcsec", bl_lim)):
            values = ok[col]
            mean, sd = values.mean(), values.std(ddof=1)
            if lim is None:
                row.update({f"n_{key}_failures": None, f"{key}_failure_rate": None, f"{key}_failure_ppm": None,
                            f"{key}_failure_rate_lower": None, f"{key}_failure_rate_upper": None,
                            f"ppk_{key}": None, f"cpk_{key}": None, f"mean_max_{key}_arcsec": mean})
                continue
            k = int((bad | g[col].fill_null(float("inf")).gt(lim)).sum())
            lo, hi = _clopper_pearson(k, n)
            row.update({f"n_{key}_failures": k, f"{key}_failure_rate": k / n, f"{key}_failure_ppm": 1e6 * k / n,
                        f"{key}_failure_rate_lower": lo, f"{key}_failure_rate_upper": hi,
                        f"ppk_{key}": (lim - mean) / (3 * sd), f"cpk_{key}": None,  # no weeks of measurement
                        f"mean_max_{key}_arcsec": mean, f"std_max_{key}_arcsec": sd})
        out[run_id] = row
    return out


def test_reliability__sql_rates_equal_a_polars_computation(lake):
    sql = run_query(lake, "reliability")
    expected = _polars_reliability(lake.read("results"))
    assert sorted(sql["run_id"].to_list()) == sorted(expected)
    for row in sql.iter_rows(named=True):
        exp = expected[row["run_id"]]
        for key, value in exp.items():
            if value is None:
                assert row[key] is None, (row["run_id"], key)
            elif isinstance(value, int):
                assert row[key] == value, (row["run_id"], key)
            else:
                rel = 1e-9 if key.endswith(("_lower", "_upper")) else 1e-12  # two root finders for the bounds
                assert row[key] == pytest.approx(value, rel=rel, abs=1e-15), (row["run_id"], key)
    mixed = sql.filter(pl.col("run_id") == "syn-mixed").row(0, named=True)
    assert 0 < mixed["n_ke_failures"] < 1500 and mixed["n_interfering"] > 7


def test_reliability__clopper_pearson_bound_for_zero_failures_is_the_closed_form(lake):
    row = run_query(lake, "reliability", {"run_id": "syn-clean"}).row(0, named=True)
    assert row["n_ke_failures"] == 0 and row["ke_failure_rate_lower"] == 0.0
    n = 1000
    assert row["ke_failure_rate_upper"] == pytest.approx(1 - 0.025 ** (1 / n), rel=1e-9)  # ≈ 0.37 %


def test_reliability__limit_parameters_override_the_recorded_limits(lake):
    row = run_query(lake, "reliability", {"run_id": "syn-nolimits", "ke_limit_arcsec": "50",
                                          "backlash_limit_arcsec": 450.0}).row(0, named=True)
    df = lake.read("results", "syn-nolimits")
    bad = df["is_interfering"]
    assert row["n_ke_failures"] == int((bad | df["max_ke_arcsec"].gt(50.0)).sum())
    assert row["n_backlash_failures"] == int((bad | df["max_backlash_arcsec"].gt(450.0)).sum())
    assert row["ke_limit_arcsec"] == 50.0


def test_verification__table_4_10_columns_equal_polars(lake):
    ver = run_query(lake, "verification")
    df = lake.read("results")
    for row in ver.iter_rows(named=True):
        g = df.filter(pl.col("run_id") == row["run_id"])
        assert row["n_samples"] == g.height
        assert row["n_interfering"] == g["is_interfering"].sum()
        assert row["max_max_ke_arcsec"] == g["max_ke_arcsec"].max()
        assert row["max_max_backlash_arcsec"] == g["max_backlash_arcsec"].max()
        if g["is_ke_failure"].null_count() == 0:
            assert row["n_ke_failures"] == g["is_ke_failure"].sum()
            assert row["ke_reliability_pct"] == pytest.approx(100 * (1 - g["is_ke_failure"].mean()), rel=1e-12)
        else:
            assert row["n_ke_failures"] is None and row["ke_reliability_pct"] is None
    mc = ver.filter(pl.col("run_id") == "mc-eval").row(0, named=True)
    assert (mc["dRp_mm"], mc["dRrp_mm"], mc["tz_A_Rrp_mm"]) == (0.005, 0.01, 0.0025)  # the designs join


@pytest.mark.parametrize("bins", [1, 7, 30])
def test_distribution__bins_equal_numpy_histogram(lake, bins):
    dist = run_query(lake, "distribution", {"run_id": "syn-mixed", "bins": bins})
    df = lake.read("results", "syn-mixed")
    for metric in ("max_ke_arcsec", "max_backlash_arcsec"):
        d = dist.filter(pl.col("metric") == metric).sort("bin_index")
        values = df[metric].drop_nulls().to_numpy()
        counts, edges = np.histogram(values, bins=bins, range=(values.min(), values.max()))
        assert d["n_samples"].to_list() == counts.tolist()
        np.testing.assert_allclose(d["bin_low_arcsec"], edges[:-1], rtol=1e-12)
        assert d["n_null"][0] == df[metric].null_count() == 7
        assert d["fraction"].sum() == pytest.approx(1.0)


def test_every_query_file_has_a_header_matching_its_parameters():
    queries = list_queries()
    assert {"reliability", "verification", "distribution", "runs"} <= set(queries)
    for q in queries.values():
        assert q.grain and q.description, q.name


def test_bind__rejects_unknown_and_badly_typed_parameters():
    q = load_query("distribution")
    with pytest.raises(QueryError, match="unknown parameter 'bin'"):
        bind(q, {"bin": "3"})
    with pytest.raises(QueryError, match="bins: expected an integer"):
        bind(q, {"bins": "3.5"})
    with pytest.raises(QueryError, match="bins: must be >= 1"):
        bind(q, {"bins": "0"})
    assert bind(q, {}) == {"run_id": None, "bins": 30}


@settings(max_examples=200, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_convert_value__doubles_round_trip_through_text(x):
    assert convert_value(repr(x), "DOUBLE", "p") == x


@pytest.mark.parametrize("text", ["1\x1f", "\x1c2", "3\x00"])
def test_convert_value__control_characters_are_not_blanks(text):
    with pytest.raises(QueryError, match="expected an integer"):
        convert_value(text, "INTEGER", "query q parameter bins")


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=12))
def test_convert_value__integers_accept_only_integer_text(text):
    try:
        value = convert_value(text, "INTEGER", "query q parameter bins")
    except QueryError as exc:
        assert "parameter bins" in str(exc)
    else:
        assert value is None or value == int(text)


def test_every_query_runs_on_a_lake_without_its_runs_in_every_format(tmp_path):
    """In a fresh `cyclo` process (only the CLI's imports): no missing-table errors, zero rows; a
    required run id that is not in the lake is an error naming it."""
    import json
    import subprocess
    import sys

    script = """
import json, sys
from typer.testing import CliRunner
from pipelines.cli import app
from pipelines.lake.queries import list_queries
out = {}
for name, q in list_queries().items():
    params = [a for p in q.params if p.required for a in ("-p", f"{p.name}=nothing")]
    for fmt in ("table", "csv", "json"):
        r = CliRunner().invoke(app, ["query", name, "--lake", sys.argv[1], "-f", fmt, *params])
        out[f"{name} {fmt}"] = [r.exit_code, r.output]
print(json.dumps(out))
"""
    (tmp_path / "lake" / "runs").mkdir(parents=True)  # an empty lake
    r = subprocess.run([sys.executable, "-c", script, str(tmp_path / "lake")], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert len(out) == 3 * len(list_queries())
    needs_run = {name for name, q in list_queries().items() if any(p.required for p in q.params)}
    for key, (code, text) in out.items():
        name, fmt = key.split()
        if name in needs_run:
            assert code == 2 and "'nothing' is not in the lake" in text, (key, text)
            continue
        assert code == 0, (key, text)
        if name == "columns":  # the schema's docs, not data of runs
            assert "min_clearance_mm" in text, key
            continue
        if fmt == "json":
            assert json.loads(text) == [], key
        elif fmt == "table":
            assert text.strip() == "(no rows)", key
        else:  # csv: the header line only
            assert text.count("\n") == 1 and "," in text, (key, text)
