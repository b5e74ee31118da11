"""End-of-line test results per reducer serial, and cyclo's prediction of the same serials.

CSV layout (docs/measured-profiles.md): ``reducer_serial, max_ke_<ang>, max_backlash_<ang>,
test_rig, tested_at`` — the rig's transmission error peak-to-peak (max KE) and lost motion or
backlash, any angle unit in the column name (arcsec, arcmin, deg, rad). Stored as an ``eol`` run's
``eol_tests`` table; ``queries/predicted_vs_measured.sql`` joins them with results by serial.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from .ingest.csv_reader import _cells, _lines, _rows, _serial
from .ingest.problems import IngestError, Loc, Problems
from .ingest.source import number_problem, parse_number, parse_timestamp, utf16_problem
from .ingest.units import check_unit, normalise_unit, to_canonical

QUANTITIES = ("max_ke", "max_backlash")
#: largest value of a measured transmission error p-p or lost motion: one turn, arcsec
MAX_MEASURED_ARCSEC = 360.0 * 3600.0
TEXT = ("test_rig", "tested_at")
SCHEMA = {"serial": pl.String, "measured_max_ke_arcsec": pl.Float64, "measured_max_backlash_arcsec": pl.Float64,
          "test_rig": pl.String, "tested_at_utc": pl.Datetime("us", "UTC")}


def read_eol_csv(paths) -> pl.DataFrame:
    """Rows of end-of-line test files; :class:`IngestError` lists every problem (file, line, field)."""
    problems = Problems()
    rows = {k: [] for k in SCHEMA}
    seen = {}
    from engine.userfiles import UserFileError, read_user_bytes

    for p in paths:
        path = str(p)
        try:
            data = read_user_bytes(p, "end-of-line CSV file")
        except UserFileError as exc:
            problems.add(Loc(path), exc.message)
            continue
        encoding = utf16_problem(data)
        if encoding:
            problems.add(Loc(path), encoding)
            continue
        lines = _lines(path, data, problems)
        first = next(lines, None)
        if first is None:
            problems.add(Loc(path), "empty: no header line")
            continue
        header_line, text = first
        written = _cells(path, header_line, text, problems) or []
        cols = [c.lower() for c in written]
        units, ok = {}, True
        for j, c in enumerate(cols):
            if c in ("reducer_serial", *TEXT):
                continue
            q = next((q for q in QUANTITIES if c.startswith(q + "_") or c == q), None)
            unit = normalise_unit(c[len(q) + 1:]) if q and len(c) > len(q) else ""
            msg = None if q is None else (check_unit(unit, "angle") if unit else f"column {written[j]!r} states no unit: name it {q}_arcsec")
            if q is None:
                msg = f"unknown column {written[j]!r} (an end-of-line file has: reducer_serial, max_ke_<unit>, max_backlash_<unit>, test_rig, tested_at)"
            if msg:
                problems.add(Loc(path, header_line, written[j]), msg)
                ok = False
            else:
                units[q] = (j, unit)
        missing = [c for c in ("reducer_serial", *TEXT) if c not in cols] + [f"{q}_<unit>" for q in QUANTITIES if q not in units]
        if missing:
            problems.add(Loc(path, header_line), "missing column" + ("s " if len(missing) > 1 else " ") + ", ".join(missing))
            ok = False
        if not ok:
            continue
        pos = {c: j for j, c in enumerate(cols)}
        before = len(rows["serial"]) + len(problems)
        for number, cells in _rows(path, lines, header_line, cols, problems):
            serial = _serial(path, number, cells, written, pos["reducer_serial"], problems)
            if serial is None:
                continue
            if serial in seen:
                problems.add(Loc(path, number, written[pos["reducer_serial"]]), f"reducer {serial} tested twice (also {seen[serial]})")
                continue
            seen[serial] = Loc(path, number)
            values = {}
            for q, (j, unit) in units.items():
                v = parse_number(cells[j])
                if v is None:
                    problems.add(Loc(path, number, written[j]), number_problem(cells[j]))
                    continue
                arcsec = to_canonical(v, unit, "angle") * 3600.0
                if not 0.0 <= arcsec <= MAX_MEASURED_ARCSEC:
                    problems.add(Loc(path, number, written[j]),
                                 f"{cells[j][:24]} {unit}: a {'peak-to-peak' if q == 'max_ke' else 'lost-motion'} "
                                 f"value is >= 0 and at most one turn (360°)"
                                 + (": a negative transmission error p-p is no measurement" if arcsec < 0 else ""))
                else:
                    values[q] = arcsec
            when = parse_timestamp(cells[pos["tested_at"]])
            if when is None:
                problems.add(Loc(path, number, written[pos["tested_at"]]),
                             f"must be a date and time (ISO 8601), got {cells[pos['tested_at']]!r}")
            if len(values) < 2 or when is None:
                continue
            rows["serial"].append(serial)
            rows["measured_max_ke_arcsec"].append(values["max_ke"])
            rows["measured_max_backlash_arcsec"].append(values["max_backlash"])
            rows["test_rig"].append(cells[pos["test_rig"]])
            rows["tested_at_utc"].append(when)
        if len(rows["serial"]) + len(problems) == before:
            problems.add(Loc(path, header_line), "a header and no test results: nothing to store")
    if problems:
        raise IngestError(list(problems))
    return pl.DataFrame(rows, schema=SCHEMA).sort("serial")


def eol_content_sha256(frame: pl.DataFrame) -> str:
    """Identity of end-of-line results: serials, values to 1e-6″, rigs and times, sorted (not file names)."""
    import hashlib

    f = frame.with_columns((pl.col("measured_max_ke_arcsec", "measured_max_backlash_arcsec") * 1e6).round(0)
                           .cast(pl.Int64)).sort("serial")
    return hashlib.sha256(f.write_csv(include_header=False).encode()).hexdigest()


class AlreadyStored(ValueError):
    """These end-of-line results are in the lake already (``run_id``: their ``eol`` run)."""

    def __init__(self, run_id: str):
        super().__init__(f"already stored as run {run_id}")
        self.run_id = run_id


def write_eol(lake, frame: pl.DataFrame, files: list[str]) -> str:
    """Commit the end-of-line results as an ``eol`` run; returns its run id. The same results stored
    before (same content, whatever the files are called) raise :class:`AlreadyStored`: no second run."""
    from ..lake.store import RunConflict
    from ..lake.find import runs_with

    digest = eol_content_sha256(frame)

    def guard(the_lake) -> None:
        earlier = runs_with(the_lake, "eol", content_sha256=digest)
        if earlier:
            raise RunConflict(f"already stored as run {earlier[0]}", earlier[0])

    try:
        with lake.run("eol", {"files": sorted(files), "reducers": frame.height, "content_sha256": digest},
                      seed=None, guard=guard) as run:
            run.write("eol_tests", frame)
    except RunConflict as exc:
        if exc.existing is None or not str(exc).startswith("already stored"):
            raise
        raise AlreadyStored(exc.existing) from None
    return run.run_id


def comparison_stats(frame: pl.DataFrame) -> dict:
    """Bias (mean measured − predicted) and spread (its sample standard deviation), arcsec, per metric."""
    out = {"n": frame.height}
    for m in ("max_ke", "max_backlash"):
        d = (frame[f"measured_{m}_arcsec"] - frame[f"predicted_{m}_arcsec"]).drop_nulls().to_numpy()
        out[f"{m}_bias_arcsec"] = float(d.mean()) if d.size else None
        out[f"{m}_spread_arcsec"] = float(d.std(ddof=1)) if d.size > 1 else None
    return out


def comparison_page(frame: pl.DataFrame, path, title: str = "Predicted vs measured") -> Path:
    """HTML page: per metric a scatter of measured against predicted with the 1:1 line and the limit,
    bias and spread in a table, the runs the predictions and tests come from, and one row per reducer
    under readable headings (it fits a 1280 px window)."""
    import base64
    import io
    from html import escape

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..support.html_page import render_page

    stats = comparison_stats(frame)
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.6))
    for ax, m, label in zip(axes, ("max_ke", "max_backlash"), ("max KE (transmission error p-p)", "max backlash (lost motion)")):
        x, y = frame[f"predicted_{m}_arcsec"].to_numpy(), frame[f"measured_{m}_arcsec"].to_numpy()
        ok = np.isfinite(x) & np.isfinite(y)
        ax.scatter(x[ok], y[ok], s=14, label="reducer")
        if ok.any():
            lo, hi = min(x[ok].min(), y[ok].min()), max(x[ok].max(), y[ok].max())
            ax.plot([lo, hi], [lo, hi], "k--", lw=1, label="1:1")
        limit = _limit(frame, "ke" if m == "max_ke" else "backlash")
        if limit is not None:  # the specification: a reducer right of it is predicted to fail, above it measured to
            ax.axvline(limit, color="tab:red", lw=1.2, label=f"limit {limit:g}″")
            ax.axhline(limit, color="tab:red", lw=1.2)
        bias, spread = stats[f"{m}_bias_arcsec"], stats[f"{m}_spread_arcsec"]
        ax.set_title(f"{label}\nbias {bias:+.2f}″, spread {spread:.2f}″ (n = {int(ok.sum())})" if spread is not None
                     else label, fontsize=9)
        ax.set_xlabel("predicted by cyclo, arcsec")
        ax.set_ylabel("measured on the rig, arcsec")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    png = base64.b64encode(buf.getvalue()).decode()

    def num(v, spec=".2f"):
        return "—" if v is None else format(v, spec)

    stats_rows = [("reducers compared", str(stats["n"])),
                  ("max KE: bias (mean measured − predicted)", f"{num(stats['max_ke_bias_arcsec'], '+.2f')}″"),
                  ("max KE: spread (standard deviation)", f"{num(stats['max_ke_spread_arcsec'])}″"),
                  ("max backlash: bias", f"{num(stats['max_backlash_bias_arcsec'], '+.2f')}″"),
                  ("max backlash: spread", f"{num(stats['max_backlash_spread_arcsec'])}″")]
    runs = [("predictions: results run", ", ".join(sorted(set(frame["results_run_id"].drop_nulls())))),
            ("end-of-line tests: eol run", ", ".join(sorted(set(frame["eol_run_id"].drop_nulls())))),
            ("profile model of the predictions", ", ".join(sorted(set(frame["profile_model"].drop_nulls())))),
            ("solver", ", ".join(sorted(set(frame["solver"].drop_nulls()))))]
    if "ke_limit_arcsec" in frame.columns:
        runs.append(("limits (of the predictions)", f"KE {num(_limit(frame, 'ke'), 'g')}″, backlash "
                                                     f"{num(_limit(frame, 'backlash'), 'g')}″"))
    kv = "".join(f"<tr><th>{escape(k)}</th><td>{escape(v)}</td></tr>" for k, v in stats_rows + runs)
    sections = [f'<img alt="predicted vs measured" src="data:image/png;base64,{png}">',
                f'<div class="grid"><div><h2>Statistics and sources</h2><table>{kv}</table></div></div>',
                "<p>bias = mean(measured − predicted); spread = standard deviation of measured − predicted. "
                "The red lines are the limits: a reducer right of one is predicted to fail, above it measured to.</p>",
                "<h2>Every tested reducer</h2>" + _html_table(frame)]
    from ..support.outputs import write_output

    page = render_page(title, title, sections)
    return write_output(Path(path), lambda tmp: tmp.write_text(page, encoding="utf-8"), "--report")


def _limit(frame: pl.DataFrame, mode: str) -> float | None:
    col = f"{mode}_limit_arcsec"
    if col not in frame.columns or frame[col].drop_nulls().len() == 0:
        return None
    return float(frame[col].drop_nulls().max())


#: the table's columns: (column, heading)
TABLE_COLUMNS = (("serial", "reducer"), ("predicted_max_ke_arcsec", "KE predicted ″"),
                 ("measured_max_ke_arcsec", "KE measured ″"), ("ke_difference_arcsec", "KE meas. − pred. ″"),
                 ("predicted_max_backlash_arcsec", "backlash predicted ″"),
                 ("measured_max_backlash_arcsec", "backlash measured ″"),
                 ("backlash_difference_arcsec", "backlash meas. − pred. ″"), ("test_rig", "rig"))


def _html_table(frame: pl.DataFrame) -> str:
    from html import escape

    cols = [(c, h) for c, h in TABLE_COLUMNS if c in frame.columns]
    head = "".join(f"<th>{escape(h)}</th>" for _, h in cols)
    body = []
    for row in frame.select([c for c, _ in cols]).iter_rows():
        body.append("<tr>" + "".join(f"<td>{v:.2f}</td>" if isinstance(v, float) else
                                     f"<td style=\"white-space: nowrap\">{'—' if v is None else escape(str(v))}</td>" for v in row) + "</tr>")
    return f'<div style="overflow-x: auto"><table><tr>{head}</tr>{"".join(body)}</table></div>'
