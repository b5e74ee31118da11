"""docs/images/loaded_crank_angle.png: LM at ±3 % of T_r, K, F_max and p0,max against the crank angle for the
thesis design with appendix 1 set 1 errors and the bundled two-disk reducer with output pins; with
``--mc LAKE RUN``, docs/images/loaded_mc_class1_set1.png: the histograms of a results run's loaded columns
with the limits recorded with it (docs/loaded.md).

    .venv/bin/python tools/loaded_figures.py [OUT.png]
    .venv/bin/python tools/loaded_figures.py --mc /tmp/load_lake mc-c1s1-eval [OUT.png]
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASES = {"thesis design, appendix 1 set 1": "appendix1_set1_loaded.json",
         "two disks with output pins": "two_disk_output_pins_loaded.json"}


def main(out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sys.path.insert(0, str(ROOT))
    from engine.casefile import load_case

    deg = np.arange(0.0, 360.5, 1.0)
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    for (label, name), colour in zip(CASES.items(), ("tab:blue", "tab:red")):
        case = load_case(ROOT / "data" / "examples" / "loaded" / name)
        a = case.analyze_loaded(deg, refine=False)
        s = a.summary()
        for ax, values, what in ((axes[0, 0], a.lost_motion_arcmin, f"max {s['max_lost_motion_arcmin']:.2f}′"),
                                 (axes[0, 1], a.rigidity_Nm_per_arcmin, f"min {s['min_rigidity_Nm_per_arcmin']:.1f}"),
                                 (axes[1, 0], a.max_contact_force_N, f"max {s['max_contact_force_N']:.0f} N"),
                                 (axes[1, 1], a.max_hertz_pressure_MPa, f"max {s['max_hertz_pressure_MPa']:.0f} MPa")):
            ax.plot(deg, values, color=colour, label=f"{label} ({what})")
    axes[1, 1].axhline(1500.0, color="k", ls="--", lw=1, label="1.5 GPa")
    for ax, title in ((axes[0, 0], "lost motion at ±3 % of T_r, arcmin"), (axes[0, 1], "torsional rigidity K, N·m/arcmin"),
                      (axes[1, 0], "largest pin force F_max at ±T_r, N"), (axes[1, 1], "largest Hertz pressure p0 at ±T_r, MPa")):
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("input crank angle, deg (1° grid)")
    fig.suptitle("Under load: T_r = 50 N·m, L = 10 mm, steel, Johnson line contact, frictionless", fontsize=11)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def monte_carlo(lake_dir: str, run_id: str, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sys.path.insert(0, str(ROOT))
    from pipelines.lake import Lake
    from pipelines.lake.queries import run_query

    lake = Lake(lake_dir)
    r = lake.read("results", run_id)
    rel = run_query(lake, "loaded_reliability", {"run_id": run_id}).row(0, named=True)
    n = rel["n_samples"]
    fig, axes = plt.subplots(1, 3, figsize=(14.5, 3.8))
    for ax, col, limit_key, prefix, what in (
            (axes[0], "max_lost_motion_arcmin", "lost_motion_limit_arcmin", "lost_motion", "max lost motion at ±3 % of T_r, arcmin"),
            (axes[1], "min_rigidity_Nm_per_arcmin", "rigidity_limit_Nm_per_arcmin", "rigidity", "min torsional rigidity, N·m/arcmin"),
            (axes[2], "max_hertz_pressure_MPa", "allowable_hertz_MPa", "hertz", "max Hertz pressure p0, MPa")):
        ax.hist(r[col].to_numpy(), bins=40, color="tab:blue")
        limit = rel[limit_key]
        ax.axvline(limit, color="k", ls="--", lw=1)
        k = rel[f"n_{prefix}_failures"]
        ax.set_title(f"{what}\nlimit {limit:g} (dashed): {k} of {n} fail, 95 % CP "
                     f"[{100 * rel[f'{prefix}_failure_rate_lower']:.3g} %, {100 * rel[f'{prefix}_failure_rate_upper']:.3g} %]",
                     fontsize=8.5)
        ax.set_ylabel("reducers")
    fig.suptitle(f"Monte Carlo of class 1 set 1 zones under load: n = {n} reducers ({rel['loaded_maxima_method']} "
                 "extrema), T_r = 50 N·m, L = 10 mm", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--mc":
        monte_carlo(sys.argv[2], sys.argv[3], Path(sys.argv[4]) if len(sys.argv) > 4
                    else ROOT / "docs" / "images" / "loaded_mc_class1_set1.png")
    else:
        main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "images" / "loaded_crank_angle.png")
