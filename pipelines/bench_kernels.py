"""Kernel benchmark (issue 2): exact and TPDPM per analysis, against the classic fsolve TCA.

The classic method is the thesis's TCA (§2.4, Eq. 2.23–2.24) written plainly: for every input angle
and every pin of the loaded half, scipy.optimize.fsolve on the three unknowns (φ2, φ, β) — disk
rotation, profile parameter, pin-contact angle — from the theoretical contact; the first contact on
each side gives lag and lead. It is here only to be timed and to confirm the kernels' answers.
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import fsolve

from engine.analysis import RAD_TO_ARCSEC, analyze, input_grid_deg
from engine.casefile import load_case
from engine.geometry import ReducerGeometry

EXAMPLE_CASE = Path(__file__).resolve().parent.parent / "data" / "examples" / "cases" / "appendix1_set1.json"


def _median_ms(fn, repeat: int) -> float:
    fn()  # JIT warm-up / cache load
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times) * 1e3


def fsolve_tca(g: ReducerGeometry, input_deg) -> tuple[np.ndarray, np.ndarray]:
    """Lag and lead (rad) of reducer 0 by the classic TCA, one fsolve per pin, side and angle."""
    px, py, pr, Rg, rg, eg, ea, teeth, nc = g.kernel_args(0)
    k_np = (nc + 1) / nc

    def profile(phi):  # point and outward normal, disk frame, with the tooth's pitch rotation
        a, b = phi / nc, phi * k_np
        tx, ty = Rg * np.cos(a) - eg * np.cos(b), -Rg * np.sin(a) + eg * np.sin(b)
        dx, dy = -Rg / nc * np.sin(a) + eg * k_np * np.sin(b), -Rg / nc * np.cos(a) + eg * k_np * np.cos(b)
        L = np.hypot(dx, dy)
        nx, ny = -dy / L, dx / L
        th = teeth[int(np.floor(phi / (2 * np.pi))) % nc]
        c, s = np.cos(th), np.sin(th)
        x, y = tx - rg * nx, ty - rg * ny
        return c * x - s * y, s * x + c * y, c * nx - s * ny, s * nx + c * ny

    lag, lead = [], []
    for phi1 in np.deg2rad(np.asarray(input_deg, dtype=float)):
        ocx, ocy = ea * np.cos(phi1), ea * np.sin(phi1)
        best = {-1: -np.inf, 1: np.inf}
        for i in range(nc + 1):
            psi = np.arctan2(py[i], px[i])
            side = 1 if np.sin(psi - phi1) < 0 else -1  # lag contacts lie ahead of the crank

            def equations(v, i=i):
                phi2, phi, beta = v
                x, y, nx, ny = profile(phi)
                c, s = np.cos(phi2), np.sin(phi2)  # disk turned clockwise by φ2: p = Rot(−φ2)·p_disk + O_c
                fx, fy = c * x + s * y + ocx, -s * x + c * y + ocy
                fnx, fny = c * nx + s * ny, -s * nx + c * ny
                bx, by = np.cos(beta), np.sin(beta)
                return [fx - px[i] - pr[i] * bx, fy - py[i] - pr[i] * by, fnx * by - fny * bx]

            phi0 = -nc * psi - phi1
            x, y, nx, ny = profile(phi0)
            c, s = np.cos(phi1 / nc), np.sin(phi1 / nc)
            beta0 = np.arctan2(-(-s * nx + c * ny), -(c * nx + s * ny))
            sol, _, ok, _ = fsolve(equations, [phi1 / nc, phi0, beta0], full_output=True, xtol=1e-12)
            delta = sol[0] - phi1 / nc
            if ok != 1 or np.sign(delta) != side:
                continue
            best[side] = max(best[side], delta) if side < 0 else min(best[side], delta)
        lag.append(best[-1])
        lead.append(best[1])
    return np.array(lag), np.array(lead)


def _process_start_seconds(case: Path) -> dict:
    """Wall time of two fresh `cyclo analyze` processes, one after the other (both load the JIT cache
    written by the warm-up above): start-up, imports, cache load and one 361-angle analysis."""
    cmd = [sys.executable, "-m", "pipelines.cli", "analyze", "--case", str(case), "--json"]
    out = {}
    for key in ("analyze_process_run1_s", "analyze_process_run2_s"):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, env={**os.environ, "NUMBA_NUM_THREADS": "1"})
        out[key] = time.perf_counter() - t
    return out


def bench_kernels(case_path: Path = EXAMPLE_CASE, repeat: int = 30) -> dict:
    """Median ms per analysis (single thread, after warm-up) and the speed-ups over fsolve TCA."""
    g = load_case(case_path).geometry
    grid_1 = input_grid_deg(0.0, 360.0, 1.0)
    grid_10 = input_grid_deg(0.0, 360.0, 10.0)
    result = {
        "case": case_path.stem,
        "exact_360_ms": _median_ms(lambda: analyze(g, grid_1, "exact"), repeat),
        "exact_36_ms": _median_ms(lambda: analyze(g, grid_10, "exact"), repeat),
        "tpdpm_360_ms": _median_ms(lambda: analyze(g, grid_1, "tpdpm"), max(3, repeat // 5)),
        "tpdpm_36_ms": _median_ms(lambda: analyze(g, grid_10, "tpdpm"), repeat),
    }
    t = time.perf_counter()
    lag, lead = fsolve_tca(g, grid_1)
    result["fsolve_tca_360_ms"] = (time.perf_counter() - t) * 1e3
    exact = analyze(g, grid_1, "exact")
    result["fsolve_vs_exact_max_diff_arcsec"] = float(max(
        np.max(np.abs(lag * RAD_TO_ARCSEC - exact.lag_arcsec)), np.max(np.abs(lead * RAD_TO_ARCSEC - exact.lead_arcsec))
    ))
    result["speedup_exact_vs_fsolve"] = result["fsolve_tca_360_ms"] / result["exact_360_ms"]
    result["speedup_tpdpm_vs_fsolve"] = result["fsolve_tca_360_ms"] / result["tpdpm_360_ms"]
    result.update(_process_start_seconds(case_path))
    return result


if __name__ == "__main__":
    print(json.dumps(bench_kernels(), indent=1))
