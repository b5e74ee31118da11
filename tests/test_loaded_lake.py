"""``cyclo evaluate`` with ``[loaded]`` (issue 20, point 1): the loaded summary columns per reducer in the
results, for every reducer kind (one disk, two disks with output pins, traced disks), through the executor
(the same task on threads and on Dask), nullable (older lakes and runs without ``[loaded]`` read as null)."""
from __future__ import annotations

import json
import math
import shutil
import threading
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from engine import Design, Modification
from engine.loaded import analyze_loaded, geometry_loaded_summaries, loaded_spec
from engine.measured_profile import synthetic_trace
from engine.records import assembly_batch, one, single_disk_batch, traces_of
from pipelines.cli import app
from pipelines.executor import LocalExecutor
from pipelines.jobs.evaluate import EvaluationSettings, evaluate_run
from pipelines.jobs.ingest.traces import write_trace_csv
from pipelines.jobs.sample import write_samples
from pipelines.lake import Lake
from pipelines.lake.assembly_convert import table_to_assembly
from pipelines.lake.convert import table_to_geometry
from pipelines.lake.schema import LOADED_RESULT_COLUMNS
from pipelines.model.measured_eval import measured_profiles
from pipelines.settings.config import load_config

ROOT = Path(__file__).resolve().parents[1]
LOADED = {"rated_torque_Nm": 50.0, "face_width_mm": 10.0, "lost_motion_arcmin": 7.8, "allowable_hertz_MPa": 1900.0,
          "step_deg": 30.0}
SPEC = loaded_spec({k: v for k, v in LOADED.items() if k != "step_deg"})
GRID = np.arange(0.0, 361.0, 30.0)
#: the lake's columns and the kernel's keys
KEYS = {"max_lost_motion_arcmin": "max_lost_motion_arcmin", "min_rigidity_Nm_per_arcmin": "min_rigidity_Nm_per_arcmin",
        "max_hertz_pressure_MPa": "max_hertz_pressure_MPa", "max_contact_force_N": "max_contact_force_N",
        "min_loaded_pins": "min_loaded_pins", "is_preloaded": "is_preloaded", "preload_N": "preload_N",
        "n_loaded_unsolved_angles": "n_unsolved_angles"}
SETTINGS = EvaluationSettings(step_deg=10.0, loaded=LOADED)


def _loaded_config(*extra, samples=8):
    return load_config(assignments=[f"sampling.samples={samples}", "sampling.step_deg=10.0", "sampling.maxima=grid",
                                    *(f"loaded.{k}={v}" for k, v in LOADED.items()), *extra])


@pytest.fixture(scope="module")
def mc(tmp_path_factory):
    lake = Lake(tmp_path_factory.mktemp("loaded-mc") / "lake")
    run = write_samples(lake, _loaded_config(), run_id="mc")["run_id"]
    return lake, run


def _results(lake, run_id):
    return lake.read("results", run_id).sort("sample_index")


def test_evaluate_with_loaded__each_reducers_summary_off_the_calling_thread_the_same_on_any_partition(mc):
    lake, run = mc
    threads_seen, lock = set(), threading.Lock()

    def counted(*args, **kw):
        from pipelines.executor.tasks import reducer_partition

        with lock:
            threads_seen.add(threading.current_thread() is threading.main_thread())
        return reducer_partition(*args, **kw)

    with LocalExecutor(2, partition_rows=3) as ex:
        ex.reducer_task = counted
        split = evaluate_run(lake, run, SETTINGS, executor=ex, run_id="e-split")
    alone = evaluate_run(lake, run, SETTINGS, threads=1, run_id="e-alone")
    assert threads_seen == {False}  # on the executor's slots, never on the calling thread
    a, b = _results(lake, split["run_id"]), _results(lake, alone["run_id"])
    assert a.drop("run_id").equals(b.drop("run_id"))  # bit-identical whatever the partitions
    # each row is its reducer's own loaded summary (the one-reducer analysis of cyclo analyze)
    samples = lake.read("samples", run).sort("sample_index")
    batch = single_disk_batch(table_to_geometry(samples.to_arrow()))
    for i in range(samples.height):
        s = analyze_loaded(one(batch, i), GRID, SPEC, 30.0, refine=False).summary()
        for col, key in KEYS.items():
            if key == "n_unsolved_angles":
                key = "n_unsolved_angles"
            assert a[col][i] == s[key], (i, col)
    assert set(a["loaded_maxima_method"]) == {"grid 30°"}
    assert a["max_lost_motion_arcmin"].null_count() == 0 and (a["max_lost_motion_arcmin"] > 0).all()
    assert lake.run_info(split["run_id"])["parameters"]["loaded"] == LOADED  # recorded with the run


