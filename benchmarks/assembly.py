"""Assembly benchmark: time per disk of the N-disk kernels against the single-disk kernel.

The bundled two-disk example (``two_disk_output_pins.json``: output-pin mechanism, nw = 8) and the same
reducer with its ideal output, against ``engine.analyze`` on each disk alone at its own crank angles
(summed over the disks); 361-angle analyses, single thread, after JIT warm-up. The three are timed in
turn, round after round, and each keeps its best round: on a shared machine the ratios are then
measured under the same load. ``*_per_disk_ratio`` = assembly time / (sum of the disks' own times).
For the exact solver the compiled kernels are also timed without the Python wrappers (allocation,
argument packing, the numpy post-processing of ``analyze`` / ``analyze_assembly``): ``assembly_exact_kernel_*``
= ``engine.assembly_numba.assembly_curves`` against ``disk_curves`` on each disk, and
``assembly_exact_holes_360_ms`` = ``combine_curves`` alone (the output-pin combination of the disks' curves).
"""
from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from engine.analysis import analyze, input_grid_deg
from engine.assembly import analyze_assembly
from engine.casefile import load_case

EXAMPLE_CASE = Path(__file__).resolve().parents[1] / "data" / "examples" / "cases" / "two_disk_output_pins.json"


def _best_ms(fns: dict, rounds: int) -> dict:
    for fn in fns.values():
        fn()  # JIT warm-up / cache load
    best = dict.fromkeys(fns, float("inf"))
    for _ in range(rounds):
        for name, fn in fns.items():
            t = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t)
    return {k: v * 1e3 for k, v in best.items()}


