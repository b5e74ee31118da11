"""Report page of an optimize run's recommendation: the zones in drawing form and every verification.

``cyclo report OPTIMIZE_RUN`` and the nightly write ``<out>/<run>/report.html``, listed by
``index.html`` under Optimisation. The page states each zone as ± µm around nominal and as the
drawing's callout (``pipelines.jobs.reliability.drawing``: IT grades only for sizes, ISO 1101 position
and profile zones), the acceptance-sampling plan with its operating characteristic, and every
fresh verification of the run (the optimisation's own attempts and each ``cyclo verify``) with the
count pooled over them (information, not a verdict). The verdict line is the latest verification's.
"""
from __future__ import annotations

import html
import os
from pathlib import Path

from ..support.html_page import render_page
from ..lake import Lake


def _fmt(v, spec: str = ".6g") -> str:
    if v is None or (isinstance(v, float) and v != v):
        return "—"
    return html.escape(format(v, spec) if isinstance(v, float) else str(v))


#: ISO 1101's position symbol (U+2316 ⌖), drawn: the system fonts of many browsers lack the character
POSITION_SVG = ('<svg class="sym" viewBox="0 0 16 16" width="0.9em" height="0.9em" role="img" aria-label="position">'
                '<title>position (ISO 1101)</title><circle cx="8" cy="8" r="4.6" fill="none" stroke="currentColor" '
                'stroke-width="1.4"/><path d="M8 0.8v14.4M0.8 8h14.4" stroke="currentColor" stroke-width="1.4"/></svg>')


def _callout(text: str) -> "Markup":
    """A drawing callout as page HTML: escaped, the position sign drawn."""
    return Markup(html.escape(text).replace("\u2316", POSITION_SVG))


def _rows(header: list[str], rows: list[list]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c if isinstance(c, Markup) else _fmt(c)}</td>" for c in r) + "</tr>"
                   for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


class Markup(str):
    """Trusted HTML of a table cell."""


