"""The opening of a reliability report: PASS/FAIL against the limits, the failing and near-limit
reducers, and for measured reducers the parts outside their tolerance zones (pipelines/views/diagnose.py)."""
from __future__ import annotations

import html

from .diagnose import NEAR_FRACTION, cause_text, explain, plural
from ..lake import Lake


def lot_of(lake: Lake, results_run: str) -> str | None:
    """The inspection lot evaluated by ``results_run`` (None for Monte Carlo samples)."""
    sample_run = lake.run_info(results_run)["parameters"].get("sample_run_id")
    if sample_run and lake.has_run(sample_run):
        return lake.run_info(sample_run)["parameters"].get("lot")
    return None


def _num(v, scale: float = 1.0) -> str:
    return "—" if v is None or v != v else f"{scale * v:.1f}"


def _interfering_cell(item: dict) -> str:
    """'no', or the count of interfering angles with the grid it was counted on (issue 22.1)."""
    if not item["is_interfering"]:
        return "no"
    n = int(item["n_interfering_angles"] or 0)
    step = item.get("step_deg")
    if (item.get("maxima_method") or "grid") == "refined" or step is None:
        return f"{n} <small>of the refinement's screening grid</small>"
    from engine.analysis import input_angle_count

    total = input_angle_count(item["start_deg"], item["stop_deg"], step)
    return f"{n} of {total} <small>({step:g}° grid)</small>"


def verdict_section(lake: Lake, results_run: str, rel: dict, shown: int = 50) -> str:
    """HTML: the verdict line, then a table of failing and near-limit reducers with their causes."""
    items = explain(lake, results_run, causes=5)
    failing = [i for i in items if i["verdict"] == "FAIL"]
    n = rel["n_samples"]
    verdict = "FAIL" if failing else "PASS"
    limits = (f"limits: max KE {rel['ke_limit_arcsec']:g}″, max backlash {rel['backlash_limit_arcsec']:g}″"
              if rel["ke_limit_arcsec"] is not None and rel["backlash_limit_arcsec"] is not None else "no limits")
    head = (f'<p class="verdict {verdict.lower()}" id="verdict"><strong>{verdict}</strong>: '
            f"{len(failing)} of {plural(n, 'reducer')} fail ({html.escape(limits)}; a reducer fails if it "
            f"interferes or exceeds a limit)</p>") + capability_warning(rel)
    if not items:
        return head
    sampled = all(i["serial"] is None for i in items)  # Monte Carlo: no parts, no serials
    near_only = ""
    if sampled:  # list the failing samples; the near-limit ones are a count (no part to look at)
        near = len(items) - len(failing)
        items = failing
        if near:
            near_only = (f"<p>{plural(near, 'sample')} pass{'es' if near == 1 else ''} above "
                         f"{100 * NEAR_FRACTION:.0f} % of a limit (not listed: Monte Carlo samples have no parts; "
                         f"cyclo query failing -p run_id={html.escape(results_run)} lists them).</p>")
        if not items:
            return head + near_only
    rows = []
    for item in items[:shown]:
        why = "; ".join(html.escape(cause_text(c)) for c in item["causes"])
        if item["n_outside"] > len(item["causes"]):
            why += f"; and {item['n_outside'] - len(item['causes'])} more outside"
        if not why and item["largest"] is not None:
            why = "none outside its zone; nearest: " + html.escape(cause_text(item["largest"]))
        name = item["serial"] or f"sample {item['sample_index']}"
        rows.append(f"<tr><td>{item['verdict']}</td><td>{html.escape(name)}</td>"
                    f"<td>{html.escape(item['failure_modes'] or 'near a limit')}</td>"
                    f"<td>{_num(item['max_ke_arcsec'])}</td><td>{_num(item['max_backlash_arcsec'])}</td>"
                    f"<td>{_interfering_cell(item)}</td>"
                    f"<td>{_num(item['min_clearance_mm'], 1e3)}</td><td>{why}</td></tr>")
    more = f"<p>and {len(items) - shown} more (cyclo query failing -p run_id={html.escape(results_run)})</p>" \
        if len(items) > shown else ""
    if sampled:
        return (f"{head}<h2>Failing samples</h2>{near_only}<p>Causes: the sampled errors outside their tolerance "
                "zones (±TZ/2), largest relative to its zone first.</p>"
                "<table><tr><th>verdict</th><th>sample</th><th>fails on</th><th>max KE (″)</th>"
                "<th>max backlash (″)</th><th>interfering angles</th><th>min clearance (µm)</th>"
                f"<th>causes: errors outside their zones</th></tr>{''.join(rows)}</table>{more}")
    return (f"{head}<h2>Failing and near-limit reducers</h2><p>Near: passing, above "
            f"{100 * NEAR_FRACTION:.0f} % of a limit. Causes: the parts outside their tolerance zones "
            "(±TZ/2), largest deviation relative to its zone first.</p>"
            "<table><tr><th>verdict</th><th>reducer</th><th>fails on</th><th>max KE (″)</th>"
            "<th>max backlash (″)</th><th>interfering angles</th><th>min clearance (µm)</th>"
            f"<th>causes: parts outside their zones</th></tr>{''.join(rows)}</table>{more}")


