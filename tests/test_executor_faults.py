"""Worker deaths during a Dask evaluate: the run completes on the remaining (or restarted) workers
with the local results, or fails with ExecutorError and leaves nothing in the lake (real
LocalCluster, 2 processes).

A killed worker is restarted by its nanny, which takes long on a loaded machine; a test waits
only for what it needs, one live worker to run the tasks, never for every worker to be back."""
import functools
import os
import sys

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")
import cloudpickle  # noqa: E402

from engine.batch import evaluate  # noqa: E402
from engine.geometry import Design, Modification  # noqa: E402
from pipelines.executor import DaskExecutor, ExecutorError  # noqa: E402
from pipelines.executor.dask_executor import start_local_cluster  # noqa: E402
from pipelines.executor.tasks import evaluate_partition  # noqa: E402
from pipelines.lake import Lake  # noqa: E402
from pipelines.lake.convert import results_to_table  # noqa: E402
from pipelines.model.sampling import Tolerances, sample_geometry  # noqa: E402

cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers cannot import tests/

DESIGN, MOD = Design(10, 30.0, 3.0, 1.1), Modification(0.02, 0.03)
TOL = Tolerances(0.0025, 0.0015, 0.0015, 0.0122, 0.0167, 0.0043)
GRID = np.arange(0.0, 361.0, 10.0)


def kill_worker_once(marker: str, geometry, grid, solver):
    """The first task to run kills its worker process (no clean-up, like a lost machine)."""
    try:
        os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return evaluate_partition(geometry, grid, solver)
    os._exit(1)


def kill_worker_always(geometry, grid, solver):
    os._exit(1)


@pytest.fixture(scope="module")
def cluster():
    c = start_local_cluster(2, timeout_s=60)
    yield c
    c.close()


def wait_for_a_worker(client, timeout_s: float = 60.0) -> None:
    """Block until the scheduler has at least one live worker (the tasks then run there)."""
    client.wait_for_workers(1, timeout=timeout_s)


@pytest.fixture
def dask_ex(cluster):
    with DaskExecutor.connect(cluster.scheduler_address, timeout_s=60, partition_rows=250) as ex:
        wait_for_a_worker(ex.client)
        yield ex


def write_results(lake, g, out):
    with lake.run("evaluate", {"fault": "test"}, run_id="faulty") as run:
        run.write("results", results_to_table(
            out(), sample_run_id="s", sample_index=np.arange(g.n), serial=[None] * g.n, solver="exact",
            start_deg=0.0, stop_deg=360.0, step_deg=10.0, ke_limit_arcsec=150.0, backlash_limit_arcsec=500.0))


def test_worker_killed_mid_evaluate__run_completes_with_local_results(dask_ex, tmp_path):
    g = sample_geometry(DESIGN, MOD, TOL, seed=21, start=0, count=1500)
    dask_ex.evaluate_task = functools.partial(kill_worker_once, str(tmp_path / "killed"))
    lake = Lake(tmp_path / "lake")
    write_results(lake, g, lambda: dask_ex.evaluate(g, GRID, "exact"))
    assert (tmp_path / "killed").exists()  # a worker really died
    got = lake.read("results", "faulty")
    expected = evaluate(g, GRID, "exact")
    np.testing.assert_array_equal(got["max_ke_arcsec"].to_numpy(), expected["max_ke_arcsec"])
    np.testing.assert_array_equal(got["min_clearance_mm"].to_numpy(), expected["min_clearance_mm"])


def test_partition_lost_beyond_allowed_failures__clean_failure_nothing_in_lake(dask_ex, cluster, tmp_path):
    g = sample_geometry(DESIGN, MOD, TOL, seed=21, start=0, count=1000)
    dask_ex.evaluate_task = kill_worker_always
    scheduler, allowed = cluster.scheduler, cluster.scheduler.allowed_failures
    scheduler.allowed_failures = 0  # give up at the first death
    lake = Lake(tmp_path / "lake")
    try:
        with pytest.raises(ExecutorError, match="a partition was lost .*KilledWorker.*not committed"):
            write_results(lake, g, lambda: dask_ex.evaluate(g, GRID, "exact"))
    finally:
        scheduler.allowed_failures = allowed
    assert lake.runs().height == 0
    assert not lake.has_run("faulty")
    assert not any((tmp_path / "lake" / "_staging").iterdir())
    # the cluster recovers (the nanny restarts the workers) and the next run is correct
    wait_for_a_worker(dask_ex.client)
    del dask_ex.evaluate_task
    np.testing.assert_array_equal(dask_ex.evaluate(g[:300], GRID)["max_ke_arcsec"],
                                  evaluate(g[:300], GRID)["max_ke_arcsec"])
