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


def plot_distribution(bin_low, bin_high, counts, path: str | Path, *, quantity: str, limit_arcsec=None,
                      n_within=None, n_total=None, note: str = "") -> Path:
    """Histogram of max KE or max backlash with the limit marked (thesis Fig. 4-3 / 4-4 style).

    ``bin_low``/``bin_high``/``counts`` come from ``queries/distribution.sql``; bins above the limit
    are drawn red; the title gives the samples that meet the target, as the thesis's figures do.
    """
    import numpy as np

    lo, hi, n = (np.asarray(v, dtype=float) for v in (bin_low, bin_high, counts))
    fig, ax = plt.subplots(figsize=(7.5, 4.5), constrained_layout=True)
    over = (lo >= limit_arcsec) if limit_arcsec is not None else np.zeros(lo.shape, bool)
    ax.bar(lo[~over], n[~over], width=(hi - lo)[~over], align="edge", color="#4878a8", edgecolor="white", lw=0.5,
           label="samples")
    if over.any():
        ax.bar(lo[over], n[over], width=(hi - lo)[over], align="edge", color="#c0392b", edgecolor="white", lw=0.5,
               label="above the limit")
    if limit_arcsec is not None:
        k = None if n_within is None or not n_total else n_total - n_within
        failures = "" if k is None else f" ({k} sample{'s' if k != 1 else ''} fail{'s' if k == 1 else ''})"
        ax.axvline(limit_arcsec, color="#c0392b", ls="--", lw=1.5, label=f"limit {limit_arcsec:g}″{failures}")
        right = max(float(hi.max()) if hi.size else limit_arcsec, limit_arcsec)
        ax.set_xlim(min(float(lo.min()) if lo.size else 0.0, limit_arcsec) - 0.02 * right, right * 1.04)
    ax.set_xlabel(f"{quantity} (arcsec)")
    ax.set_ylabel("samples")
    if n_within is not None and n_total:
        ax.set_title(f"{quantity}: {n_within} of {n_total} samples meet the target "
                     f"({100.0 * n_within / n_total:.2f} %)")
    else:
        ax.set_title(quantity)
    if note:
        ax.text(0.01, 0.98, note, transform=ax.transAxes, va="top", fontsize=8, color="#555")
    from matplotlib.ticker import MaxNLocator

    ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # counts of reducers
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, metadata={"Software": None})
    plt.close(fig)
    return path