def capability_warning(rel: dict, target: float = 1.33) -> str:
    """HTML warning when a mode's Cpk (else Ppk) is below ``target``: a PASS today is no capable process."""
    low = []
    for mode, name in (("ke", "max KE"), ("backlash", "max backlash")):
        for which in ("Ppk", "Cpk"):
            value = rel.get(f"{which.lower()}_{mode}")
            if value is not None and value == value and value < target:
                low.append(f"{which} of {name} {value:.2f}")
    if not low:
        return ""
    return (f'<p class="warning capability" id="capability-warning">Capability below {target:g}: '
            f"{html.escape(', '.join(low))}: the process is not capable against the upper limit even where "
            "none of these reducers fails.</p>")


def zones_rows(lake: Lake, sample_run: str, results_run: str | None = None) -> list[tuple[str, str]]:
    """Rows of the Run table: where the zones judging the parts come from, and the zones (± µm)."""
    from .diagnose import Nominal

    nom = Nominal.of_run(lake, sample_run, results_run)
    zones = ", ".join(f"{k} ±{v * 1e3 / 2:.2f} µm" for k, v in nom.zones_mm.items()
                      if k in ("A_Rrp", "A_Rp", "Re", "D_A", "Fp", "A_A"))
    return [("parts judged against the zones of", nom.zones_source), ("zones (±TZ/2)", zones),
            ("traced disk form zone (p-p)", f"{nom.form_zone_mm * 1e3:.1f} µm")]


def pareto_section(lake: Lake, results_run: str) -> str:
    """HTML: the Pareto of the features outside their zones over every reducer of the lot."""
    from .export import pareto

    frame = pareto(lake, results_run)
    if frame.height == 0:
        return "<h2>Pareto of out-of-zone features</h2><p>No part feature lies outside its zone.</p>"
    rows = "".join(f"<tr><td>{html.escape(r['feature'])}</td><td>{r['n_outside']}</td><td>{r['n_reducers']}</td>"
                   f"<td>{r['n_in_failing']}</td><td>{r['share_pct']:.0f} %</td><td>{r['cumulative_pct']:.0f} %</td>"
                   f"<td>{r['worst_ratio']:.2f}</td></tr>" for r in frame.iter_rows(named=True))
    return ("<h2 id=\"pareto\">Pareto of out-of-zone features</h2><p>Every reducer of the lot: features outside "
            "their zones by type, most frequent first (CSV: <code>cyclo export RUN --pareto F.csv</code>).</p>"
            "<table><tr><th>feature</th><th>outside</th><th>reducers</th><th>in failing reducers</th>"
            f"<th>share</th><th>cumulative</th><th>worst |deviation| / zone</th></tr>{rows}</table>")


def interfering_note(lake: Lake, results_run: str, limit: int = 20) -> str:
    """HTML naming the interfering reducers (no max KE / backlash where they interfere at every angle)."""
    con = lake.connect()
    rows = con.execute("SELECT coalesce(serial, 'sample ' || sample_index), max_ke_arcsec IS NULL FROM results "
                       "WHERE run_id = $r AND is_interfering ORDER BY sample_index", {"r": results_run}).fetchall()
    if not rows:
        return ""
    names = ", ".join(html.escape(r[0]) + (" (every angle)" if r[1] else "") for r in rows[:limit])
    more = f" and {len(rows) - limit} more" if len(rows) > limit else ""
    counts = "counts as a failure" if len(rows) == 1 else "count as failures"
    return (f"<p>{plural(len(rows), 'interfering reducer')} {counts}: {names}{more}. The histograms "
            "show the maxima over the non-interfering angles; a reducer interfering at every angle has none "
            "and is not in them.</p>")


def control_chart_section(lake: Lake, results_run: str, rel: dict, out_dir) -> tuple[str, str | None]:
    """HTML with the embedded I-MR chart of max KE and max backlash (and the PNG path), or ('', None)."""
    import base64
    import os
    from pathlib import Path

    from .control_chart import chart_data, plot_imr, signals_html

    labels, ke, bl, timed = chart_data(lake, results_run)
    if len(labels) < 2:
        return "", None
    path = Path(out_dir) / "imr_chart.png"
    tmp = path.with_name(f".imr_chart.{os.getpid()}.tmp.png")
    series = {"max KE": ke, "max backlash": bl}
    plot_imr(labels, series, tmp, timed, {"max KE": rel["ke_limit_arcsec"], "max backlash": rel["backlash_limit_arcsec"]})
    os.replace(tmp, path)
    data = base64.b64encode(path.read_bytes()).decode()
    return ("<h2>Control charts (I-MR)</h2><p>Individuals and moving range of each reducer's maxima "
            + ("in order of measurement" if timed else "in sample order") + "; limits x̄ ± 2.66·MR̄ and "
            "3.267·MR̄, σ̂ = MR̄/1.128 (reducers interfering at every angle have no maxima and are left out). "
            "Ringed points fire one of the eight tests for special causes of ISO 7870-2 (run rules); "
            "both maxima have an upper specification limit only (the red line, distinct from the grey "
            "control limits), so a signal below the centre line is a favourable shift, not a failure.</p>"
            + signals_html(labels, series) +
            f'<figure><img alt="I-MR chart" src="data:image/png;base64,{data}"><figcaption>I-MR chart</figcaption>'
            "</figure>"), str(path)
