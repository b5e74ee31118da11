"""Reliability report of one results run: histograms (PNG) and one self-contained HTML page.

The figures follow thesis Fig. 4-3 / 4-4 (distribution of max KE / max backlash of the
verification samples, the title giving how many meet the target); the tables are the
``reliability`` and ``verification`` queries (thesis Table 4-10) and the run's design row.
Files are written under temporary names and renamed into place, so a crash leaves no partial page.
"""
from __future__ import annotations

import base64
import html
import math
import os
from pathlib import Path

import polars as pl

from ..support.html_page import render_page
from ..lake import Lake, LakeError
from ..lake.queries import run_query

FIGURES = {"max_ke_arcsec": ("max kinematic error", "max_ke_hist.png", "ke_limit_arcsec", "n_ke_failures"),
           "max_backlash_arcsec": ("max backlash", "max_backlash_hist.png", "backlash_limit_arcsec",
                                   "n_backlash_failures")}


#: a figure's caption in words (its column name otherwise)
_FIGURE_CAPTIONS = {"max_ke_arcsec": "Histogram of max kinematic error (arcsec), limit dashed",
                    "max_backlash_arcsec": "Histogram of max backlash (arcsec), limit dashed"}


def resolve_results_run(lake: Lake, run_id: str) -> str:
    """``run_id`` if it holds results, else the newest evaluate run of the samples ``run_id``."""
    if not lake.has_run(run_id):
        raise LakeError(f"RUN {run_id!r}: no committed run of that id in the lake at {lake.root}")
    if lake.count("results", run_id):
        return run_id
    con = lake.connect()
    rows = con.execute("SELECT run_id FROM results WHERE sample_run_id = $r GROUP BY run_id "
                       "ORDER BY run_id DESC", {"r": run_id}).fetchall()
    if not rows:
        raise LakeError(f"RUN {run_id!r} has no results; {_advice(lake, run_id)}")
    runs = lake.runs().filter(pl.col("run_id").is_in([r[0] for r in rows])).sort("committed_at_utc")
    return runs["run_id"][-1]


def _advice(lake: Lake, run_id: str) -> str:
    """What to do with a run that has no results, by its kind."""
    kind = lake.run_info(run_id)["kind"]
    if kind in ("sample", "ingest"):
        return f"run `cyclo evaluate {run_id}` first"
    if kind == "verify":
        verified = lake.read("optimize_verifications", run_id)["optimize_run_id"][0]
        return (f"it is a verify run of {verified}: its verdict is in `cyclo query optimize_summary -p "
                f"run_id={verified}` and on the recommendation's page `cyclo report {verified}`, or verify again "
                f"with `cyclo verify {verified}`")
    if kind == "optimize":
        return (f"it is an optimize run: its recommendation and verdict are in `cyclo query optimize_summary -p "
                f"run_id={run_id}`, its convergence in `cyclo query optimize_history -p run_id={run_id}`")
    from .diagnose import with_article

    return f"it is {with_article(kind)} run; `cyclo query runs` lists the runs, `cyclo report` takes sample, ingest or evaluate runs"


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if isinstance(v, float):
        return f"{v:.6g}"
    return html.escape(str(v))


def _capability(rel: dict, mode: str) -> str:
    """'1.52 / —' or '0.97 / — (below 1.33)': Ppk and Cpk of one mode."""
    text = f"{_fmt(rel[f'ppk_{mode}'])} / {_fmt(rel[f'cpk_{mode}'])}"
    return text + (" (below 1.33)" if rel[f"is_{mode}_capable"] is False else "")


def _table(rows: list[tuple[str, object]]) -> str:
    body = "".join(f"<tr><th>{html.escape(k)}</th><td>{_fmt(v)}</td></tr>" for k, v in rows)
    return f"<table>{body}</table>"