def test_evaluate_without_loaded__the_columns_are_null_and_the_parameters_unchanged(mc):
    lake, run = mc
    s = evaluate_run(lake, run, EvaluationSettings(step_deg=10.0), threads=1, run_id="e-plain")
    r = _results(lake, s["run_id"])
    for col in LOADED_RESULT_COLUMNS:
        assert r[col].null_count() == r.height, col
    assert "loaded" not in lake.run_info(s["run_id"])["parameters"]


def test_results_written_before_the_loaded_columns_stay_readable(tmp_path):
    lake = Lake(tmp_path / "lake")
    run = write_samples(lake, _loaded_config(samples=3))["run_id"]
    first = evaluate_run(lake, run, EvaluationSettings(step_deg=30.0), threads=1)["run_id"]
    for f in lake.files("results", first):
        pq.write_table(pq.read_table(f).drop_columns(list(LOADED_RESULT_COLUMNS)), f)
    (lake.root / "_index.parquet").unlink()  # an older lake: its index is rebuilt from the files
    lake = Lake(lake.root)
    r = lake.read("results", first)
    assert r.height == 3 and all(r[c].null_count() == 3 for c in LOADED_RESULT_COLUMNS)
    from pipelines.lake.queries import run_query

    assert run_query(lake, "reliability", {"run_id": first}).to_dicts()[0]["n_samples"] == 3


def test_evaluate_with_loaded__two_disks_with_output_pins(tmp_path):
    lake = Lake(tmp_path / "lake")
    cfg = _loaded_config("assembly.disks=2", "assembly.nw=8", "assembly.Rw=18.0", "assembly.rw=3.0",
                         "assembly.rh=4.11", samples=3)
    run = write_samples(lake, cfg)["run_id"]
    with LocalExecutor(2, partition_rows=1) as ex:
        s = evaluate_run(lake, run, EvaluationSettings.from_config(cfg), executor=ex)
    r = _results(lake, s["run_id"])
    assemblies = table_to_assembly(lake.read("samples", run).sort("sample_index").to_arrow())
    batch = assembly_batch(assemblies)
    for i in range(r.height):
        one_disk = analyze_loaded(one(batch, i), GRID, SPEC, 30.0, refine=False).summary()
        for col, key in KEYS.items():
            assert r[col][i] == one_disk[key], (i, col)
    # two disks share the load: more pins carry it than on one disk
    assert (r["min_loaded_pins"] > 0).all()


DESIGN, MOD = Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1), Modification(0.02, 0.03)


