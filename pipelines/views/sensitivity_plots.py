"""Figures of the sensitivity runs and the report section that shows them.

* :func:`plot_sweep` — max KE and max backlash against a swept value with the regression lines of
  ``queries/sensitivity.sql`` and, below, the local sensitivity (thesis Fig. 3-22 … 3-46);
* :func:`plot_grid` — a two-axis sweep as heatmaps of max KE and max backlash (thesis Fig. 3-27 …
  3-34 for the position-degree classes);
* :func:`plot_pareto` — the contribution table as Pareto bars with the cumulative line;
* :func:`sensitivity_report_section` — HTML fragment + PNG files for ``cyclo report``.
"""
from __future__ import annotations

import base64
import html
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import polars as pl  # noqa: E402

from pipelines.lake import Lake  # noqa: E402

from ..jobs.sensitivity.queries import run_query  # noqa: E402

RESPONSE_LABELS = {"max_ke_arcsec": "max kinematic error (arcsec)", "max_backlash_arcsec": "max backlash (arcsec)"}
SIDE_STYLE = {"all": ("tab:red", "-"), "below_base": ("tab:purple", "--"), "above_base": ("tab:green", "--")}


def _scale(unit: str) -> tuple[float, str]:
    """Factor from the value's unit to the slope's unit, and the slope's unit name."""
    return {"mm": (1000.0, "µm"), "rad": (1000.0, "mrad")}.get(unit, (1.0, unit))


def slope_suffix(unit: str) -> str:
    """Suffix of the slope columns of queries/sensitivity*.sql for a swept value in ``unit``."""
    return {"mm": "um", "rad": "mrad"}.get(unit, "deg")


def _save(fig, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_sweep(points: pl.DataFrame, fits: pl.DataFrame, path: str | Path, title: str = "") -> Path:
    """Value vs max KE / max backlash with regression lines, and the local slope below.

    ``points``: rows of ``sensitivity_points`` for one sweep and one target; ``fits``: rows of
    ``sensitivity`` for the same target (one per side).
    """
    points = points.sort("value")
    unit = points["unit"][0]
    factor, slope_unit = _scale(unit)
    shown, shown_unit = (1000.0, "mrad") if unit == "rad" else (1.0, unit)  # angles in rad drawn in mrad
    x = points["value"].to_numpy() * shown
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True, constrained_layout=True)
    for col, (resp, short) in enumerate((("max_ke_arcsec", "ke"), ("max_backlash_arcsec", "backlash"))):
        ax, ax_slope = axes[0, col], axes[1, col]
        y = points[resp].to_numpy().astype(float)
        ax.plot(x, y, "o", ms=4, color="tab:blue", label="exact solver")
        bad = points["is_interfering"].to_numpy()
        if bad.any():
            ax.plot(x[bad], np.zeros(bad.sum()), "x", color="black", label="interferes")
        lines = []
        for fit in fits.iter_rows(named=True):
            slope = fit[f"slope_{short}_arcsec_per_{slope_suffix(unit)}"]
            if slope is None or fit["value_mean"] is None:
                continue
            mean = fit[f"max_{short}_mean_arcsec"]
            lo, hi = fit["value_min"], fit["value_max"]
            if fit["side"] == "below_base":
                hi = fit["base_value"]
            elif fit["side"] == "above_base":
                lo = fit["base_value"]
            xs = np.array([lo, hi])
            color, style = SIDE_STYLE[fit["side"]]
            r2 = fit[f"r2_{short}"]
            label = f"{fit['side']}: {slope:+.4g}″/{slope_unit}, R² {r2:.4f}" if r2 is not None else fit["side"]
            ax.plot(xs * shown, mean + slope * (xs - fit["value_mean"]) * factor, style, color=color, lw=1.4,
                    label=label)
            lines.append(label)
        ax.set_ylabel(RESPONSE_LABELS[resp])
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
        local = points[f"local_slope_{short}_arcsec_per_{slope_suffix(unit)}"].to_numpy().astype(float)
        ax_slope.plot(x, local, ".-", color="tab:orange")
        ax_slope.axhline(0.0, color="grey", lw=0.8)
        ax_slope.set_ylabel(f"local sensitivity (″/{slope_unit})")
        ax_slope.set_xlabel(f"{points['target'][0]} ({shown_unit})")
        ax_slope.grid(True, alpha=0.3)
    fig.suptitle(title or points["sweep_name"][0], fontsize=11)
    return _save(fig, path)


