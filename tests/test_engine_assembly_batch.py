"""The compiled assembly batch kernel: the same bits as one assembly at a time; slicing; the executor."""
from __future__ import annotations

import numpy as np
import pytest

from assembly_random import loop_reference, random_assemblies
from engine.assembly_batch import evaluate_assemblies
from pipelines.executor import LocalExecutor


def assert_same_bits(a: dict, b: dict):
    assert list(a) == list(b)
    for k in a:
        assert a[k].dtype == b[k].dtype, k
        assert a[k].tobytes() == b[k].tobytes(), k


CASES = [  # seed, n, disks, output pins, phase zone (rad): 0.1 rad makes some bind, scale 3 some interfere
    (1, 12, 2, True, 0.004, 1.0),
    (2, 8, 3, True, 0.004, 1.0),
    (3, 8, 2, False, 0.004, 1.0),
    (4, 12, 2, True, 0.1, 1.0),
    (5, 10, 2, False, 0.1, 3.0),
]


@pytest.mark.parametrize("seed, n, disks, output, phase, scale", CASES)
@pytest.mark.parametrize("step", [1.0, 10.0])
def test_batch_kernel_is_the_per_assembly_loop_bit_for_bit(seed, n, disks, output, phase, scale, step):
    g = random_assemblies(seed, n, disks, output, phase, scale)
    grid = np.arange(0.0, 360.0 + step / 2, step)
    assert_same_bits(evaluate_assemblies(g, grid, "exact"), loop_reference(g, grid, "exact"))


def test_cases_cover_binding_interference_and_free_assemblies():
    binding = evaluate_assemblies(random_assemblies(*CASES[3]), np.arange(0.0, 361.0, 10.0))
    bad = evaluate_assemblies(random_assemblies(*CASES[4]), np.arange(0.0, 361.0, 10.0))
    assert 0 < binding["is_binding"].sum() < len(binding["is_binding"])
    assert 0 < bad["is_interfering"].sum() < len(bad["is_interfering"])


def test_batch_kernel_tpdpm_is_the_per_assembly_loop_bit_for_bit():
    g = random_assemblies(6, 3, 2, True)
    grid = np.arange(0.0, 361.0, 30.0)
    assert_same_bits(evaluate_assemblies(g, grid, "tpdpm"), loop_reference(g, grid, "tpdpm"))


def test_no_assemblies_and_bad_grids():
    g = random_assemblies(1, 2, 2, True)
    empty = evaluate_assemblies(g[0:0], [0.0, 10.0])
    assert all(v.shape == (0,) for v in empty.values())
    with pytest.raises(ValueError, match="input_deg"):
        evaluate_assemblies(g, [])
    with pytest.raises(ValueError, match="increasing"):
        evaluate_assemblies(g, [0.0, 20.0, 10.0], refine=True)
    with pytest.raises(ValueError, match="solver"):
        evaluate_assemblies(g, [0.0], "fsolve")


def test_slices_are_the_assemblies_they_cut():
    g = random_assemblies(7, 9, 3, True)
    grid = np.arange(0.0, 361.0, 15.0)
    whole = evaluate_assemblies(g, grid)
    part = evaluate_assemblies(g[3:7], grid)
    for k in whole:
        np.testing.assert_array_equal(part[k], whole[k][3:7])
    assert g[3:7].n == 4 and g[3:7].disks == 3 and g[3:7].nw == 8
    with pytest.raises(TypeError, match="slice"):
        g[2]


@pytest.mark.parametrize("refine", [False, True])
def test_executor_partitions_change_only_speed(refine):
    g = random_assemblies(8, 11, 2, True)
    grid = np.arange(0.0, 361.0, 20.0)
    expected = evaluate_assemblies(g, grid, "exact", refine=refine)
    calls = []
    with LocalExecutor(2, partition_rows=3) as ex:
        task = ex.assembly_task
        ex.assembly_task = lambda *args: calls.append(args[0].n) or task(*args)
        got = ex.evaluate_assemblies(g, grid, "exact", refine=refine)
    assert sorted(calls) == [2, 3, 3, 3]
    assert_same_bits(got, expected)
