"""Assembly benchmark: time per disk of the N-disk kernels against the single-disk kernel.

The bundled two-disk example (``two_disk_output_pins.json``: output-pin mechanism, nw = 8) and the same
reducer with its ideal output, against ``engine.analyze`` on each disk alone at its own crank angles
(summed over the disks); 361-angle analyses, single thread, after JIT warm-up. The three are timed in
turn, round after round, and each keeps its best round: on a shared machine the ratios are then
measured under the same load. ``*_per_disk_ratio`` = assembly time / (sum of the disks' own times).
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
        result.update({
            f"disks_alone_{solver}_360_ms": t["disks"],
            f"assembly_{solver}_360_ms": t["pins"],
            f"assembly_ideal_{solver}_360_ms": t["ideal"],
            f"assembly_{solver}_per_disk_ratio": t["pins"] / t["disks"],
            f"assembly_ideal_{solver}_per_disk_ratio": t["ideal"] / t["disks"],
        })
    return result


if __name__ == "__main__":
    print(json.dumps(bench_assembly(), indent=1))