def plot_grid(points: pl.DataFrame, path: str | Path, title: str = "") -> Path:
    """Heatmaps of max KE and max backlash over a two-axis sweep (x: axis 1, y: axis 2).

    ``points``: ``sensitivity_points`` rows of one two-axis sweep (every target).
    """
    ke, bl, xlab, ylab, xticks, yticks = _grid(points)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6), constrained_layout=True)
    for ax, z, label in ((axes[0], ke, RESPONSE_LABELS["max_ke_arcsec"]),
                         (axes[1], bl, RESPONSE_LABELS["max_backlash_arcsec"])):
        im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis")
        fig.colorbar(im, ax=ax, label=label)
        ax.set_xticks(range(len(xticks)), xticks, rotation=90, fontsize=7)
        ax.set_yticks(range(len(yticks)), yticks, fontsize=8)
        ax.set_xlabel(xlab, fontsize=9)
        ax.set_ylabel(ylab, fontsize=9)
    fig.suptitle(title or points["sweep_name"][0], fontsize=11)
    return _save(fig, path)


def _grid(points: pl.DataFrame):
    """(KE, BL) arrays indexed [axis-2 step, axis-1 step], axis labels and tick labels."""
    axis_labels, ticks = [], []
    for a in (1, 2):
        rows = points.filter(pl.col("axis") == a)
        targets = rows["target"].unique(maintain_order=True).to_list()
        per_step = rows.group_by("step_index", maintain_order=True).agg(
            [pl.col("value").filter(pl.col("target") == t).first().alias(t) for t in targets]).sort("step_index")
        unit = rows["unit"][0]
        axis_labels.append(f"{rows['axis_name'][0]}: " + " / ".join(targets) + f" ({unit})")
        ticks.append(["/".join(f"{v:g}" for v in r[1:]) for r in per_step.iter_rows()])
    first = points.filter(pl.col("axis") == 1).unique(["sample_index"]).sort("sample_index")
    steps1 = first["step_index"].to_numpy()
    steps2 = first["other_step_index"].to_numpy()
    shape = (int(steps2.max()) + 1, int(steps1.max()) + 1)
    out = []
    for resp in ("max_ke_arcsec", "max_backlash_arcsec"):
        z = np.full(shape, np.nan)
        z[steps2, steps1] = first[resp].to_numpy().astype(float)
        out.append(z)
    return out[0], out[1], axis_labels[0], axis_labels[1], ticks[0], ticks[1]


