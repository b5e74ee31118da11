"""Figures (matplotlib, Agg backend): KE/backlash curves, histograms, sweeps."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _runs_of(flags):
    """(first, last) index pairs of the runs of True in ``flags``."""
    import numpy as np

    flags = np.asarray(flags, bool)
    edges = np.flatnonzero(np.diff(np.r_[0, flags.astype(np.int8), 0]))
    return list(zip(edges[::2], edges[1::2] - 1))


def plot_curves(analyses: dict, path: str | Path, *, limits_arcsec: tuple | None = None,
                maxima: dict | None = None) -> Path:
    """KE, backlash and min clearance against input angle (thesis Fig. 2-21 and 2-23), one line per case.

    Interfering angles (no KE or backlash there) are shaded and counted in the legend; a case that
    interferes at every angle says so in the KE and backlash panels, and the clearance panel shows
    by how much. ``limits_arcsec`` = (KE limit, backlash limit) draws the specification limits;
    ``maxima`` = {name: (max KE, max backlash, method)} labels the legend with those maxima (e.g. the
    refined suprema the text reports) instead of the grid's.
    """
    import numpy as np

    fig, (ax_ke, ax_bl, ax_cl) = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True, constrained_layout=True,
                                              gridspec_kw={"height_ratios": [3, 3, 2]})
    notes = []
    for k, (name, a) in enumerate(analyses.items()):
        colour = f"C{k % 10}"
        bad = np.asarray(a.is_interfering_at, bool)
        grid = f"{a.input_deg.size} angles, {a.input_deg[0]:g}..{a.input_deg[-1]:g}°"
        if maxima and name in maxima:
            ke, bl, method = maxima[name]
        else:
            ke, bl, method = a.max_ke_arcsec, a.max_backlash_arcsec, f"grid of {grid}"
        where = f", interfering at {int(bad.sum())} of {bad.size} angles (shaded)" if bad.any() else ""
        ax_ke.plot(a.input_deg, a.ke_arcsec, lw=1.2, color=colour, label=f"{name}: max KE {_fmt(ke)}″ ({method}){where}")
        ax_bl.plot(a.input_deg, a.backlash_arcsec, lw=1.2, color=colour, label=f"{name}: max BL {_fmt(bl)}″ ({method})")
        ax_cl.plot(a.input_deg, np.asarray(a.clearance_mm) * 1e3, lw=1.2, color=colour,
                   label=f"{name}: min {float(np.min(a.clearance_mm)) * 1e3:.2f} µm")
        step = float(a.input_deg[1] - a.input_deg[0]) if a.input_deg.size > 1 else 1.0
        for lo, hi in _runs_of(bad):
            for ax in (ax_ke, ax_bl, ax_cl):
                ax.axvspan(a.input_deg[lo] - step / 2, a.input_deg[hi] + step / 2, color=colour, alpha=0.12, lw=0)
        if bad.all():
            notes.append(f"{name} interferes at every angle of the grid: no KE or backlash (see the clearance)")
    if limits_arcsec is not None:
        for ax, lim, what in ((ax_ke, limits_arcsec[0], "KE"), (ax_bl, limits_arcsec[1], "backlash")):
            if lim is not None:
                ax.axhline(lim, color="#c0392b", ls="-", lw=1.5, label=f"{what} limit {lim:g}″")
    ax_cl.axhline(0.0, color="#c0392b", ls=":", lw=1, label="0: a pin touches; below: it overlaps the disk")
    ax_ke.set_ylabel("kinematic error (arcsec)")
    ax_ke.set_title("Kinematic error (lag, shifted to start at 0)")
    ax_bl.set_ylabel("backlash (arcsec)")
    ax_bl.set_title("Backlash (lead − lag)")
    ax_cl.set_ylabel("min clearance (µm)")
    ax_cl.set_title("Smallest pin clearance at the disk's theoretical position")
    ax_cl.set_xlabel("input crank angle φ1 (deg)")
    for ax in (ax_ke, ax_bl):
        for text in notes:
            ax.text(0.5, 0.3, text, transform=ax.transAxes, ha="center", va="center", fontsize=9, color="#9c0006",
                    wrap=True)
    for ax in (ax_ke, ax_bl, ax_cl):
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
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
