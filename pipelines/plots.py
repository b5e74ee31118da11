"""Figures (matplotlib, Agg backend): KE/backlash curves, histograms, sweeps."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot_curves(analyses: dict, path: str | Path) -> Path:
    """KE and backlash against input angle (thesis Fig. 2-21 and 2-23), one line per case."""
    fig, (ax_ke, ax_bl) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True, constrained_layout=True)
    for name, a in analyses.items():
        ax_ke.plot(a.input_deg, a.ke_arcsec, lw=1.2, label=f"{name} (max KE {_fmt(a.max_ke_arcsec)}″)")
        ax_bl.plot(a.input_deg, a.backlash_arcsec, lw=1.2, label=f"{name} (max BL {_fmt(a.max_backlash_arcsec)}″)")
    ax_ke.set_ylabel("kinematic error (arcsec)")
    ax_ke.set_title("Kinematic error (lag, shifted to start at 0)")
    ax_bl.set_ylabel("backlash (arcsec)")
    ax_bl.set_xlabel("input crank angle φ1 (deg)")
    ax_bl.set_title("Backlash (lead − lag)")
    for ax in (ax_ke, ax_bl):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _fmt(v) -> str:
    return "n/a" if v is None else f"{v:.2f}"