def recommendation_page(lake: Lake, run_id: str) -> str:
    from ..jobs.optimize.runner import load_run
    from ..jobs.optimize.verify import pooled, recorded_verifications
    from ..jobs.reliability.drawing import drawing_callouts

    config, _, result = load_run(lake, run_id)
    info = lake.run_info(run_id)
    history = recorded_verifications(lake, run_id)
    sections = []
    if result.get("objective_mm") is None:
        sections.append('<p class="verdict fail" id="verdict"><strong>FAIL</strong>: no feasible point was found; '
                        "there is no recommendation.</p>")
    else:
        zones = config.reducer.zones_of(result)
        latest = history[-1] if history else None
        verdict = None if latest is None else latest["verdict"]
        if verdict is None:
            sections.append('<p id="verdict">Not verified ([optimize] verify = false): run <code>cyclo verify '
                            f"{html.escape(run_id)}</code>.</p>")
        else:
            what = (f"the latest of {len(history)} fresh verifications ({latest['recorded_by']}, attempt "
                    f"{latest['attempt']}): KE {latest['ke_failures']}, backlash {latest['backlash_failures']} "
                    f"failures of {latest['samples']:,} against c = {latest['acceptance_number']} of n = "
                    f"{latest['plan_samples']:,}")
            sections.append(f'<p class="verdict {verdict.lower()}" id="verdict"><strong>{verdict}</strong>: '
                            f"{html.escape(what)}</p>")
        callouts = drawing_callouts(zones, config.design, config.registry, config.assembly)
        rows = [[c.zone, c.feature, c.tz, c.unit,
                 "—" if c.plus_minus_um is None else f"±{c.plus_minus_um:.3g} µm",
                 _callout(c.callout), c.standard, "—" if c.kind != "size" else (f"IT{c.it_grade}" if c.it_grade else "< IT1")]
                for c in callouts]
        warn = "".join(f'<p class="warning">warning: {_callout(c.warning)}</p>' for c in callouts if c.warning)
        sections.append(
            f"<h2>Recommendation (f = Σ w·TZ = {result['objective_mm']:.4f} mm)</h2>"
            "<p>Each zone TZ holds its error within ±TZ/2 (3σ) around nominal; sizes carry their ISO 286-1 grade "
            "(the diameter tolerance 2·TZ), positions and profiles the ISO 1101 callout.</p>"
            + _rows(["zone", "feature", "TZ", "unit", "± around nominal", "drawing callout", "standard",
                     "IT grade"], rows) + warn
            + f"<p>modification dRp {result['dRp_mm']:.4f} mm, dRrp {result['dRrp_mm']:.4f} mm</p>")
    try:
        plan = config.verification_plan()
    except ValueError:
        plan = None
    if plan is not None:
        sections.append(
            "<h2>Verification plan (single sampling by attributes, per failure mode)</h2>"
            + _rows(["n", "c", "AQL", "P(accept) at AQL", "producer's risk α", "LTPD (Pc)", "P(accept) at LTPD",
                     "consumer's risk β per attempt", "declared attempts"],
                    [[plan.n, plan.c, plan.aql, plan.p_accept(plan.aql), plan.producer_risk, plan.ltpd,
                      plan.p_accept(plan.ltpd), plan.consumer_risk, config.verify_max_attempts]]))
    if history:
        def failures(k, low, high):
            return Markup(f"{_fmt(k)}<br><small>{_fmt(low, '.2e')}–{_fmt(high, '.2e')}</small>")

        rows = [[Markup(f"{_fmt(h['recorded_by'])}<br><small>attempt {_fmt(h['attempt'])}</small>"),
                 Markup(f'<span class="id">{_fmt(h["run_id"])}</span>'), h["objective_mm"],
                 f"{h['plan_samples']:,} / {h['acceptance_number']}",
                 f"{h['samples']:,}" + (" (curtailed)" if h["is_curtailed"] else ""),
                 failures(h["ke_failures"], h["ke_failure_lower"], h["ke_failure_upper"]),
                 failures(h["backlash_failures"], h["backlash_failure_lower"], h["backlash_failure_upper"]),
                 h["verdict"]] for h in history]
        p = pooled(history)
        sections.append(
            f"<h2>Every verification of this run ({len(history)})</h2>"
            + "<p>Failures with their two-sided 95 % Clopper–Pearson interval of the failure rate; n / c: the "
              "plan's sample size and acceptance number; judged: reducers judged before the verdict was "
              "certain (curtailed: stopped once a mode exceeded c).</p>"
            + _rows(["recorded by", "run", "f (mm)", "plan n / c", "judged", "KE failures",
                     "backlash failures", "verdict"], rows)
            + f"<p>Pooled over the {p['verifications']} fresh streams (information, not a verdict): KE "
              f"{p['ke_failures']}, backlash {p['backlash_failures']} failures of {p['samples']:,}; "
              f"{p['passes']} of {p['verifications']} passed.</p>")
    lead = ("The tolerance zones an optimize run recommends, as a drawing states them, and every fresh "
            "verification of them: a verification accepts a mode when at most c of n fresh reducers fail it.")
    return render_page(f"cyclo optimisation recommendation, {run_id}", f"Recommendation of {run_id}", sections,
                       lead=lead, parameters=info["parameters"], parameters_title="Parameters of the optimisation")


def build_recommendation_report(lake: Lake, run_id: str, out_dir: str | Path) -> dict:
    """Write ``out_dir/<run_id>/report.html`` (and refresh ``out_dir/index.html``)."""
    from .report_index import write_index

    out = Path(out_dir) / run_id
    out.mkdir(parents=True, exist_ok=True)
    page = recommendation_page(lake, run_id).encode("utf-8")
    path = out / "report.html"
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(page)
    os.replace(tmp, path)
    return {"run_id": run_id, "html": str(path), "index": str(write_index(out_dir)), "figures": {}}
