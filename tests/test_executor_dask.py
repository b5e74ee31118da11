"""The Dask executor on a real LocalCluster (2 worker processes, 1 thread each): same results as local."""
import numpy as np
import pyarrow.parquet as pq
import pytest

pytest.importorskip("distributed")

from engine.batch import evaluate  # noqa: E402
from engine.geometry import ARRAY_FIELDS, Design, Modification  # noqa: E402
from pipelines.executor import DaskExecutor, ExecutorSection, ExecutorSetupError, open_executor  # noqa: E402
from pipelines.executor.dask_executor import start_local_cluster  # noqa: E402
from pipelines.lake import Lake  # noqa: E402
from pipelines.lake.convert import geometry_to_table, results_to_table  # noqa: E402
from pipelines.model.sampling import Tolerances, sample_geometry  # noqa: E402

DESIGN, MOD = Design(10, 30.0, 3.0, 1.1), Modification(0.02, 0.03)
TOL = Tolerances(0.0025, 0.0015, 0.0015, 0.0122, 0.0167, 0.0043)
GRID = np.arange(0.0, 361.0, 10.0)
N = 2000


@pytest.fixture(scope="module")
def cluster():
    c = start_local_cluster(2, timeout_s=60)
    yield c
    c.close()


@pytest.fixture(scope="module")
def dask_ex(cluster):
    with DaskExecutor.connect(cluster.scheduler_address, timeout_s=30, partition_rows=300) as ex:
        yield ex


def test_connect__checks_and_describes_the_cluster(dask_ex, cluster):
    d = dask_ex.describe()
    assert d == {"executor": "dask", "scheduler": cluster.scheduler_address, "workers": 2, "slots": 2}


def test_sample__bit_identical_to_local_for_the_same_seed(dask_ex):
    local = sample_geometry(DESIGN, MOD, TOL, seed=11, start=100, count=N)
    remote = dask_ex.sample_geometry(DESIGN, MOD, TOL, 11, start=100, count=N)
    assert remote.nc == local.nc
    for f in ARRAY_FIELDS:
        np.testing.assert_array_equal(getattr(remote, f), getattr(local, f), err_msg=f)


@pytest.mark.parametrize("solver", ["exact", "tpdpm"])
def test_evaluate__bit_identical_to_local(dask_ex, solver):
    n = N if solver == "exact" else 200
    g = sample_geometry(DESIGN, MOD, TOL, seed=5, start=0, count=n)
    local = evaluate(g, GRID, solver)
    remote = dask_ex.evaluate(g, GRID, solver)
    assert set(remote) == set(local)
    for key in local:
        np.testing.assert_array_equal(remote[key], local[key], err_msg=key)


def test_evaluate__lake_files_identical_to_local(dask_ex, tmp_path):
    """Results written through lake.run exactly as the local path: same parquet rows."""
    g = sample_geometry(DESIGN, MOD, TOL, seed=5, start=0, count=600)
    files = {}
    for name, out in (("local", evaluate(g, GRID, "exact")), ("dask", dask_ex.evaluate(g, GRID, "exact"))):
        lake = Lake(tmp_path / name)
        with lake.run("evaluate", {"case": "same"}, run_id="r") as run:
            run.write("results", results_to_table(
                out, sample_run_id="s", sample_index=np.arange(g.n), serial=[None] * g.n, solver="exact",
                start_deg=0.0, stop_deg=360.0, step_deg=10.0, ke_limit_arcsec=150.0, backlash_limit_arcsec=500.0))
            run.write("samples", geometry_to_table(g))
        files[name] = [pq.read_table(f) for f in lake.files("results", "r")]
    assert [t.equals(u) for t, u in zip(files["local"], files["dask"])] == [True]


def test_dask_without_scheduler__starts_and_closes_a_local_cluster():
    g = sample_geometry(DESIGN, MOD, TOL, seed=5, start=0, count=64)
    with open_executor(ExecutorSection(kind="dask", workers=1, connect_timeout_s=60)) as ex:
        assert ex.describe()["workers"] == 1
        np.testing.assert_array_equal(ex.evaluate(g, GRID)["max_ke_arcsec"], evaluate(g, GRID)["max_ke_arcsec"])
    assert ex.cluster.status.name == "closed"


def test_connect__scheduler_without_workers_is_an_error():
    import distributed

    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as empty:
        with pytest.raises(ExecutorSetupError, match="no workers joined within 1 s"):
            DaskExecutor.connect(empty.scheduler_address, timeout_s=1.0)


def test_evaluate_run__lake_run_identical_to_local_path(dask_ex, tmp_path):
    from pipelines.jobs.sample import write_samples
    from pipelines.settings.config import load_config
    from pipelines.jobs.evaluate import EvaluationSettings, evaluate_run

    lake = Lake(tmp_path)
    write_samples(lake, load_config(assignments=["sampling.samples=1500", "sampling.seed=4"]), run_id="s")
    settings = EvaluationSettings("exact", 0.0, 360.0, 10.0, 150.0, 500.0)
    local = evaluate_run(lake, "s", settings, threads=2, batch_rows=1000, run_id="local")
    remote = evaluate_run(lake, "s", settings, batch_rows=1000, run_id="dask", executor=dask_ex)
    assert {k: v for k, v in local.items() if "_s" not in k and k != "run_id"} == \
        {k: v for k, v in remote.items() if "_s" not in k and k != "run_id"}
    for table in ("results", "designs"):
        a, b = lake.files(table, "local"), lake.files(table, "dask")
        assert [f.read_bytes() for f in a] == [f.read_bytes() for f in b]  # the same parquet files


def test_connect__refuses_workers_with_other_kernels(dask_ex, monkeypatch):
    from pipelines.executor import dask_executor

    real = dask_executor.software_versions()
    monkeypatch.setattr(dask_executor, "software_versions", lambda: {**real, "engine": "0123456789ab"})
    with pytest.raises(ExecutorSetupError, match=r"worker tcp://.* differs from this process: engine "
                                                  rf"{real['engine']} \(here 0123456789ab\)"):
        dask_executor.check_workers(dask_ex.client, "test cluster")


def test_optimize_pass__dask_evaluation_equals_local(dask_ex):
    from pipelines.jobs.optimize.config import load_optimize_config
    from pipelines.jobs.optimize.problem import ToleranceProblem

    _, config = load_optimize_config(assignments=["optimize.max_failure_rate=0.01", "optimize.samples=400",
                                                  "sampling.seed=3"])
    local, remote = ToleranceProblem(config), ToleranceProblem(config, executor=dask_ex)
    x = (local.lower + local.upper) / 2
    for kwargs in ({}, {"sequential": False}):
        a, b = local.evaluate(x, **kwargs), remote.evaluate(x, **kwargs)
        assert {**a.__dict__, "seconds": 0} == {**b.__dict__, "seconds": 0}
