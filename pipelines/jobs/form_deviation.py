"""Form deviation against failures for measured lots (docs/measured-profiles.md).

The registration of a disk's trace (engine/registration.py) fits what the parametric model carries —
D_A and per-tooth pitch, with the trace's centre and rotation — and leaves each tooth's residual
form deviation. An evaluate run of reducers with measured traces stores, per disk and tooth, that
residual (``disk_form_deviations``); the query ``form_deviation`` sets each measured reducer's worst
tooth beside its evaluation on the trace, and this module turns it into the report section (a
scatter of residual p-p against max KE and max backlash with the limits and the failures marked, a
table of the worst disks) and the ``cyclo sensitivity --form-deviation`` table.
"""
from __future__ import annotations

import base64
import html
import math
import os
from pathlib import Path

import numpy as np
import polars as pl

from ..lake.queries import run_query

#: disks listed in the report's table of the worst form deviations
WORST_DISKS = 10


def registrations_frame(lake, sample_run_id: str) -> pl.DataFrame:
    """``disk_form_deviations`` rows of every traced disk of ``sample_run_id`` (one per disk and tooth)."""
    from engine.geometry import Design, Modification
    from engine.registration import register

    d = lake.read("designs", sample_run_id).row(0, named=True)
    design = Design(nc=int(d["nc"]), Rp=d["Rp_mm"], Rrp=d["Rrp_mm"], e=d["e_mm"])
    modification = Modification(d["dRp_mm"], d["dRrp_mm"])
    traces = lake.read("disk_traces", sample_run_id).sort(["disk_serial", "tooth", "point"])
    parts = []
    for (serial,), rows in traces.group_by(["disk_serial"], maintain_order=True):
        teeth = [rows.filter(pl.col("tooth") == k).select("x_mm", "y_mm").to_numpy() for k in range(1, design.nc + 1)]
        fit = register(teeth, design, modification)
        parts.append(pl.DataFrame({
            "disk_serial": [serial] * design.nc,
            "tooth": np.arange(1, design.nc + 1, dtype=np.int32),
            "form_pv_mm": fit.form_pv_um * 1e-3,
            "form_rms_mm": fit.form_rms_um * 1e-3,
            "pitch_deviation_mm": fit.pitch_deviation_mm,
            "registered_D_A_mm": np.full(design.nc, fit.D_A_mm),
            "centre_x_mm": np.full(design.nc, fit.centre_mm[0]),
            "centre_y_mm": np.full(design.nc, fit.centre_mm[1]),
        }))
    return pl.concat(parts)


def form_deviation(lake, results_run: str, con=None) -> pl.DataFrame:
    """The ``form_deviation`` query of one results run (empty: no reducer evaluated on a trace)."""
    return run_query(lake, "form_deviation", {"run_id": results_run}, con=con)


def correlations(frame: pl.DataFrame) -> dict:
    """Pearson r of max KE and of max backlash with the residual p-p and with the bore offset (None
    with fewer than 3 reducers or a constant column)."""
    out = {}
    for response in ("max_ke_arcsec", "max_backlash_arcsec"):
        for driver in ("max_form_pv_um", "centre_offset_um"):
            f = frame.select(driver, response).drop_nulls()
            r = None
            if f.height >= 3:
                x, y = f[driver].to_numpy(), f[response].to_numpy()
                if x.std() > 0 and y.std() > 0:
                    r = float(np.corrcoef(x, y)[0, 1])
            out[f"r_{response}_{driver}"] = r
    return out


