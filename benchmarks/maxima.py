"""Refined maxima (engine.maxima) against a 0.01° scan and the thesis's 10° and 1° grids.

Random reducers of the thesis example (Table 2-1, class 1 set 1 modification) with the thesis
zones (Table 4-3) and 3× wider, drawn as the Monte Carlo sampler draws them. Reports, per zone set:
accuracy of the refined maxima against a 0.01° scan over 0–360°, how much the 10° and 1° grids
underestimate, and the cost per reducer of each method, all measured in one run on one thread.

    PYTHONPATH=$PWD python -m benchmarks.maxima            # 1000 reducers per zone set, dense on all
    PYTHONPATH=$PWD python -m benchmarks.maxima --quick    # 200 reducers, dense on 40
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

from engine.analysis import analyze, input_grid_deg
from engine.batch import evaluate
from engine.geometry import Design, Modification
from engine.maxima import maxima
from pipelines.model.sampling import Tolerances, sample_geometry

DESIGN = Design(10, 30.0, 3.0, 1.1)
MODIFICATION = Modification(0.02, 0.03)
THESIS_ZONES = Tolerances(0.0025, 0.0015, 0.0015, 0.0122, 0.0167, 0.0043)
LIMITS_ARCSEC = (150.0, 500.0)
KEYS = ("max_ke_arcsec", "max_backlash_arcsec")


def _timed(fn, n: int):
    """Result of fn() and its CPU seconds per reducer (process time: steadier than wall time on
    shared cores; every run is single-threaded)."""
    t = time.process_time()
    out = fn()
    return out, (time.process_time() - t) / n


def _interleaved(g, methods: dict, chunk: int = 50) -> dict:
    """Run every method chunk by chunk, in turn, so that a change of machine load hits all alike.

    Returns name -> (concatenated result, CPU seconds per reducer).
    """
    parts = {k: [] for k in methods}
    cpu = dict.fromkeys(methods, 0.0)
    for lo in range(0, g.n, chunk):
        h = g[lo:lo + chunk]
        for k, fn in methods.items():
            r, t = _timed(lambda: fn(h), 1)
            parts[k].append(r)
            cpu[k] += t
    out = {}
    for k, rs in parts.items():
        merged = {key: (np.concatenate([r[key] for r in rs]) if isinstance(rs[0][key], np.ndarray) else rs[0][key])
                  for key in rs[0]}
        out[k] = (merged, cpu[k] / g.n)
    return out


def _stats(x: np.ndarray) -> dict:
    x = x[np.isfinite(x)]
    return {"mean": float(x.mean()), "max": float(x.max())} if x.size else {"mean": None, "max": None}


def _local_truth(g, ref, i: int, half_deg: float = 0.02, points: int = 4001) -> dict:
    """KE and backlash of reducer i from a 1e-5° scan around the refined argmax angles."""
    def scan(center):  # inside the range 0–360°
        return analyze(g[i], np.clip(np.linspace(center - half_deg, center + half_deg, points), 0.0, 360.0))
    lag_hi = np.nanmax(scan(ref["lag_max_deg"][i]).lag_arcsec)
    lag_lo = np.nanmin(scan(ref["lag_min_deg"][i]).lag_arcsec)
    return {"max_ke_arcsec": lag_hi - lag_lo,
            "max_backlash_arcsec": np.nanmax(scan(ref["backlash_argmax_deg"][i]).backlash_arcsec)}


def zone_set(name: str, scale: float, n: int, n_dense: int, seed: int, steps) -> dict:
    zones = Tolerances.from_vector(np.array(list(THESIS_ZONES.as_dict().values())) * scale)
    g = sample_geometry(DESIGN, MODIFICATION, zones, seed=seed, count=n)
    grid10, grid1 = input_grid_deg(0.0, 360.0, 10.0), input_grid_deg(0.0, 360.0, 1.0)
    lim = dict(ke_limit_arcsec=LIMITS_ARCSEC[0], backlash_limit_arcsec=LIMITS_ARCSEC[1])
    runs = _interleaved(g, {
        "grid_10deg": lambda h: evaluate(h, grid10),
        "grid_1deg": lambda h: evaluate(h, grid1),
        "refined": lambda h: maxima(h),
        "screened": lambda h: maxima(h, **lim),
        "screened_5deg": lambda h: maxima(h, grid_step_deg=5.0, **lim),
    })
    (e10, t10), (e1, t1), (ref, tr), (scr, ts), (scr10, ts10) = (runs[k] for k in (
        "grid_10deg", "grid_1deg", "refined", "screened", "screened_5deg"))
    gd = g[:n_dense]
    dense, td = _timed(lambda: evaluate(gd, input_grid_deg(0.0, 360.0, 0.01)), n_dense)
    clean = ~dense["is_interfering"]
    out = {"zones": name, "reducers": n, "dense_reducers": n_dense, "dense_clean": int(clean.sum()),
           "cost_s_per_reducer": {"grid_10deg": t10, "grid_1deg": t1, "refined": tr, "screened": ts, "dense_0.01deg": td},
           "refined_over_1deg": tr / t1, "refined_over_10deg": tr / t10, "screened_over_1deg": ts / t1,
           "mean_evaluations": float(ref["n_evaluations"].mean()),
           "screened_decided_by_bounds": float((scr["passes_limits"] >= 0).mean()),
           "interfering": {"refined": int(ref["is_interfering"].sum()), "grid_1deg": int(e1["is_interfering"].sum()),
                           "grid_10deg": int(e10["is_interfering"].sum())}}
    far = np.zeros(n_dense, bool)
    for key in KEYS:
        far |= np.abs(ref[key][:n_dense] - dense[key]) > 0.01
    local = {i: _local_truth(g, ref, i) for i in np.flatnonzero(far & clean)}
    for key in KEYS:
        short = key.split("_")[1]
        diff = ref[key][:n_dense] - dense[key]
        c = diff[clean]
        local_err = [abs(ref[key][i] - v[key]) for i, v in local.items()]
        out[f"{short}_vs_dense"] = {
            "max_abs": float(np.abs(c).max()), "min": float(c.min()), "within_0.01": int((np.abs(c) <= 0.01).sum()),
            "interfering_min": float(np.nanmin(diff[~clean])) if (~clean).any() else None,
            # where the scan is off by more than 0.01″: a 1e-5° scan around the refined argmax
            "beyond_0.01_local_1e-5deg_max_abs": float(max(local_err)) if local_err else None}
        ok = ~ref["is_interfering"]
        out[f"{short}_grid_underestimate"] = {"10deg": _stats(ref[key][ok] - e10[key][ok]),
                                             "1deg": _stats(ref[key][ok] - e1[key][ok])}
    out["screened_5deg_over_1deg"] = ts10 / t1
    out["screened_5deg_decided_by_bounds"] = float((scr10["passes_limits"] >= 0).mean())
    full_fail = ref["is_interfering"] | (ref["max_ke_arcsec"] > LIMITS_ARCSEC[0]) | (ref["max_backlash_arcsec"] > LIMITS_ARCSEC[1])
    for name, r in (("screened", scr), ("screened_5deg", scr10)):
        fail = np.where(r["passes_limits"] >= 0, r["passes_limits"] == 0,
                        r["is_interfering"] | (r["max_ke_arcsec"] > LIMITS_ARCSEC[0]) | (r["max_backlash_arcsec"] > LIMITS_ARCSEC[1]))
        out[f"{name}_decision_mismatches"] = int((fail != full_fail).sum())
    out["failures_refined"] = int(full_fail.sum())
    out["grid_step_sweep"] = {}
    sweep = _interleaved(gd, {"grid_1deg": lambda h: evaluate(h, grid1),
                              **{str(step): (lambda h, step=step: maxima(h, grid_step_deg=step))
                                 for step in steps}})
    for step in steps:
        r, t = sweep[str(step)]
        err = max(float(np.abs(r[k][clean] - dense[k][clean]).max()) for k in KEYS)
        out["grid_step_sweep"][str(step)] = {"cost_over_1deg": t / sweep["grid_1deg"][1], "max_abs_vs_dense": err,
                                             "mean_evaluations": float(r["n_evaluations"].mean())}
    return out


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="200 reducers per zone set, 0.01° scan on 40")
    p.add_argument("--n", type=int, default=1000, help="reducers per zone set")
    p.add_argument("--n-dense", type=int, default=None, help="reducers also scanned at 0.01° (default all)")
    p.add_argument("--seed", type=int, default=2016)
    p.add_argument("--json", help="write the figures to this file")
    a = p.parse_args(argv)
    n = 200 if a.quick else a.n
    n_dense = a.n_dense if a.n_dense is not None else (40 if a.quick else n)
    maxima(sample_geometry(DESIGN, MODIFICATION, THESIS_ZONES, seed=a.seed, count=2))  # compile
    evaluate(sample_geometry(DESIGN, MODIFICATION, THESIS_ZONES, seed=a.seed, count=2), [0.0, 1.0])
    steps = (1.0, 2.0, 3.0, 5.0, 10.0)
    result = {"sets": [zone_set("thesis", 1.0, n, min(n_dense, n), a.seed, steps),
                       zone_set("thesis x3", 3.0, n, min(n_dense, n), a.seed + 1, steps)]}
    text = json.dumps(result, indent=1)
    print(text)
    if a.json:
        with open(a.json, "w") as f:
            f.write(text + "\n")
    return result


if __name__ == "__main__":
    main()