def build_report(lake: Lake, run_id: str, out_dir: str | Path, bins: int = 30, progress: bool = False) -> dict:
    """Write ``max_ke_hist.png``, ``max_backlash_hist.png`` and ``report.html`` into ``out_dir/<run>``.

    ``progress``: a line on stderr per step (:class:`pipelines.support.progress.Steps`)."""
    from .plots import plot_distribution
    from ..support.progress import Steps

    step = Steps(progress, f"report {run_id}")  # the first step once the run is known: a bad id is one error line

    if lake.has_run(run_id) and lake.run_info(run_id)["kind"] == "optimize":  # the recommendation's page
        from .report_recommendation import build_recommendation_report

        return build_recommendation_report(lake, run_id, out_dir)
    results_run = resolve_results_run(lake, run_id)
    step("reading the run")
    if lake.run_info(results_run)["kind"] == "sensitivity":  # sweep points are no lot: no rates, no histograms
        return _sensitivity_report(lake, results_run, Path(out_dir) / results_run)
    con = lake.connect()
    rel = run_query(lake, "reliability", {"run_id": results_run}, con=con).row(0, named=True)
    ver = run_query(lake, "verification", {"run_id": results_run}, con=con).row(0, named=True)
    n_rows = lake.count("results", results_run)  # a small lot gets wide enough bars: at most max(10, n) bins
    dist = run_query(lake, "distribution", {"run_id": results_run, "bins": min(bins, max(10, n_rows))}, con=con)
    info = lake.run_info(results_run)
    design = lake.read("designs", results_run)
    out = Path(out_dir) / results_run
    out.mkdir(parents=True, exist_ok=True)
    n = rel["n_samples"]
    figures = {}
    step("histograms")
    for metric, (quantity, filename, limit_key, fail_key) in FIGURES.items():
        d = dist.filter(pl.col("metric") == metric)
        tmp = out / f".{filename}.{os.getpid()}.tmp.png"
        failures = rel[fail_key]
        k_int = rel["n_interfering"]
        note = "" if not k_int else ("1 interfering sample counts as a failure" if k_int == 1
                                     else f"{k_int} interfering samples count as failures")
        plot_distribution(d["bin_low_arcsec"], d["bin_high_arcsec"], d["n_samples"], tmp, quantity=quantity,
                          limit_arcsec=rel[limit_key], n_within=None if failures is None else n - failures,
                          n_total=n, note=note)
        os.replace(tmp, out / filename)
        figures[metric] = out / filename
    from .sensitivity_plots import sensitivity_report_section

    # sweep slopes and figures for a sensitivity run, the Pareto of error shares where one was computed
    extra_html, extra_pngs = sensitivity_report_section(lake, run_id, out_dir=out, embed=True)
    sample_run = rel["sample_run_id"]
    if lake.has_run(sample_run) and lake.run_info(sample_run)["kind"] == "ingest":  # a measured lot
        from .report_verdict import control_chart_section

        step("control charts")
        chart_html, chart_png = control_chart_section(lake, results_run, rel, out)
        extra_html = chart_html + extra_html
        extra_pngs = [*extra_pngs, *([chart_png] if chart_png else [])]
    from ..jobs.form_deviation import form_deviation_section

    form_html, form_png = form_deviation_section(lake, results_run, out)  # only runs with measured profiles
    extra_html, extra_pngs = extra_html + form_html, [*extra_pngs, *([form_png] if form_png else [])]
    from .loaded_output import loaded_report_section

    extra_html = loaded_report_section(lake, results_run, con=con) + extra_html  # with [loaded] only
    step("verdict, causes and page")
    page = _page(lake, results_run, info, rel, ver, design, figures, extra_html, grid=_grid_text(con, results_run))
    _atomic_write(out / "report.html", page.encode("utf-8"))
    from .report_index import write_index

    return {"run_id": results_run, "html": str(out / "report.html"), "index": str(write_index(out_dir)),
            "figures": {**{k: str(v) for k, v in figures.items()}, **{Path(p).stem: str(p) for p in extra_pngs}}}


#: the Design table's words: designs column -> (words, symbol) (units from the column's name: mm, arcsec)
_DESIGN_WORDS = {"nc": ("disk teeth", "nc"), "np": ("ring pins", "np"), "Rp_mm": ("pin-circle radius", "Rp"),
                 "Rrp_mm": ("pin radius", "Rrp"), "e_mm": ("crank eccentricity", "e"),
                 "dRp_mm": ("pin-circle profile modification", "dRp"),
                 "dRrp_mm": ("equidistant profile modification", "dRrp"),
                 "ke_limit_arcsec": ("KE limit", ""), "backlash_limit_arcsec": ("backlash limit", "")}