def plot_pareto(contrib: pl.DataFrame, path: str | Path, title: str = "") -> Path:
    """Pareto bars of each error's share of the variance (per response) with the cumulative line."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.4), constrained_layout=True)
    for ax, resp in zip(axes, ("max_ke_arcsec", "max_backlash_arcsec")):
        rows = contrib.filter(pl.col("response") == resp).sort("pareto_rank")
        if rows.height == 0:
            ax.set_visible(False)
            continue
        names = rows["error"].to_list()
        share = rows["share_pct"].to_numpy()
        colors = ["lightgrey" if n == "interactions" else "tab:blue" for n in names]
        ax.bar(names, share, color=colors)
        ax.set_ylabel("share of variance (%)")
        ax.set_title(f"{RESPONSE_LABELS[resp]}  (σ = {rows['response_std_arcsec'][0]:.2f}″, "
                     f"N = {rows['n_samples'][0]})", fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
        twin = ax.twinx()
        twin.plot(names, rows["cumulative_share_pct"].to_numpy(), "o-", color="tab:red")
        twin.set_ylim(0, 105)
        twin.set_ylabel("cumulative (%)", color="tab:red")
    fig.suptitle(title or "Contribution of each error to the variance", fontsize=11)
    return _save(fig, path)


# -- report section --------------------------------------------------------------------------------

def _img(path: Path, caption: str, embed: bool) -> str:
    src = ("data:image/png;base64," + base64.b64encode(path.read_bytes()).decode()) if embed else path.name
    return (f'<figure><img src="{src}" alt="{html.escape(caption)}" style="max-width:100%">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def _fmt(v, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "–"
    return f"{v:.{digits}g}" if isinstance(v, float) else html.escape(str(v))


def slopes_html(fits: pl.DataFrame) -> str:
    """The slopes table (sensitivity.sql) as an HTML table."""
    head = ("<tr><th>sweep</th><th>parameter</th><th>side</th><th>range</th><th>points</th>"
            "<th>max KE slope</th><th>R²</th><th>max BL slope</th><th>R²</th></tr>")
    body = []
    for r in fits.iter_rows(named=True):
        per = slope_suffix(r["unit"])
        unit = {"um": "″/µm", "mrad": "″/mrad"}.get(per, "″/°")
        body.append(
            f"<tr><td>{html.escape(r['sweep_name'])}</td><td>{html.escape(r['target'])}</td><td>{r['side']}</td>"
            f"<td>{_fmt(r['value_min'])} … {_fmt(r['value_max'])} {r['unit']}</td><td>{r['n_points']}"
            + (f" ({r['n_interfering']} interfering)" if r["n_interfering"] else "") + "</td>"
            f"<td>{_fmt(r[f'slope_ke_arcsec_per_{per}'])} {unit}</td><td>{_fmt(r['r2_ke'])}</td>"
            f"<td>{_fmt(r[f'slope_backlash_arcsec_per_{per}'])} {unit}</td><td>{_fmt(r['r2_backlash'])}</td></tr>")
    return f'<table class="sensitivity">{head}{"".join(body)}</table>'


def one_disk_html(rows: pl.DataFrame) -> str:
    """The two disks vs disk 1 alone table (sensitivity_one_disk.sql) as an HTML table."""
    head = ("<tr><th>sweep</th><th>error</th><th>unit</th><th>max KE slope</th><th>disk 1 alone</th><th>KE</th>"
            "<th>max BL slope</th><th>disk 1 alone</th><th>BL</th></tr>")
    body = [f"<tr><td>{html.escape(r['sweep_name'])}</td><td>{html.escape(r['target'])}</td><td>{r['slope_unit']}</td>"
            f"<td>{_fmt(r['slope_ke'])}</td><td>{_fmt(r['slope_ke_one_disk'])}</td><td>{r['verdict_ke'] or '–'}</td>"
            f"<td>{_fmt(r['slope_backlash'])}</td><td>{_fmt(r['slope_backlash_one_disk'])}</td>"
            f"<td>{r['verdict_backlash'] or '–'}</td></tr>" for r in rows.iter_rows(named=True)]
    return f'<table class="sensitivity">{head}{"".join(body)}</table>'


def contribution_html(contrib: pl.DataFrame) -> str:
    head = "<tr><th>response</th><th>rank</th><th>error</th><th>share</th><th>cumulative</th><th>what</th></tr>"
    body = [f"<tr><td>{r['response']}</td><td>{r['pareto_rank']}</td><td>{html.escape(r['error'])}</td>"
            f"<td>{r['share_pct']:.1f} %</td><td>{r['cumulative_share_pct']:.1f} %</td>"
            f"<td>{html.escape(r['description'])}</td></tr>" for r in contrib.iter_rows(named=True)]
    return f'<table class="contribution">{head}{"".join(body)}</table>'


def _sources(lake: Lake, run_id: str) -> dict[str, str]:
    """Sweep name -> where it comes from (thesis table and figures, or 'user-defined'), from the manifest."""
    sweeps = lake.run_info(run_id)["parameters"].get("sweeps", [])
    return {s.get("name"): s.get("source", "user-defined") for s in sweeps if isinstance(s, dict)}


def _caption(sweep: str, what: str, source: str) -> str:
    from ..jobs.sensitivity.thesis import THESIS_DEFINITIONS, THESIS_STATEMENTS

    text = f"{what} [{source}]"
    if sweep in THESIS_DEFINITIONS and source == THESIS_DEFINITIONS[sweep]["source"]:
        text += f" Thesis: {THESIS_STATEMENTS[sweep]}"
    return text


def sweep_figures(lake: Lake, run_id: str, out_dir: Path) -> list[tuple[Path, str]]:
    """PNG figures of every sweep in a sensitivity run, with captions."""
    fits = run_query(lake, "sensitivity", run_id=run_id)
    points = run_query(lake, "sensitivity_points", run_id=run_id)
    sources = _sources(lake, run_id)
    out = []
    for sweep in points["sweep_name"].unique(maintain_order=True).to_list():
        rows = points.filter(pl.col("sweep_name") == sweep)
        title = fits.filter(pl.col("sweep_name") == sweep)["sweep_title"][0]
        source = sources.get(sweep, "user-defined")
        if rows["axis"].max() == 2:
            path = plot_grid(rows, out_dir / f"sweep_{sweep}.png", title)
            out.append((path, _caption(sweep, f"{title}: max KE and max backlash over the grid.", source)))
            continue
        for target in rows["target"].unique(maintain_order=True).to_list():
            t_rows = rows.filter(pl.col("target") == target)
            t_fits = fits.filter((pl.col("sweep_name") == sweep) & (pl.col("target") == target))
            name = sweep if target == rows["target"][0] else f"{sweep}_{target}"
            safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in name)
            path = plot_sweep(t_rows, t_fits, out_dir / f"sweep_{safe}.png", title)
            out.append((path, _caption(sweep, f"{title}: max KE and max backlash against {target}, regression "
                                       "lines (queries/sensitivity.sql) and local slope.", source)))
    return out


def sensitivity_report_section(lake: Lake, run_id: str, out_dir: str | Path | None = None,
                               embed: bool = True) -> tuple[str, list[Path]]:
    """HTML fragment and PNG paths for ``run_id`` in ``cyclo report``.

    A ``sensitivity`` run gives the slopes table and one figure per sweep; a ``contribution``
    run, or a sample/evaluate run that has one, gives the Pareto table and chart. Other runs give
    an empty fragment. PNGs go to ``out_dir`` (a new temporary directory by default); ``embed``
    inlines them as base64 so the fragment is self-contained.
    """
    out_dir = Path(out_dir) if out_dir is not None else Path(tempfile.mkdtemp(prefix="cyclo-sensitivity-"))
    kind = lake.run_info(run_id)["kind"]
    parts, pngs = [], []
    if kind == "sensitivity":
        fits = run_query(lake, "sensitivity", run_id=run_id)
        parts.append("<h2>Sensitivity of max KE and max backlash (thesis §3.3)</h2>")
        parts.append("<p>Linear-regression slopes (thesis Eq. 3.3) per swept parameter; "
                     "below/above base fit each side of the base value.</p>")
        parts.append(slopes_html(fits))
        one_disk = run_query(lake, "sensitivity_one_disk", run_id=run_id)
        if one_disk.height:
            parts.append("<h2>Two disks against disk 1 alone (docs/assemblies.md)</h2>")
            parts.append("<p>Each assembly slope beside the same error's on disk 1 alone (same pin ring and output "
                         "pins): <em>cancels</em> where the other disk masks the error, <em>adds</em> where the "
                         "disks add it (queries/sensitivity_one_disk.sql).</p>")
            parts.append(one_disk_html(one_disk))
        for path, caption in sweep_figures(lake, run_id, out_dir):
            parts.append(_img(path, caption, embed))
            pngs.append(path)
    else:
        if kind == "contribution":
            contrib = run_query(lake, "contribution", run_id=run_id)
        else:  # the samples run analysed, or the results run (evaluate) the shares were fitted on
            contrib = run_query(lake, "contribution")
            contrib = contrib.filter((pl.col("source_run_id") == run_id) | (pl.col("results_run_id") == run_id))
        if contrib.height:
            latest = contrib["run_id"].max()
            contrib = contrib.filter(pl.col("run_id") == latest)
            source = contrib["source_run_id"][0]
            path = plot_pareto(contrib, out_dir / f"contribution_{source}.png",
                               f"Share of the variance of max KE / max backlash, run {source}")
            parts.append("<h2>Which error to machine more precisely</h2>")
            parts.append(f"<p>{html.escape(contrib['method'][0])}.</p>")
            parts.append(contribution_html(contrib))
            parts.append(_img(path, "Pareto chart of the contributions", embed))
            pngs.append(path)
    return "\n".join(parts), pngs
