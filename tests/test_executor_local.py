"""Executor settings, the local executor, and connection errors (no cluster needed)."""
import dataclasses

import numpy as np
import pytest

from engine.batch import evaluate
from engine.geometry import ARRAY_FIELDS, Design, Modification
from pipelines.settings.config import ConfigError, load_config
from pipelines.executor import ExecutorSection, ExecutorSetupError, LocalExecutor, open_executor, resolve
from pipelines.executor.partition import partition_rows_for, ranges
from pipelines.model.sampling import Tolerances, sample_geometry

DESIGN, MOD = Design(10, 30.0, 3.0, 1.1), Modification(0.02, 0.03)
TOL = Tolerances(0.0025, 0.0015, 0.0015, 0.0122, 0.0167, 0.0043)
GRID = np.arange(0.0, 361.0, 10.0)


def same_geometry(a, b):
    return a.nc == b.nc and all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ARRAY_FIELDS)


def test_config_section__defaults_to_local_and_names_bad_keys(tmp_path):
    assert load_config().executor == ExecutorSection()
    cfg = tmp_path / "c.toml"
    cfg.write_text('[executor]\nkind = "dask"\nscheduler = "tcp://h:8786"\n')
    assert load_config(cfg).executor.scheduler == "tcp://h:8786"
    cases = {'[executor]\nkind = "spark"\n': "[executor] kind: must be local or dask",
             '[executor]\nschedular = "x"\n': "[executor] schedular: unknown key",
             '[executor]\nretries = "2"\n': "[executor] retries: expected an integer",
             '[executor]\nconnect_timeout_s = 0\n': "[executor] connect_timeout_s: must be > 0"}
    for text, message in cases.items():
        cfg.write_text(text)
        with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
            load_config(cfg)


def test_config_section__is_not_recorded_in_run_parameters():
    assert "executor" not in load_config(assignments=["executor.kind=dask"]).as_dict()


def test_resolve__flag_beats_environment_beats_config():
    file = ExecutorSection(kind="local", scheduler="tcp://file:1")
    assert resolve(file, environ={}).kind == "local"
    env = {"CYCLO_EXECUTOR": "dask", "CYCLO_SCHEDULER": "tcp://env:2"}
    assert (resolve(file, environ=env).kind, resolve(file, environ=env).scheduler) == ("dask", "tcp://env:2")
    assert resolve(file, executor="local", environ=env).kind == "local"
    s = resolve(file, scheduler="tcp://flag:3", environ={})
    assert (s.kind, s.scheduler) == ("dask", "tcp://flag:3")  # a scheduler implies dask


def test_resolve__rejects_bad_kind_and_local_with_scheduler():
    with pytest.raises(ExecutorSetupError, match="--executor: must be local or dask, got 'ray'"):
        resolve(executor="ray", environ={})
    with pytest.raises(ExecutorSetupError, match="CYCLO_EXECUTOR: must be local or dask"):
        resolve(environ={"CYCLO_EXECUTOR": "Dask"})
    with pytest.raises(ExecutorSetupError, match="--scheduler: only used with --executor dask"):
        resolve(executor="local", scheduler="tcp://h:1", environ={})


def test_partitions__cover_the_range_in_order():
    assert ranges(5, 10, 4) == [(5, 4), (9, 4), (13, 2)]
    assert ranges(0, 0, 4) == []
    assert partition_rows_for(100, 2) == 64 and partition_rows_for(10**6, 2) == 8192
    assert partition_rows_for(32, 2, min_rows=16) == 16
    assert partition_rows_for(10**6, 2, rows=1000) == 1000


def test_local_executor__bit_identical_to_engine_and_sampler():
    g = sample_geometry(DESIGN, MOD, TOL, seed=3, start=0, count=700)
    expected = evaluate(g, GRID, "exact")
    with LocalExecutor(threads=2, partition_rows=97) as ex:
        got = ex.evaluate(g, GRID, "exact")
        assert same_geometry(ex.sample_geometry(DESIGN, MOD, TOL, 3, 0, 700), g)
        assert same_geometry(ex.sample_geometry(DESIGN, MOD, TOL, 3, 250, 300), g[250:550])
        empty = ex.evaluate(g[0:0], GRID, "exact")
    for key in expected:
        np.testing.assert_array_equal(got[key], expected[key])
    assert all(v.shape == (0,) for v in empty.values())


def test_local_executor__task_error_propagates_unchanged():
    g = sample_geometry(DESIGN, MOD, TOL, seed=3, start=0, count=4)
    with LocalExecutor(threads=2) as ex, pytest.raises(ValueError, match="solver"):
        ex.evaluate(g, GRID, "fsolve")