def design_rows(row: dict) -> list[tuple[str, object]]:
    """The Design table in words and units (the designs table's columns; its sampled zones as the lot
    page states zones: ±TZ/2 in µm); a zone not recorded (a lot's) is left out."""
    from engine.errors import ERRORS

    from ..lake.schema import COLUMNS, TZ_COLUMNS, TOLERANCE_NAMES

    zones = dict(zip(TZ_COLUMNS, TOLERANCE_NAMES))
    out: list[tuple[str, object]] = []
    for key, value in row.items():
        if key == "run_id":
            continue
        if key in zones:
            if value is not None:
                name = zones[key]
                out.append((f"{ERRORS[name].label} {name}: zone ±TZ/2", f"±{value * 1e3 / 2:.2f} µm"))
            continue
        unit = COLUMNS[key].unit if key in COLUMNS else ""
        words, symbol = _DESIGN_WORDS.get(key, (COLUMNS[key].doc.split(" (")[0] if key in COLUMNS else key, ""))
        out.append((" ".join(w for w in (words, symbol) if w) + (f" ({unit})" if unit else ""), value))
    return out


def _assembly_rows(lake: Lake, sample_run: str) -> list[tuple[str, object]]:
    """The Design table's rows of an assembly (docs/assemblies.md): its disks and output mechanism, as
    recorded with the samples ([assembly]); none for one disk with the ideal output."""
    if not lake.has_run(sample_run):
        return []
    recorded = (lake.run_info(sample_run)["parameters"].get("config") or {}).get("assembly")
    if not recorded:
        return []
    from ..settings.config import load_config

    a = load_config(None, {}, [], base={"assembly": recorded}).assembly
    rows: list[tuple[str, object]] = [("assembly: disks", a.disks)]
    o = a.output()
    if o is None:
        rows.append(("output", "ideal (no output pins)"))
    else:
        rows += [("output pins nw", o.nw), ("output pin circle radius Rw (mm)", o.Rw),
                 ("output pin radius rw (mm)", o.rw), ("disk hole radius rh (mm)", o.rh)]
    return rows


def _grid_text(con, results_run: str) -> str:
    """Input grid of the results as recorded row by row (sensitivity sweeps may differ per sweep)."""
    grids = con.execute("SELECT DISTINCT start_deg, stop_deg, step_deg FROM results WHERE run_id = $r "
                        "ORDER BY ALL", {"r": results_run}).fetchall()
    return "; ".join(f"{a:g} .. {b:g} step {c:g}" for a, b, c in grids) or "—"


def _sensitivity_report(lake: Lake, run_id: str, out: Path) -> dict:
    """``report.html`` of a sensitivity run: the slopes table and one embedded figure per sweep."""
    from .sensitivity_plots import sensitivity_report_section

    out.mkdir(parents=True, exist_ok=True)
    info = lake.run_info(run_id)
    section, pngs = sensitivity_report_section(lake, run_id, out_dir=out, embed=True)
    run_rows = [("sensitivity run", run_id), ("sweep points", lake.count("results", run_id)),
                ("input grid (deg)", _grid_text(lake.connect(), run_id)),
                ("created (UTC)", info["created_at_utc"]), ("code version", info["code_version"])]
    page = render_page(f"cyclo sensitivity report {run_id}", f"Sensitivity run {run_id}",
                       [f"<h2>Run</h2>{_table(run_rows)}", section], parameters=info["parameters"])
    _atomic_write(out / "report.html", page.encode("utf-8"))
    from .report_index import write_index

    return {"run_id": run_id, "html": str(out / "report.html"), "index": str(write_index(out.parent)),
            "figures": {Path(p).stem: str(p) for p in pngs}}


