"""Assembly benchmark: time per disk of the N-disk kernels against the single-disk kernel.

The bundled two-disk example (``two_disk_output_pins.json``: output-pin mechanism, nw = 8) and the same
reducer with its ideal output, against ``engine.analyze`` on each disk alone at its own crank angles (the mean over
the disks); medians per 361-angle analysis, single thread, after JIT warm-up.
``*_per_disk_ratio`` = (assembly time / N) / mean single-disk time.
"""
from __future__ import annotations

import dataclasses
import json
import statistics
import time
from pathlib import Path

import numpy as np

from engine.analysis import analyze, input_grid_deg
from engine.assembly import analyze_assembly
from engine.casefile import load_case

EXAMPLE_CASE = Path(__file__).resolve().parents[1] / "data" / "examples" / "cases" / "two_disk_output_pins.json"


def _median_ms(fn, repeat: int) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times) * 1e3


def bench_assembly(case_path: Path = EXAMPLE_CASE, repeat: int = 21) -> dict:
    """Median ms per analysis of the assembly (output pins, ideal output) and of its disks alone."""
    a = load_case(case_path).assembly
    ideal = dataclasses.replace(a, output_pin_x_mm=None, output_pin_y_mm=None, output_pin_radius_mm=None,
                                hole_x_mm=None, hole_y_mm=None, hole_radius_mm=None)
    grid = input_grid_deg(0.0, 360.0, 1.0)
    disks = [(a.disk(d), grid + np.rad2deg(a.crank_offset_rad[0, d])) for d in range(a.disks)]
    result = {"assembly_case": case_path.stem, "assembly_disks": a.disks}
    for solver, rep in (("exact", repeat), ("tpdpm", max(3, repeat // 4))):
        single = statistics.mean(_median_ms(lambda: analyze(g, angles, solver), rep) for g, angles in disks)
        pins = _median_ms(lambda: analyze_assembly(a, grid, solver), rep)
        rigid = _median_ms(lambda: analyze_assembly(ideal, grid, solver), rep)
        result.update({
            f"single_disk_{solver}_360_ms": single,
            f"assembly_{solver}_360_ms": pins,
            f"assembly_ideal_{solver}_360_ms": rigid,
            f"assembly_{solver}_per_disk_ratio": pins / a.disks / single,
            f"assembly_ideal_{solver}_per_disk_ratio": rigid / a.disks / single,
        })
    return result


if __name__ == "__main__":
    print(json.dumps(bench_assembly(), indent=1))