def test_evaluate_with_loaded__traced_disks_on_their_trace(tmp_path):
    d = tmp_path / "lot"
    shutil.copytree(ROOT / "data" / "examples" / "inspection" / "csv", d)
    write_trace_csv(d / "traces.csv", {
        "D-A01": synthetic_trace(DESIGN, MOD, D_A=0.0032, Fp=-0.0019, points_per_tooth=120),
    }, unit="um")
    result = CliRunner().invoke(app, ["ingest", str(d), "-c", str(d / "cyclo.toml"), "--lake", str(tmp_path / "lake"),
                                      "--json"])
    assert result.exit_code == 0, result.output
    lake, run = Lake(tmp_path / "lake"), json.loads(result.stdout)["run_id"]
    profiles = measured_profiles(lake, run)
    assert len(profiles) == 1
    s = evaluate_run(lake, run, SETTINGS, threads=2)
    r = _results(lake, s["run_id"])
    samples = lake.read("samples", run).sort("sample_index")
    g = table_to_geometry(samples.to_arrow())
    Rp = float(lake.read("designs", run)["Rp_mm"][0])
    index = samples["sample_index"].to_list()
    (i, profile), = profiles.items()
    row = index.index(i)
    traces, rows = traces_of([profile], g.nc)
    traced = one(single_disk_batch(g[row:row + 1], slice(None), rows[:, None], traces))
    on_trace = analyze_loaded(traced, GRID, SPEC, Rp, refine=False).summary()
    plain = geometry_loaded_summaries(g[row:row + 1], GRID, SPEC, Rp)
    for col, key in KEYS.items():
        assert r[col][row] == on_trace[key], col
    assert not math.isclose(r["max_lost_motion_arcmin"][row], plain["max_lost_motion_arcmin"][0], rel_tol=1e-9)
    # the lot's page has the loaded rates too
    from pipelines.views.report import build_report

    page = Path(build_report(lake, s["run_id"], tmp_path / "rep")["html"]).read_text()
    k = int((r["max_lost_motion_arcmin"].to_numpy() > LOADED["lost_motion_arcmin"]).sum())
    assert "Under load" in page and f"<td>{k} / {r.height}</td>" in page and "lot " in page