def bench_assembly(case_path: Path = EXAMPLE_CASE, rounds: int = 100) -> dict:
    """Best ms per analysis of the assembly (output pins, ideal output) and of its disks alone."""
    a = load_case(case_path).assembly
    ideal = dataclasses.replace(a, output_pin_x_mm=None, output_pin_y_mm=None, output_pin_radius_mm=None,
                                hole_x_mm=None, hole_y_mm=None, hole_radius_mm=None)
    grid = input_grid_deg(0.0, 360.0, 1.0)
    disks = [(a.disk(d), grid + np.rad2deg(a.crank_offset_rad[0, d])) for d in range(a.disks)]
    result = {"assembly_case": case_path.stem, "assembly_disks": a.disks}
    for solver, n in (("exact", rounds), ("tpdpm", max(3, rounds // 10))):
        t = _best_ms({
            "disks": lambda: [analyze(g, angles, solver) for g, angles in disks],
            "pins": lambda: analyze_assembly(a, grid, solver),
            "ideal": lambda: analyze_assembly(ideal, grid, solver),
        }, n)
        if solver == "exact":
            t.update(_kernel_ms(a, grid, n))
            result.update({
                "assembly_exact_kernel_disks_360_ms": t["kernel_disks"],
                "assembly_exact_kernel_360_ms": t["kernel_pins"],
                "assembly_exact_kernel_per_disk_ratio": t["kernel_pins"] / t["kernel_disks"],
                "assembly_exact_holes_360_ms": t["holes"],
            })
        result.update({
            f"disks_alone_{solver}_360_ms": t["disks"],
            f"assembly_{solver}_360_ms": t["pins"],
            f"assembly_ideal_{solver}_360_ms": t["ideal"],
            f"assembly_{solver}_per_disk_ratio": t["pins"] / t["disks"],
            f"assembly_ideal_{solver}_per_disk_ratio": t["ideal"] / t["disks"],
        })
    return result


def _kernel_ms(a, grid, rounds: int) -> dict:
    """Best ms of the compiled exact kernels of assembly ``a`` on ``grid`` (degrees), arguments prepared."""
    from engine.assembly_numba import assembly_curves, combine_curves, disk_curves
    from engine.contact_numba import prepare
    from engine.records import DiskCurves, assembly_batch, disk_curves as new_disk_curves, one, output_curves

    rad = np.deg2rad(grid)
    m, N = rad.shape[0], a.disks
    reducer = one(assembly_batch(a, slice(0, 1)))
    dc, oc = new_disk_curves(N, m), output_curves(N, m)
    assembly_curves(reducer, rad, False, dc, oc)
    prepare(reducer)
    row = DiskCurves(*(x[0] for x in dc))
    return _best_ms({
        "kernel_disks": lambda: [disk_curves(reducer, d, rad, False, row) for d in range(N)],
        "kernel_pins": lambda: assembly_curves(reducer, rad, False, dc, oc),
        "holes": lambda: combine_curves(reducer, rad, dc.lag, dc.lead, oc),
    }, rounds)


EXAMPLE_CONFIG = Path(__file__).resolve().parents[1] / "data" / "examples" / "two_disk_output_pins.toml"


def example_assemblies(count: int):
    """The first ``count`` Monte Carlo assemblies of the bundled two-disk, output-pin config."""
    from pipelines.model.assembly_sampling import sample_assemblies
    from pipelines.settings.config import load_config

    c = load_config(EXAMPLE_CONFIG)
    a = c.assembly
    return sample_assemblies(c.design.engine(), c.modification.engine(), a.disks, a.output(),
                             {**c.tolerances.engine().as_dict(), **a.zones()}, c.sampling.seed, 0, count)


def bench_assembly_batch(count: int = 200, rounds: int = 3, threads: int = 2) -> dict:
    """Ms per assembly of the Monte Carlo batch (bundled two-disk example, output pins), single thread.

    ``assembly_batch_loop_*``: the per-assembly Python loop over ``assembly_curves`` with numpy
    summaries (the batch evaluation before the compiled kernel; tests/assembly_random.py);
    ``assembly_batch_kernel_*``: ``engine.assembly_batch.evaluate_assemblies`` (one compiled loop), on
    the 1° and 10° grids, timed in turn, best round; ``*_refined_*``: with ``refine=True`` from the
    1° grid that ``cyclo evaluate`` refines from (and from the 10° grid); assemblies per second of each.
    ``assembly_batch_threads_*``: the executor's assemblies per second on 1 and ``threads`` local
    threads (refined, 1° grid), and their ratio.
    """
    from engine.assembly_batch import evaluate_assemblies

    from . import test_oracle

    loop = test_oracle("assembly_random").loop_reference
    g = example_assemblies(count)
    result = {"assembly_batch_assemblies": count}
    fns = {}
    for step in (1, 10):
        grid = input_grid_deg(0.0, 360.0, float(step))
        fns[f"loop_{step}deg"] = lambda grid=grid: loop(g, grid)
        fns[f"kernel_{step}deg"] = lambda grid=grid: evaluate_assemblies(g, grid)
    for step in (1, 10):
        grid = input_grid_deg(0.0, 360.0, float(step))
        fns[f"refined_{step}deg"] = lambda grid=grid: evaluate_assemblies(g, grid, refine=True)
    t = _best_ms(fns, rounds)
    for name, ms in t.items():
        result[f"assembly_batch_{name}_ms_per_assembly"] = ms / count
        result[f"assembly_batch_{name}_assemblies_per_s"] = count / (ms / 1e3)
    for step in (1, 10):
        result[f"assembly_batch_speedup_{step}deg"] = t[f"loop_{step}deg"] / t[f"kernel_{step}deg"]
    from pipelines.executor import LocalExecutor

    grid = input_grid_deg(0.0, 360.0, 1.0)
    rate = {}
    for k in sorted({1, threads}):
        with LocalExecutor(k) as ex:
            ex.evaluate_assemblies(g[:k], grid, refine=True)
            start = time.perf_counter()
            ex.evaluate_assemblies(g, grid, refine=True)
            rate[k] = count / (time.perf_counter() - start)
        result[f"assembly_batch_threads_{k}_refined_1deg_assemblies_per_s"] = rate[k]
    result["assembly_batch_thread_speedup"] = rate[threads] / rate[1]
    result["assembly_batch_threads"] = threads
    return result


if __name__ == "__main__":
    print(json.dumps(bench_assembly(), indent=1))
    print(json.dumps(bench_assembly_batch(), indent=1))
