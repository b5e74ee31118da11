"""Assembly batches on the Dask executor (a real LocalCluster): the same bits as on the calling thread."""
import numpy as np
import pytest

pytest.importorskip("distributed")

from assembly_random import random_assemblies  # noqa: E402
from engine.assembly_batch import evaluate_assemblies  # noqa: E402
from pipelines.executor import DaskExecutor  # noqa: E402
from pipelines.executor.dask_executor import start_local_cluster  # noqa: E402


@pytest.fixture(scope="module")
def dask_ex():
    cluster = start_local_cluster(2, timeout_s=60)
    try:
        with DaskExecutor.connect(cluster.scheduler_address, timeout_s=30, partition_rows=4) as ex:
            yield ex
    finally:
        cluster.close()


@pytest.mark.parametrize("refine", [False, True])
def test_dask_assembly_batches_are_the_local_ones_bit_for_bit(dask_ex, refine):
    g = random_assemblies(31, 10, 2, True)
    grid = np.arange(0.0, 361.0, 20.0)
    local = evaluate_assemblies(g, grid, "exact", refine=refine)
    remote = dask_ex.evaluate_assemblies(g, grid, "exact", refine=refine)
    assert list(remote) == list(local)
    for key in local:
        assert remote[key].dtype == local[key].dtype, key
        assert remote[key].tobytes() == local[key].tobytes(), key
