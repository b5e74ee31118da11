"""One figure of an inspection set: each measured deviation against its tolerance zone (±TZ/2)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from engine.errors import ERRORS
from engine.geometry import nominal_pin_angles

from ..jobs.ingest.inspection import Inspection


def deviations_um(inspection: Inspection) -> dict:
    """Measured deviations from nominal in µm, by quantity (every valid part, assembled or not)."""
    d, parts = inspection.design, inspection.parts
    psi = nominal_pin_angles(d.np)
    radial, tangential, holes = [], [], []
    for ring in parts.rings.values():
        ur = np.stack([np.cos(psi), np.sin(psi)])
        ut = np.stack([-np.sin(psi), np.cos(psi)])
        pos = np.stack([ring.pin_x_mm, ring.pin_y_mm])
        radial.append(((pos * ur).sum(0) - d.Rp) * 1e3)
        tangential.append((pos * ut).sum(0) * 1e3)
        holes.append(np.arange(1, d.np + 1))
    pitch = np.array([np.ptp(disk.tooth_angle_rad) * (d.Rp - d.Rrp) * 1e3 for disk in parts.disks.values()])
    return {
        "hole": np.concatenate(holes) if holes else np.zeros(0),
        "hole_radial": np.concatenate(radial) if radial else np.zeros(0),
        "hole_tangential": np.concatenate(tangential) if tangential else np.zeros(0),
        "pin_radius": (np.array(list(parts.pin_radius_mm.values())) - d.Rrp) * 1e3,
        "D_A": np.array([disk.profile_form_deviation_mm for disk in parts.disks.values()]) * 1e3,
        "Fp_range": pitch,
        "A_A": (np.concatenate([list(parts.crank_eccentricity_mm.values()), *parts.crank_eccentrics_mm.values()])
                - d.e) * 1e3,  # every eccentric of multi-disk cranks
    }


def plot_inspection(inspection: Inspection, tolerances, path: str | Path, zones_source: str = "config [tolerances]") -> Path:
    """PNG of hole position, pin radius, disk and crank deviations with ±TZ/2 of ``tolerances``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    v = deviations_um(inspection)
    tz = {k: getattr(tolerances, k) * 1e3 for k in ERRORS.zone_names}
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), constrained_layout=True)
    ax = axes[0, 0]
    ax.scatter(v["hole"] - 0.12, v["hole_radial"], s=10, label="radial (centre radius − Rp)")
    ax.scatter(v["hole"] + 0.12, v["hole_tangential"], s=10, marker="x", label="tangential")
    _band(ax, tz["A_Rp"], "±A_Rp/2", horizontal=True)
    ax.set(xlabel="hole", ylabel="deviation (µm)", title=f"Pin-ring holes ({len(inspection.parts.rings)} rings)")
    ax.set_xticks(range(1, inspection.design.np + 1))
    ax.legend(fontsize=8)
    for ax, key, zone, title in ((axes[0, 1], "pin_radius", tz["A_Rrp"], "Pin radius − Rrp"),
                                 (axes[1, 1], "A_A", tz["A_A"], "Crank eccentricity − e (A_A)")):
        ax.hist(v[key], bins=max(5, min(30, len(v[key]) // 3 or 1)), color="tab:blue", alpha=0.8)
        _band(ax, zone, "±TZ/2", horizontal=False)
        ax.set(xlabel="deviation (µm)", ylabel="parts", title=f"{title} ({len(v[key])} parts)")
        ax.legend(fontsize=8)
    ax = axes[1, 0]
    ax.scatter(v["D_A"], v["Fp_range"], s=14)
    ax.axvline(-tz["D_A"] / 2, color="tab:red", ls="--", lw=1, label="±D_A zone/2")
    ax.axvline(tz["D_A"] / 2, color="tab:red", ls="--", lw=1)
    ax.axhline(tz["Fp"] / 2, color="tab:orange", ls=":", lw=1, label="Fp zone/2")
    ax.set(xlabel="profile-form deviation D_A (µm)", ylabel="pitch range max F_k − min F_k (µm)",
           title=f"Disks ({len(v['D_A'])})")
    ax.legend(fontsize=8)
    fig.suptitle(f"Measured deviations against the tolerance zones ({zones_source})", fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _band(ax, zone_um: float, label: str, horizontal: bool) -> None:
    line = ax.axhline if horizontal else ax.axvline
    line(-zone_um / 2, color="tab:red", ls="--", lw=1, label=label)
    line(zone_um / 2, color="tab:red", ls="--", lw=1)