def test_dask__unreachable_scheduler_fails_fast_naming_the_address():
    pytest.importorskip("distributed")
    import time

    t = time.perf_counter()
    with pytest.raises(ExecutorSetupError, match=r"scheduler tcp://127\.0\.0\.1:9: cannot connect within 1 s"):
        open_executor(ExecutorSection(kind="dask", scheduler="tcp://127.0.0.1:9", connect_timeout_s=1.0))
    assert time.perf_counter() - t < 15


def test_dask__refused_port_fails_at_once_not_after_the_timeout():
    """Nothing listening is known at once: no waiting out connect_timeout_s (Dask's connect would retry)."""
    pytest.importorskip("distributed")
    import socket
    import time

    with socket.socket() as s:  # a port that was just free: nothing listens on it now
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    t = time.perf_counter()
    with pytest.raises(ExecutorSetupError, match=rf"scheduler {address}: .*connection refused"):
        open_executor(ExecutorSection(kind="dask", scheduler=address, connect_timeout_s=30.0))
    assert time.perf_counter() - t < 5  # well under the 30 s timeout


def test_dask__missing_scheduler_file_is_named(tmp_path):
    pytest.importorskip("distributed")
    missing = str(tmp_path / "scheduler.json")
    with pytest.raises(ExecutorSetupError, match="scheduler file not found"):
        open_executor(dataclasses.replace(ExecutorSection(), kind="dask", scheduler=missing))


def test_dask__a_non_dask_service_is_named_not_hung_on():
    pytest.importorskip("distributed")
    import socketserver
    import threading

    class Http400(socketserver.BaseRequestHandler):
        def handle(self):
            self.request.recv(1024)
            self.request.sendall(b"HTTP/1.1 400 Bad Request\r\ncontent-length: 0\r\n\r\n")

    with socketserver.TCPServer(("127.0.0.1", 0), Http400) as server:
        threading.Thread(target=server.serve_forever, daemon=True).start()
        address = f"tcp://127.0.0.1:{server.server_address[1]}"
        with pytest.raises(ExecutorSetupError, match=f"scheduler {address}: does not answer as a Dask scheduler"):
            open_executor(ExecutorSection(kind="dask", scheduler=address, connect_timeout_s=2.0))
        server.shutdown()


def test_engine_batch__runs_on_the_calling_thread_only(monkeypatch):
    import threading

    import engine.batch_numba as kernels

    seen, real = set(), kernels.evaluate_batch

    def spy(*args):
        seen.add(threading.get_ident())
        return real(*args)

    monkeypatch.setattr(kernels, "evaluate_batch", spy)
    g = sample_geometry(DESIGN, MOD, TOL, seed=3, start=0, count=40)
    evaluate(g, GRID, "exact", chunk=8)
    assert seen == {threading.get_ident()}


def test_library_calls_without_an_executor__run_on_a_local_executor(tmp_path, monkeypatch):
    from pipelines.settings.config import load_config
    from pipelines.jobs.evaluate import EvaluationSettings, evaluate_run
    from pipelines.lake import Lake
    from pipelines.jobs.sample import write_samples

    calls = []
    for name in ("evaluate_reducers", "sample_geometry"):
        real = getattr(LocalExecutor, name)
        monkeypatch.setattr(LocalExecutor, name, lambda self, *a, _real=real, _n=name, **k: (calls.append(_n), _real(self, *a, **k))[1])
    lake = Lake(tmp_path)
    write_samples(lake, load_config(assignments=["sampling.samples=20"]), run_id="s")
    evaluate_run(lake, "s", EvaluationSettings(step_deg=30.0), run_id="r")
    assert "sample_geometry" in calls and "evaluate_reducers" in calls
    assert lake.count("results", "r") == 20


def test_sensitivity_sweeps__run_on_the_given_executor(tmp_path):
    from pipelines.lake import Lake
    from pipelines.jobs.sensitivity.run import InputOverride, run_sweeps
    from pipelines.jobs.sensitivity.thesis import thesis_sweeps

    calls = []

    class Spy(LocalExecutor):
        def evaluate(self, geometry, input_deg, solver="exact"):
            calls.append(geometry.n)
            return super().evaluate(geometry, input_deg, solver)

    lake = Lake(tmp_path)
    with Spy(threads=1) as ex:
        run_id = run_sweeps(lake, [thesis_sweeps()[0]], override=InputOverride(step_deg=30.0), progress=False,
                            executor=ex)
    assert calls and sum(calls) == lake.count("results", run_id)
