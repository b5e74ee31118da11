"""I-MR (individuals and moving range) control charts of max KE and max backlash over measurement time.

Standard limits for individuals (Montgomery, *Introduction to Statistical Quality Control*, §6.4):
MR_i = |x_i − x_(i−1)|, centre x̄, limits x̄ ± 3·MR̄/d2 with d2 = 1.128 (= x̄ ± 2.66·MR̄); the MR
chart has centre MR̄ and upper limit D4·MR̄, D4 = 3.267 (lower limit 0). Reducers are ordered by
the latest measurement of their parts (by sample index where no time is known); reducers
interfering at every angle have no maxima and are left out of the charts.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

D2, D4 = 1.128, 3.267


@dataclass(frozen=True)
class IMRLimits:
    centre: float
    lower: float
    upper: float
    mr_centre: float
    mr_upper: float

    def out_of_control(self, x: np.ndarray) -> np.ndarray:
        """Indices of points beyond the individuals limits."""
        return np.flatnonzero((x > self.upper) | (x < self.lower))


def imr_limits(x) -> IMRLimits:
    """Limits of the I and MR charts of the individuals ``x`` (at least two values)."""
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        raise ValueError("an I-MR chart needs at least two values")
    mr_bar = float(np.mean(np.abs(np.diff(x))))
    centre = float(np.mean(x))
    return IMRLimits(centre, centre - 3 * mr_bar / D2, centre + 3 * mr_bar / D2, mr_bar, D4 * mr_bar)


def chart_data(lake, results_run: str):
    """(labels, time-ordered max KE, max backlash, whether times are known) of ``results_run``."""
    con = lake.connect()
    rows = con.execute("""
        WITH times AS (
            SELECT a.run_id, a.sample_index, max(i.measured_at_utc) AS t
            FROM assemblies AS a
            JOIN inspections AS i ON i.run_id = a.run_id AND i.part_kind = a.part_kind AND i.part_serial = a.part_serial
            GROUP BY a.run_id, a.sample_index)
        SELECT coalesce(r.serial, CAST(r.sample_index AS VARCHAR)), r.max_ke_arcsec, r.max_backlash_arcsec, t.t
        FROM results AS r
        LEFT JOIN times AS t ON t.run_id = r.sample_run_id AND t.sample_index = r.sample_index
        WHERE r.run_id = $r AND r.max_ke_arcsec IS NOT NULL AND r.max_backlash_arcsec IS NOT NULL
        ORDER BY t.t NULLS LAST, r.sample_index""", {"r": results_run}).fetchall()
    labels = [r[0] for r in rows]
    return labels, np.array([r[1] for r in rows]), np.array([r[2] for r in rows]), any(r[3] is not None for r in rows)


def plot_imr(labels, series: dict, path, timed: bool, limits_arcsec: dict | None = None):
    """PNG of one I chart and one MR chart per quantity in ``series`` (name -> values); returns path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(series), figsize=(6.5 * len(series), 6), constrained_layout=True, squeeze=False)
    idx = np.arange(1, len(labels) + 1)
    for col, (name, x) in enumerate(series.items()):
        lim = imr_limits(x)
        ax = axes[0, col]
        ax.plot(idx, x, "o-", ms=3, lw=1, color="#4878a8")
        bad = lim.out_of_control(x)
        ax.plot(idx[bad], x[bad], "o", ms=6, color="#c0392b", label="beyond the limits" if bad.size else None)
        for v, style in ((lim.centre, "-"), (lim.upper, "--"), (lim.lower, "--")):
            ax.axhline(v, color="#555", ls=style, lw=1)
        if limits_arcsec and limits_arcsec.get(name) is not None:
            ax.axhline(limits_arcsec[name], color="#c0392b", ls=":", lw=1.5, label=f"spec limit {limits_arcsec[name]:g}″")
        ax.set(title=f"I chart of {name}: x̄ {lim.centre:.1f}″, limits {lim.lower:.1f} .. {lim.upper:.1f}″",
               ylabel=f"{name} (arcsec)")
        if bad.size or limits_arcsec:
            ax.legend(fontsize=8)
        mr = np.abs(np.diff(x))
        ax = axes[1, col]
        ax.plot(idx[1:], mr, "o-", ms=3, lw=1, color="#4878a8")
        ax.axhline(lim.mr_centre, color="#555", lw=1)
        ax.axhline(lim.mr_upper, color="#555", ls="--", lw=1)
        ax.set(title=f"moving range: MR̄ {lim.mr_centre:.1f}″, upper limit {lim.mr_upper:.1f}″",
               ylabel="moving range (arcsec)",
               xlabel="reducer, in order of measurement" if timed else "reducer, in sample order (no measurement time)")
        for a in axes[:, col]:
            a.xaxis.get_major_locator().set_params(integer=True)
            a.grid(True, alpha=0.3)
    fig.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(fig)
    return path
