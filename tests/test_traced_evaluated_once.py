"""Traced reducers go through the executor once (issue 19, point 4): one partition type for every
reducer kind, each partition carrying the measured profiles it references; no second evaluation on
the calling thread. Counted at the kernels' entry points: every reducer of the run once, off the
calling thread, and the traced results those of the reducer on its trace."""
import math
import shutil
import threading
from pathlib import Path

import numpy as np
import pytest

import engine.analysis
import engine.batch_numba
import engine.maxima_numba
from engine import Design, Modification, analyze
from engine.measured_maxima import measured_maxima
from engine.measured_profile import synthetic_trace
from pipelines.jobs.evaluate import EvaluationSettings, evaluate_run
from pipelines.executor import LocalExecutor
from pipelines.jobs.ingest.traces import write_trace_csv
from pipelines.lake import Lake
from pipelines.lake.convert import table_to_geometry
from pipelines.model.measured_eval import measured_profiles

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection" / "csv"
DESIGN, MOD = Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1), Modification(0.02, 0.03)


@pytest.fixture(scope="module")
def lot(tmp_path_factory):
    from typer.testing import CliRunner
    import json

    from pipelines.cli import app

    tmp = tmp_path_factory.mktemp("traced-once")
    d = tmp / "lot"
    shutil.copytree(EXAMPLE, d)
    write_trace_csv(d / "traces.csv", {
        "D-A01": synthetic_trace(DESIGN, MOD, D_A=0.0032, Fp=-0.0019, points_per_tooth=120),
        "D-A02": synthetic_trace(DESIGN, MOD, D_A=0.0010, Fp=0.0007, points_per_tooth=120),
    }, unit="um")
    result = CliRunner().invoke(app, ["ingest", str(d), "-c", str(d / "cyclo.toml"), "--lake", str(tmp / "lake"),
                                      "--json"])
    assert result.exit_code == 0, result.output
    return Lake(tmp / "lake"), json.loads(result.stdout)["run_id"]


class Counter:
    """Reducers entering each kernel entry point, and the threads they entered on."""

    def __init__(self, monkeypatch):
        self.reducers, self.threads = 0, set()
        for module, name in ((engine.batch_numba, "evaluate_batch"), (engine.maxima_numba, "maxima_batch")):
            monkeypatch.setattr(module, name, self._wrap(getattr(module, name), lambda batch, *a: batch.ring.x.shape[0]))
        monkeypatch.setattr(engine.analysis, "curves", self._wrap(engine.analysis.curves, lambda *a: 1))
        self.lock = threading.Lock()

    def _wrap(self, fn, count):
        def counted(*args, **kw):
            with self.lock:
                self.reducers += count(*args)
                self.threads.add(threading.current_thread() is threading.main_thread())
            return fn(*args, **kw)
        return counted


@pytest.mark.parametrize("maxima", ["grid", "refined"])
def test_each_traced_reducer_is_evaluated_once_through_the_executor(lot, monkeypatch, maxima):
    lake, run = lot
    settings = EvaluationSettings(step_deg=10.0, maxima=maxima)
    profiles = measured_profiles(lake, run)
    assert len(profiles) == 2
    n = lake.count("samples", run)
    counter = Counter(monkeypatch)
    with LocalExecutor(2, partition_rows=3) as ex:
        summary = evaluate_run(lake, run, settings, executor=ex)
    assert counter.reducers == n  # every reducer once: the traced ones are not evaluated a second time
    assert counter.threads == {False}  # all of them on the executor's threads, none on the calling thread
    monkeypatch.undo()
    got = lake.read("results", summary["run_id"]).sort("sample_index")
    models = lake.read("result_profiles", summary["run_id"]).sort("sample_index")
    assert set(models.filter(models["profile_model"] == "measured")["sample_index"]) == set(profiles)
    # each traced reducer's result is that reducer on its trace
    samples = lake.read("samples", run).sort("sample_index")
    geometry = table_to_geometry(samples.to_arrow())
    index = samples["sample_index"].to_list()
    for i, profile in profiles.items():
        row = index.index(i)
        g = geometry[row]
        if maxima == "grid":
            a = analyze(g, settings.grid_deg(), "exact", profile=profile)
            ref = {"max_ke_arcsec": a.max_ke_arcsec, "max_backlash_arcsec": a.max_backlash_arcsec,
                   "min_clearance_mm": a.min_clearance_mm}
        else:
            m = measured_maxima(g, profile, settings.start_deg, settings.stop_deg)
            ref = {k: m[k] for k in ("max_ke_arcsec", "max_backlash_arcsec", "min_clearance_mm")}
        for key, value in ref.items():
            assert math.isclose(got[key][row], value, rel_tol=0, abs_tol=1e-9), (i, key)
        # and not its parametric profile's
        plain = analyze(g, settings.grid_deg(), "exact")
        assert abs(got["max_backlash_arcsec"][row] - plain.max_backlash_arcsec) > 1e-6


def test_the_same_results_on_one_thread_and_on_partitions(lot):
    lake, run = lot
    settings = EvaluationSettings(step_deg=10.0, maxima="refined")
    alone = evaluate_run(lake, run, settings, threads=1)
    with LocalExecutor(2, partition_rows=2) as ex:
        split = evaluate_run(lake, run, settings, executor=ex)
    a = lake.read("results", alone["run_id"]).sort("sample_index")
    b = lake.read("results", split["run_id"]).sort("sample_index")
    for key in ("max_ke_arcsec", "max_backlash_arcsec", "min_clearance_mm", "n_interfering_angles"):
        np.testing.assert_array_equal(a[key].to_numpy(), b[key].to_numpy())