def test_loaded_step_deg__a_bad_value_is_one_line_naming_the_key(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[loaded]\nrated_torque_Nm = 50\nface_width_mm = 10\nstep_deg = 0\n")
    result = CliRunner().invoke(app, ["sample", "-c", str(f), "--lake", str(tmp_path / "lake")])
    assert result.exit_code == 2
    assert "[loaded] step_deg" in result.output and "Traceback" not in result.output
    assert not (tmp_path / "lake" / "runs").exists() or not any((tmp_path / "lake" / "runs").iterdir())


def test_evaluate_with_loaded__on_dask_the_same_rows_as_on_threads(mc):
    pytest.importorskip("distributed")
    from pipelines.executor import DaskExecutor
    from pipelines.executor.dask_executor import start_local_cluster

    lake, run = mc
    local = evaluate_run(lake, run, SETTINGS, threads=1, run_id="e-local")
    cluster = start_local_cluster(1, timeout_s=60)
    try:
        with DaskExecutor.connect(cluster.scheduler_address, timeout_s=30, partition_rows=3) as ex:
            remote = evaluate_run(lake, run, SETTINGS, executor=ex, run_id="e-dask")
    finally:
        cluster.close()
    assert _results(lake, remote["run_id"]).drop("run_id").equals(_results(lake, local["run_id"]).drop("run_id"))


def test_loaded_reliability_sql__the_rates_of_a_numpy_count_on_the_same_rows(mc):
    """queries/loaded_reliability.sql against numpy on the results rows: failures per mode (the run's
    recorded limits, and a parameter overriding one), Clopper–Pearson intervals of pipelines.model.bounds."""
    from pipelines.lake.queries import run_query
    from pipelines.model.bounds import clopper_pearson_interval

    lake, run = mc
    if not lake.has_run("e-alone"):
        evaluate_run(lake, run, SETTINGS, threads=1, run_id="e-alone")
    r = _results(lake, "e-alone")
    lm, k, p0 = (r[c].to_numpy() for c in ("max_lost_motion_arcmin", "min_rigidity_Nm_per_arcmin",
                                            "max_hertz_pressure_MPa"))
    k_limit = float(np.median(k))
    got = run_query(lake, "loaded_reliability", {"run_id": "e-alone", "min_rigidity_Nm_per_arcmin": k_limit})
    assert got.height == 1
    row = got.to_dicts()[0]
    n = r.height
    expected = {"lost_motion": (int((lm > LOADED["lost_motion_arcmin"]).sum()), LOADED["lost_motion_arcmin"]),
                "rigidity": (int((k < k_limit).sum()), k_limit),
                "hertz": (int((p0 > LOADED["allowable_hertz_MPa"]).sum()), LOADED["allowable_hertz_MPa"])}
    assert row["n_samples"] == n and row["n_unsolved"] == 0
    assert 0 < expected["lost_motion"][0] < n and 0 < expected["hertz"][0] < n  # the limits split the sample
    for mode, (failures, _) in expected.items():
        assert row[f"n_{mode}_failures"] == failures, mode
        assert row[f"{mode}_failure_rate"] == failures / n
        lo, hi = clopper_pearson_interval(failures, n, 0.95)
        assert math.isclose(row[f"{mode}_failure_rate_lower"], lo, abs_tol=1e-12), mode
        assert math.isclose(row[f"{mode}_failure_rate_upper"], hi, abs_tol=1e-12), mode
    assert row["lost_motion_limit_arcmin"] == LOADED["lost_motion_arcmin"]
    assert row["rigidity_limit_Nm_per_arcmin"] == k_limit
    assert row["max_lost_motion_arcmin"] == lm.max() and row["min_rigidity_Nm_per_arcmin"] == k.min()
    # the Python rates of the loaded Monte Carlo agree
    from pipelines.jobs.loaded_mc import loaded_rates

    table = {c: r[c].to_numpy() for c in ("max_lost_motion_arcmin", "min_rigidity_Nm_per_arcmin",
                                          "max_hertz_pressure_MPa")}
    table["n_unsolved_angles"] = r["n_loaded_unsolved_angles"].to_numpy()
    py = loaded_rates(table, lost_motion_arcmin=LOADED["lost_motion_arcmin"], min_rigidity_Nm_per_arcmin=k_limit,
                      allowable_hertz_MPa=LOADED["allowable_hertz_MPa"])
    for mode in expected:
        assert py[mode]["failures"] == row[f"n_{mode}_failures"]
    # a run without a loaded analysis has no row; a mode without a limit has null counts
    plain = evaluate_run(lake, run, EvaluationSettings(step_deg=30.0), threads=1, run_id="e-plain2")["run_id"]
    assert run_query(lake, "loaded_reliability", {"run_id": plain}).height == 0
    none = run_query(lake, "loaded_reliability", {"run_id": "e-alone"}).to_dicts()[0]
    assert none["n_rigidity_failures"] is None and none["rigidity_failure_rate_upper"] is None


def test_show_report_and_loaded_failing_state_the_loaded_modes(mc, tmp_path):
    """`cyclo show` of a reducer prints its loaded summary and verdict, `cyclo query loaded_failing` lists
    the reducers failing a loaded mode with their causes, and the report page has the rates."""
    from pipelines.lake.queries import run_query
    from pipelines.views.query_causes import with_causes
    from pipelines.views.report import build_report

    lake, run = mc
    evaluate_run(lake, run, SETTINGS, threads=1, run_id="e-show")  # the newest evaluation: the one show takes
    r = _results(lake, "e-show")
    lm = r["max_lost_motion_arcmin"].to_numpy()
    p0 = r["max_hertz_pressure_MPa"].to_numpy()
    failing = with_causes(lake, "loaded_failing", run_query(lake, "loaded_failing", {"run_id": "e-show"}),
                          {"run_id": "e-show"})
    fails = (lm > LOADED["lost_motion_arcmin"]) | (p0 > LOADED["allowable_hertz_MPa"])
    assert sorted(failing["sample_index"].to_list()) == sorted(r["sample_index"].to_numpy()[fails].tolist())
    assert {"cause_part", "causes"} <= set(failing.columns)
    i = int(np.flatnonzero(lm > LOADED["lost_motion_arcmin"])[0])
    index = int(r["sample_index"][i])
    row = failing.filter(failing["sample_index"] == index).row(0, named=True)
    assert "lost motion" in row["failure_modes"]
    out = CliRunner().invoke(app, ["show", f"e-show:{index}", "--lake", str(lake.root)])
    assert out.exit_code == 0, out.output
    line = next(x for x in out.output.splitlines() if x.strip().startswith("loaded (grid 30°)"))
    assert "FAIL: lost motion" in line and f"{lm[i]:.2f}′ (limit {LOADED['lost_motion_arcmin']:g}′)" in line
    js = CliRunner().invoke(app, ["show", f"e-show:{index}", "--lake", str(lake.root), "--json"])
    assert "lost motion" in json.loads(js.stdout)["loaded"]["failure_modes"]
    page = Path(build_report(lake, "e-show", tmp_path / "rep")["html"]).read_text()
    k = int((lm > LOADED["lost_motion_arcmin"]).sum())
    assert "Under load" in page and f"<td>{k} / {r.height}</td>" in page
    plain = evaluate_run(lake, run, EvaluationSettings(step_deg=30.0), threads=1)["run_id"]
    assert "Under load" not in Path(build_report(lake, plain, tmp_path / "rep")["html"]).read_text()


def test_cli_evaluate__the_recorded_loaded_section_gives_the_columns_and_the_rates(mc):
    lake, run = mc
    out = CliRunner().invoke(app, ["evaluate", run, "--lake", str(lake.root), "--run-id", "e-cli", "--threads", "1"])
    assert out.exit_code == 0, out.output
    r = _results(lake, "e-cli")
    k = int((r["max_lost_motion_arcmin"].to_numpy() > LOADED["lost_motion_arcmin"]).sum())
    assert f"lost motion > {LOADED['lost_motion_arcmin']:g}′: {k} of {r.height}" in out.output
    assert "under load (grid 30°)" in out.output
    js = CliRunner().invoke(app, ["evaluate", run, "--lake", str(lake.root), "--run-id", "e-cli-json", "--threads", "1",
                                  "--json"])
    assert js.exit_code == 0, js.output
    loaded = json.loads(js.stdout)["loaded"]
    assert loaded["n_lost_motion_failures"] == k and loaded["n_samples"] == r.height
    assert loaded["lost_motion_failure_rate_upper"] > loaded["lost_motion_failure_rate"]


def test_geometry_loaded_summaries__an_assembly_with_a_traced_disk_is_that_reducer_on_its_trace():
    """The partitions' function for assemblies carrying per-disk traces (a traced two-disk lot), through the
    executor: each assembly's row is its own reducer record's summary on its trace."""
    from engine.casefile import load_case

    case = load_case(ROOT / "data" / "examples" / "loaded" / "two_disk_output_pins_loaded.json")
    g = case.assembly
    from engine.measured_profile import measured_profile

    trace = measured_profile(synthetic_trace(case.design, case.modification, D_A=0.003, Fp=0.002, points_per_tooth=120),
                             case.design, case.modification)
    traces, rows = traces_of([None, trace], g.nc)
    on_trace = analyze_loaded(one(assembly_batch(g, slice(0, 1), traces, rows[None])), GRID, case.loaded,
                              case.design.Rp, refine=False).summary()
    with LocalExecutor(2, partition_rows=1) as ex:
        got = ex.loaded(g, GRID, case.loaded, case.design.Rp, profiles=[[None, trace]])
        plain = ex.loaded(g, GRID, case.loaded, case.design.Rp, profiles=[None])
    for key in KEYS.values():
        assert got[key][0] == on_trace[key], key
    parametric = analyze_loaded(case.reducer(), GRID, case.loaded, case.design.Rp, refine=False).summary()
    assert plain["max_lost_motion_arcmin"][0] == parametric["max_lost_motion_arcmin"]
    assert got["max_lost_motion_arcmin"][0] != plain["max_lost_motion_arcmin"][0]
