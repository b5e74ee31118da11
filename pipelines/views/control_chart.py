"""I-MR (individuals and moving range) control charts of max KE and max backlash over measurement time.

Standard limits for individuals (Montgomery, *Introduction to Statistical Quality Control*, §6.4):
MR_i = |x_i − x_(i−1)|, centre x̄, σ̂ = MR̄/d2 with d2 = 1.128, limits x̄ ± 3σ̂ (= x̄ ± 2.66·MR̄); the MR
chart has centre MR̄ and upper limit D4·MR̄, D4 = 3.267 (lower limit 0). A maximum cannot be negative,
so a lower limit below 0 is clipped at 0 (and the chart says so).

Beyond "a point outside the limits", the eight tests for special causes of ISO 7870-2:2013 §6.5 (Nelson,
J. Qual. Technol. 16 (1984) 237) are applied to the individuals, with zones A/B/C at 3/2/1 σ̂:

1. one point beyond zone A (outside x̄ ± 3σ̂);
2. nine points in a row on one side of the centre line;
3. six points in a row steadily increasing or decreasing;
4. fourteen points in a row alternating up and down;
5. two of three points in a row in zone A or beyond, on one side;
6. four of five points in a row in zone B or beyond, on one side;
7. fifteen points in a row within zone C (either side: stratification);
8. eight points in a row on both sides with none in zone C (mixture).

Max KE and max backlash have an upper specification limit only: a signal *below* the centre line (a
run of low backlash) is a shift of the process, not a failure; the charts call it favourable.
Reducers are ordered by the latest measurement of their parts (by sample index where no time is known,
queries/control_chart.sql); reducers interfering at every angle have no maxima and are left out.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

D2, D4 = 1.128, 3.267

#: the tests of ISO 7870-2 §6.5: number -> (points in the window, description)
TESTS = {
    1: (1, "a point beyond 3σ"),
    2: (9, "9 points in a row on one side of the centre line"),
    3: (6, "6 points in a row steadily increasing or decreasing"),
    4: (14, "14 points in a row alternating up and down"),
    5: (3, "2 of 3 points in a row beyond 2σ on one side"),
    6: (5, "4 of 5 points in a row beyond 1σ on one side"),
    7: (15, "15 points in a row within 1σ of the centre line"),
    8: (8, "8 points in a row beyond 1σ on both sides"),
}


@dataclass(frozen=True)
class IMRLimits:
    centre: float
    lower: float
    upper: float
    mr_centre: float
    mr_upper: float
    sigma: float = float("nan")  # σ̂ = MR̄ / d2
    is_lower_clipped: bool = False  # centre − 3σ̂ lay below the physical bound and was clipped to it

    def out_of_control(self, x: np.ndarray) -> np.ndarray:
        """Indices of points beyond the individuals limits."""
        return np.flatnonzero((x > self.upper) | (x < self.lower))


def imr_limits(x, physical_lower: float | None = 0.0) -> IMRLimits:
    """Limits of the I and MR charts of the individuals ``x`` (at least two values).

    ``physical_lower``: the smallest value the quantity can take (0 for a maximum); a lower limit
    below it is clipped to it. None: no clipping.
    """
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        raise ValueError("an I-MR chart needs at least two values")
    mr_bar = float(np.mean(np.abs(np.diff(x))))
    centre = float(np.mean(x))
    sigma = mr_bar / D2
    lower = centre - 3 * sigma
    clipped = physical_lower is not None and lower < physical_lower
    return IMRLimits(centre, physical_lower if clipped else lower, centre + 3 * sigma, mr_bar, D4 * mr_bar,
                     sigma, bool(clipped))


@dataclass(frozen=True)
class Signal:
    """One test of ISO 7870-2 that fired: ending at point ``index`` (0-based), on ``side``."""

    test: int
    index: int
    side: str  # "above" | "below" the centre line, or "both" (tests 3, 4, 7, 8 where no side applies)

    @property
    def is_favourable(self) -> bool:
        """A shift below the centre line of a quantity with an upper specification limit only."""
        return self.side == "below"

    def text(self, labels=None) -> str:
        who = labels[self.index] if labels is not None else f"point {self.index + 1}"
        side = {"above": ", above the centre", "below": ", below the centre (favourable: upper limit only)",
                "both": ""}[self.side]
        return f"test {self.test} ({TESTS[self.test][1]}) at {who}{side}"


def _runs(flags: np.ndarray, length: int) -> np.ndarray:
    """Indices i where flags[i-length+1 .. i] are all true."""
    if flags.size < length:
        return np.empty(0, dtype=np.int64)
    window = np.convolve(flags.astype(np.int64), np.ones(length, dtype=np.int64), mode="valid")
    return np.flatnonzero(window == length) + length - 1


def _counts(flags: np.ndarray, length: int, at_least: int) -> np.ndarray:
    """Flagged indices i with at least ``at_least`` flags among the (up to) ``length`` points ending at i."""
    if flags.size == 0:
        return np.empty(0, dtype=np.int64)
    window = np.convolve(flags.astype(np.int64), np.ones(length, dtype=np.int64), mode="full")[: flags.size]
    return np.flatnonzero(flags & (window >= at_least))


def special_causes(x, limits: IMRLimits | None = None) -> list[Signal]:
    """Every test of ISO 7870-2 §6.5 that fires on the individuals ``x``, one signal per test and end point.

    Uses the unclipped zones x̄ ± k·σ̂ (test 1 also counts a point below a clipped lower limit).
    Returns signals in order of point, then test.
    """
    x = np.asarray(x, dtype=float)
    lim = limits or imr_limits(x)
    out: list[Signal] = []
    if x.size == 0 or not np.isfinite(lim.sigma):
        return out
    z = (x - lim.centre) / lim.sigma if lim.sigma > 0 else np.zeros_like(x)
    above, below = x > lim.centre, x < lim.centre

    def add(test, idx, side):
        out.extend(Signal(test, int(i), side) for i in idx)

    add(1, np.flatnonzero((z > 3) | (x > lim.upper)), "above")
    add(1, np.flatnonzero((z < -3) | (x < lim.lower)), "below")
    add(2, _runs(above, 9), "above")
    add(2, _runs(below, 9), "below")
    d = np.diff(x)
    add(3, _runs(d > 0, 5) + 1, "both")
    add(3, _runs(d < 0, 5) + 1, "both")
    alternating = (d[1:] * d[:-1]) < 0 if d.size > 1 else np.zeros(0, dtype=bool)
    add(4, _runs(alternating, 12) + 2, "both")
    add(5, _counts(z > 2, 3, 2), "above")
    add(5, _counts(z < -2, 3, 2), "below")
    add(6, _counts(z > 1, 5, 4), "above")
    add(6, _counts(z < -1, 5, 4), "below")
    if lim.sigma > 0:
        add(7, _runs(np.abs(z) < 1, 15), "both")
    add(8, np.array([i for i in _runs(np.abs(z) > 1, 8) if (z[i - 7:i + 1] > 1).any() and (z[i - 7:i + 1] < -1).any()],
                    dtype=np.int64), "both")
    return sorted(out, key=lambda s: (s.index, s.test, s.side))


def chart_data(lake, results_run: str):
    """(labels, time-ordered max KE, max backlash, whether times are known) of ``results_run``."""
    from ..lake.queries import run_query

    rows = run_query(lake, "control_chart", {"run_id": results_run})
    return (rows["reducer"].to_list(), rows["max_ke_arcsec"].to_numpy(), rows["max_backlash_arcsec"].to_numpy(),
            bool(rows["measured_at_utc"].is_not_null().any()))


def plot_imr(labels, series: dict, path, timed: bool, limits_arcsec: dict | None = None):
    """PNG of one I chart and one MR chart per quantity in ``series`` (name -> values); returns path.

    Control limits are grey dashed lines; the specification limit is a red solid line labelled as such;
    points that fire a test of ISO 7870-2 are ringed (red above the centre, green below: favourable).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(series), figsize=(6.5 * len(series), 6), constrained_layout=True, squeeze=False)
    idx = np.arange(1, len(labels) + 1)
    for col, (name, x) in enumerate(series.items()):
        lim = imr_limits(x)
        ax = axes[0, col]
        ax.plot(idx, x, "o-", ms=3, lw=1, color="#4878a8")
        signals = special_causes(x, lim)
        up = sorted({s.index for s in signals if not s.is_favourable})
        down = sorted({s.index for s in signals if s.is_favourable} - set(up))
        if up:
            ax.plot(idx[up], x[up], "o", ms=8, mfc="none", mec="#c0392b", mew=1.5,
                    label="special cause (ISO 7870-2 tests)")
        if down:
            ax.plot(idx[down], x[down], "o", ms=8, mfc="none", mec="#2e8b57", mew=1.5,
                    label="special cause below the centre (favourable)")
        ax.axhline(lim.centre, color="#555", ls="-", lw=1, label="centre x̄")
        ax.axhline(lim.upper, color="#555", ls="--", lw=1, label="control limits x̄ ± 3σ̂")
        ax.axhline(lim.lower, color="#555", ls="--", lw=1)
        if limits_arcsec and limits_arcsec.get(name) is not None:
            ax.axhline(limits_arcsec[name], color="#c0392b", ls="-", lw=2,
                       label=f"specification limit {limits_arcsec[name]:g}″ (upper only)")
        clipped = " (lower clipped at 0)" if lim.is_lower_clipped else ""
        ax.set(title=f"I chart of {name}: x̄ {lim.centre:.1f}″, limits {lim.lower:.1f} .. {lim.upper:.1f}″{clipped}",
               ylabel=f"{name} (arcsec)")
        ax.legend(fontsize=7, loc="best")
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


def signals_html(labels, series: dict) -> str:
    """HTML list of the tests that fired per quantity (or that none did), and any clipped lower limit."""
    import html

    items = []
    for name, x in series.items():
        lim = imr_limits(x)
        signals = special_causes(x, lim)
        note = (f" Lower control limit clipped at 0 (x̄ − 3σ̂ = {lim.centre - 3 * lim.sigma:.1f}″; a maximum "
                "cannot be negative).") if lim.is_lower_clipped else ""
        if not signals:
            items.append(f"<li>{html.escape(name)}: no test of ISO 7870-2 fires.{note}</li>")
            continue
        shown = "; ".join(html.escape(s.text(labels)) for s in signals[:12])
        more = f"; and {len(signals) - 12} more" if len(signals) > 12 else ""
        adverse = sum(1 for s in signals if not s.is_favourable)
        items.append(f"<li>{html.escape(name)}: {len(signals)} signal{'s' if len(signals) != 1 else ''} "
                     f"({adverse} not favourable): {shown}{more}.{note}</li>")
    return "<ul class=\"signals\">" + "".join(items) + "</ul>"