def _page(lake: Lake, run_id: str, info: dict, rel: dict, ver: dict, design: pl.DataFrame, figures: dict,
          extra_html: str = "", grid: str | None = None) -> str:
    def interval(prefix):
        if rel[f"{prefix}_failure_rate"] is None:
            return None
        return (f"{100 * rel[f'{prefix}_failure_rate']:.4g} % "
                f"[{100 * rel[f'{prefix}_failure_rate_lower']:.3g} %, {100 * rel[f'{prefix}_failure_rate_upper']:.3g} %]")

    reliability = _table([
        ("samples", rel["n_samples"]),
        ("KE limit (arcsec)", rel["ke_limit_arcsec"]),
        ("backlash limit (arcsec)", rel["backlash_limit_arcsec"]),
        ("KE failures", rel["n_ke_failures"]),
        ("backlash failures", rel["n_backlash_failures"]),
        ("interfering samples", rel["n_interfering"]),
        ("KE failure rate [95 % Clopper–Pearson]", interval("ke")),
        ("backlash failure rate [95 % Clopper–Pearson]", interval("backlash")),
        ("KE failures (ppm)", rel["ke_failure_ppm"]),
        ("backlash failures (ppm)", rel["backlash_failure_ppm"]),
        ("KE reliability (%)", ver["ke_reliability_pct"]),
        ("backlash reliability (%)", ver["backlash_reliability_pct"]),
        ("mean / sd of max KE (arcsec)", f"{_fmt(rel['mean_max_ke_arcsec'])} / {_fmt(rel['std_max_ke_arcsec'])}"),
        ("mean / sd of max backlash (arcsec)",
         f"{_fmt(rel['mean_max_backlash_arcsec'])} / {_fmt(rel['std_max_backlash_arcsec'])}"),
        ("largest max KE / max backlash (arcsec)",
         f"{_fmt(ver['max_max_ke_arcsec'])} / {_fmt(ver['max_max_backlash_arcsec'])}"),
        ("Ppk / Cpk of max KE (upper limit)", _capability(rel, "ke")),
        ("Ppk / Cpk of max backlash (upper limit)", _capability(rel, "backlash")),
    ])
    params = info["parameters"]
    seed = lake.run_info(rel["sample_run_id"])["seed"] if lake.has_run(rel["sample_run_id"]) else None
    run_rows = [("results run", run_id), ("samples run", rel["sample_run_id"]), ("seed of the samples", seed),
                ("solver", rel["solver"]),
                ("input grid (deg)", grid or f"{params.get('start_deg')} .. {params.get('stop_deg')} step {params.get('step_deg')}"),
                ("created (UTC)", info["created_at_utc"]), ("code version", info["code_version"])]
    # a lot has no sampled zones (tz_* null): the zones that judged its parts are in the Run table
    rows = design_rows(design.row(0, named=True)) if design.height else []
    rows += _assembly_rows(lake, rel["sample_run_id"])
    design_html = _table(rows) if rows else "<p>—</p>"
    imgs = "".join(
        f'<figure><img alt="{html.escape(_FIGURE_CAPTIONS.get(m, m))} histogram" src="data:image/png;base64,'
        f'{base64.b64encode(Path(p).read_bytes()).decode()}"><figcaption>{html.escape(_FIGURE_CAPTIONS.get(m, m))}'
        f'</figcaption></figure>'
        for m, p in figures.items())
    lead = ("A sample fails on KE if it interferes or its max KE exceeds the limit, likewise on backlash "
            "(thesis §4.4.3). Rates carry exact 95 % Clopper–Pearson intervals. Max KE and max backlash have an upper "
            "limit only: Ppk = (limit − mean) / (3 σ overall), Cpk the same with σ within weeks of measurement "
            "(— without two such subgroups), over the non-interfering samples; below 1.33 is flagged.")
    from .report_verdict import interfering_note, lot_of, pareto_section, verdict_section, zones_rows

    lot = lot_of(lake, run_id)
    if lot is not None:
        run_rows.insert(0, ("lot", lot))
        run_rows += zones_rows(lake, rel["sample_run_id"], run_id)
        extra_html = pareto_section(lake, run_id) + extra_html
    sections = [verdict_section(lake, run_id, rel),
                f'<div class="grid"><div><h2>Reliability</h2>{reliability}</div>'
                f"<div><h2>Run</h2>{_table(run_rows)}<h2>Design</h2>{design_html}</div></div>",
                f"<h2>Distributions (thesis Fig. 4-3 / 4-4)</h2>{imgs}{interfering_note(lake, run_id)}", extra_html]
    what = f"lot {lot} ({run_id} of ingest {rel['sample_run_id']})" if lot else run_id  # one page per lot, never two alike
    return render_page(f"cyclo reliability report, {what}", f"Reliability of {what}", sections, lead=lead,
                       parameters=params, parameters_title="Parameters of the evaluation")
