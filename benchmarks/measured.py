"""Measured-profile kernels: accuracy and speed against points per tooth.

Synthetic traces of the example case's parametric profile (its D_A and Fp, thesis appendix 1 set 1)
with 50–800 points per tooth; each is analysed with the measured kernels on the same pins and crank,
and compared with the parametric kernels: the largest |Δlag|, |Δlead| over 0–360° by 1° (arcsec), and
the median time per 361-angle analysis (ms, single thread, after warm-up) and the median ratio to
the parametric kernel's time, the two run alternately. ``python -m benchmarks.measured --plot PATH`` also draws the error plot.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import time
from pathlib import Path

import numpy as np

from engine.analysis import analyze, input_grid_deg
from engine.casefile import load_case
from engine.measured_profile import measured_profile, synthetic_trace

from .kernels import EXAMPLE_CASE

POINTS_PER_TOOTH = (50, 100, 200, 400, 800)


def _paired_ms(measured, parametric, repeat: int) -> tuple[float, float]:
    """Median ms of ``measured`` and the median of its time ratios to ``parametric``, the two run
    alternately so that a busy machine slows both alike."""
    measured(), parametric()  # JIT warm-up / cache load
    times, ratios = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        measured()
        t1 = time.perf_counter()
        parametric()
        t2 = time.perf_counter()
        times.append(t1 - t0)
        ratios.append((t1 - t0) / (t2 - t1))
    return statistics.median(times) * 1e3, statistics.median(ratios)


def _max_diff(a, b) -> float:
    return float(max(np.nanmax(np.abs(a.lag_arcsec - b.lag_arcsec)), np.nanmax(np.abs(a.lead_arcsec - b.lead_arcsec))))


def bench_measured(case_path: Path = EXAMPLE_CASE, repeat: int = 15, points=POINTS_PER_TOOTH) -> dict:
    """Error (arcsec) and time (ms) of the measured kernels per points per tooth, against the parametric."""
    case = load_case(case_path)
    design, mod, errors = case.design, case.modification, case.errors
    parametric = case.geometry
    # same pins and crank, nominal eg and no tooth turn: the profile comes from the trace alone
    nominal = dataclasses.replace(parametric, profile_eg_mm=np.full(1, design.e),
                                  tooth_angle_rad=np.zeros_like(parametric.tooth_angle_rad))
    grid = input_grid_deg(0.0, 360.0, 1.0)
    out: dict = {"measured_case": case_path.stem}
    ref = {s: analyze(parametric, grid, s) for s in ("exact", "tpdpm")}
    for n in points:
        profile = measured_profile(synthetic_trace(design, mod, D_A=errors["D_A"], Fp=errors["Fp"],
                                                   points_per_tooth=n), design, mod)
        for s in ("exact", "tpdpm"):
            got = analyze(nominal, grid, s, profile=profile)
            out[f"measured_{s}_{n}pt_max_diff_arcsec"] = _max_diff(got, ref[s])
            ms, ratio = _paired_ms(lambda: analyze(nominal, grid, s, profile=profile),
                                   lambda: analyze(parametric, grid, s), repeat)
            out[f"measured_{s}_{n}pt_360_ms"] = ms
            out[f"measured_{s}_{n}pt_time_ratio"] = ratio
    return out


def plot_accuracy(figures: dict, path: Path, points=POINTS_PER_TOOTH) -> Path:
    """Log-log plot of the measured kernels' largest error against points per tooth."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    for s, tol in (("exact", 0.05), ("tpdpm", 1.0)):
        err = [max(figures[f"measured_{s}_{n}pt_max_diff_arcsec"], 1e-7) for n in points]
        line, = ax.loglog(points, err, "o-", label=f"{s} (vs parametric {s})")
        ax.axhline(tol, color=line.get_color(), ls=":", lw=1, label=f"{s} target {tol:g}″")
    ax.set_xticks(points, [str(n) for n in points])
    ax.minorticks_off()
    ax.set_xlabel("points per tooth (errors of 0 drawn at 1e-7)")
    ax.set_ylabel("largest |Δlag|, |Δlead| over 0–360°, arcsec")
    ax.set_title(f"Measured-profile kernels on synthetic traces ({figures['measured_case']})", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", type=Path, help="write the error plot to this PNG")
    args = parser.parse_args()
    figures = bench_measured()
    print(json.dumps(figures, indent=1))
    if args.plot:
        plot_accuracy(figures, args.plot)