def plot_form_deviation_vs_maxima(frame: pl.DataFrame, path) -> Path:
    """Scatter of residual form p-p (µm) against max KE and max backlash (arcsec), the limits as
    lines, failing reducers marked and labelled by disk serial."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    pv = frame["max_form_pv_um"].to_numpy()
    for ax, (metric, limit, fail, title) in zip(axes, (
            ("max_ke_arcsec", "ke_limit_arcsec", "is_ke_failure", "max KE"),
            ("max_backlash_arcsec", "backlash_limit_arcsec", "is_backlash_failure", "max backlash"))):
        y = frame[metric].to_numpy().astype(float)
        failed = frame[fail].fill_null(False).to_numpy().astype(bool)
        ax.scatter(pv[~failed], y[~failed], c="tab:blue", label="passes")
        ax.scatter(pv[failed], y[failed], c="tab:red", marker="x", s=60, label="fails")
        for x_i, y_i, serial, bad, hit in zip(pv, y, frame["disk_serial"], failed, frame["is_interfering"]):
            if bad and math.isfinite(y_i):
                ax.annotate(serial + (" (interferes)" if hit else ""), (x_i, y_i), textcoords="offset points",
                            xytext=(4, 4), fontsize=8)
        lim = frame[limit].drop_nulls()
        if lim.len():
            ax.axhline(float(lim[0]), color="tab:red", linestyle="--", label=f"limit {float(lim[0]):g}″")
        ax.set_xlabel("residual form deviation, worst tooth p-p (µm)")
        ax.set_ylabel(f"{title} (arcsec)")
        ax.set_title(f"{title} against form deviation")
        ax.legend(fontsize=8)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _cell(v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 10 else f"{v:.1f}"
    return html.escape(str(v))


TABLE_COLUMNS = (("disk_serial", "disk"), ("serial", "reducer"), ("max_form_pv_um", "form p-p µm"),
                 ("max_form_rms_um", "form RMS µm"), ("worst_tooth", "worst tooth"),
                 ("centre_offset_um", "bore offset µm"), ("max_ke_arcsec", "max KE ″"),
                 ("ke_margin_arcsec", "KE margin ″"), ("max_backlash_arcsec", "max backlash ″"),
                 ("backlash_margin_arcsec", "backlash margin ″"), ("is_failure", "fails"))


def form_deviation_section(lake, results_run: str, out_dir) -> tuple[str, str | None]:
    """HTML of the report section (and its PNG path) for a run with measured profiles, else ('', None)."""
    frame = form_deviation(lake, results_run)
    if frame.height == 0:
        return "", None
    path = Path(out_dir) / "form_deviation.png"
    tmp = path.with_name(f".form_deviation.{os.getpid()}.tmp.png")
    plot_form_deviation_vs_maxima(frame, tmp)
    os.replace(tmp, path)
    data = base64.b64encode(path.read_bytes()).decode()
    head = "".join(f"<th>{html.escape(t)}</th>" for _, t in TABLE_COLUMNS)
    body = "".join("<tr>" + "".join(f"<td>{_cell(row[c])}</td>" for c, _ in TABLE_COLUMNS) + "</tr>"
                   for row in frame.head(WORST_DISKS).iter_rows(named=True))
    r = correlations(frame)

    def fmt_r(key):
        return "—" if r[key] is None else f"{r[key]:+.2f}"

    n_fail = int(frame["is_failure"].fill_null(False).sum())
    text = (f"<p>{frame.height} reducers were evaluated on their disk's measured trace; {n_fail} fail. The "
            "residual form deviation is what the registration of the trace (centre, rotation, D_A and "
            "per-tooth pitch fitted) leaves unexplained: the parametric D_A/Fp model does not carry it. "
            f"Pearson r with max KE: {fmt_r('r_max_ke_arcsec_max_form_pv_um')} (form p-p), "
            f"{fmt_r('r_max_ke_arcsec_centre_offset_um')} (bore offset); with max backlash: "
            f"{fmt_r('r_max_backlash_arcsec_max_form_pv_um')} (form p-p), "
            f"{fmt_r('r_max_backlash_arcsec_centre_offset_um')} (bore offset). "
            "Query: <code>cyclo query form_deviation -p run_id=" + html.escape(results_run) + "</code>.</p>")
    return ("<h2 id=\"form-deviation\">Form deviation of the measured disks</h2>" + text
            + f'<figure><img alt="form deviation against max KE and max backlash" src="data:image/png;base64,{data}">'
            "<figcaption>residual form deviation (worst tooth p-p) against max KE and max backlash; "
            "dashed: the limits; ×: failing reducers</figcaption></figure>"
            + f"<h3>Worst disks by form deviation</h3><table><tr>{head}</tr>{body}</table>"), str(path)


def form_deviation_summary(lake, results_run: str) -> dict:
    """The view of one results run: ``results_run_id``, ``reducers`` (the query's rows) and
    ``correlations``. Raises LakeError when no reducer of the run was evaluated on a measured trace."""
    from ..lake import LakeError

    frame = form_deviation(lake, results_run)
    if frame.height == 0:
        raise LakeError(f"--form-deviation: run {results_run!r} has no reducer evaluated on a measured trace "
                        "(ingest trace files beside the inspection files, then cyclo evaluate)")
    return {"results_run_id": results_run, "reducers": frame.to_dicts(), "correlations": correlations(frame)}


def form_deviation_text(summary: dict) -> str:
    """Plain-text table of a :func:`form_deviation_summary` (``cyclo sensitivity --form-deviation``)."""
    cols = [(c, t.replace("″", "arcsec")) for c, t in TABLE_COLUMNS]
    rows = [[t for _, t in cols]]
    for row in summary["reducers"]:
        rows.append([_cell(row[c]) for c, _ in cols])
    widths = [max(len(r[i]) for r in rows) for i in range(len(cols))]
    lines = [f"form deviation of the measured disks, results run {summary['results_run_id']} "
             "(queries/form_deviation.sql), worst form first:"]
    lines += ["  ".join(v.rjust(w) for v, w in zip(r, widths)) for r in rows]
    r = summary["correlations"]
    lines.append("Pearson r: " + ", ".join(
        f"{resp} vs {drv} {'—' if r[f'r_{resp}_{drv}'] is None else format(r[f'r_{resp}_{drv}'], '+.2f')}"
        for resp in ("max_ke_arcsec", "max_backlash_arcsec") for drv in ("max_form_pv_um", "centre_offset_um")))
    return "\n".join(lines)
