"""Files a quality engineer uses outside cyclo: a lot workbook (Excel), the Pareto of out-of-zone
features (CSV), and the predictions as a Q-DAS AQDEF transfer file for qs-STAT.

- :func:`pareto` counts, over every reducer of one evaluation, the features outside their zones
  (:func:`pipelines.views.diagnose.part_deviations`: ±TZ/2, a traced disk's form against its whole zone) by
  feature type, most frequent first, with the cumulative share and how many of them sit in failing
  reducers: which tolerance to look at first (a lot of 20 has one, where the statistical
  contribution of ``cyclo sensitivity --contribution`` needs 50 reducers).
- :func:`write_workbook`: sheets *Summary* (lot, run, limits, counts with Clopper–Pearson intervals,
  Ppk), *Failing* (failing and near-limit reducers with causes), *Out of zone* (each feature outside its
  zone of a failing reducer, the deviation highlighted), *Pareto*. Column names ≤ 31 characters
  (Excel sheet/column limits, Minitab).
- :func:`write_aqdef`: one part (the design), two characteristics (max KE, max backlash, arcsec, upper
  specification limit) and one value record per reducer (K0001 value, K0014 serial, K0006 lot).

Every file is written to a temporary name beside the target and renamed into place: a crash leaves
no half-written file.
"""
from __future__ import annotations

import math
from pathlib import Path

import polars as pl

from .diagnose import part_deviations, with_article
from ..lake.queries import run_query

#: feature type (the error of a deviation) -> what a drawing calls it
FEATURES = {
    "A_Rrp": "pin radius", "A_Rp": "pin-centre radius (ring hole)", "Re": "pin-centre position (ring hole)",
    "D_A": "disk profile eccentricity D_A", "Fp": "disk cumulative pitch Fp", "A_A": "crank eccentricity",
    "form": "disk profile form (traced)", "crank_phase_error_rad": "eccentric phase",
    "A_Rw": "output-pin radial position", "A_Tw": "output-pin tangential position", "A_rw": "output-pin radius",
    "A_Rh": "disk-hole radial position", "A_Th": "disk-hole tangential position", "A_rh": "disk-hole radius",
}
MAX_COLUMN_NAME = 31


def _atomic(path: Path, write, option: str) -> Path:
    """``path`` checked, then written whole through a temporary file (:mod:`pipelines.support.outputs`)."""
    from ..support.outputs import check_output_file, write_output

    return write_output(check_output_file(path, option), write, option)


def _results_and_sample_run(lake, results_run: str) -> tuple[str, str | None]:
    info = lake.run_info(results_run)
    if info["kind"] != "evaluate":
        raise ValueError(f"run {results_run}: is {with_article(repr(info['kind']))} run, not an evaluate run (cyclo evaluate)")
    sample_run = info["parameters"].get("sample_run_id")
    lot = lake.run_info(sample_run)["parameters"].get("lot") if sample_run and lake.has_run(sample_run) else None
    return sample_run, lot


def pareto(lake, results_run: str) -> pl.DataFrame:
    """Out-of-zone features of every reducer of ``results_run`` by feature type, most frequent first.

    Columns: feature, error, n_outside (features), n_reducers (with at least one), n_in_failing (features
    in failing reducers), share_pct, cumulative_pct, worst_ratio (largest |deviation| / zone).
    """
    sample_run, _ = _results_and_sample_run(lake, results_run)
    devs = part_deviations(lake, sample_run, results_run=results_run).filter(pl.col("is_outside_zone"))
    failing = lake.read("results", results_run, columns=["sample_index", "is_ke_failure", "is_backlash_failure"])
    failed = set(failing.filter(pl.col("is_ke_failure") | pl.col("is_backlash_failure"))["sample_index"].to_list())
    schema = {"feature": pl.String, "error": pl.String, "n_outside": pl.Int64, "n_reducers": pl.Int64,
              "n_in_failing": pl.Int64, "share_pct": pl.Float64, "cumulative_pct": pl.Float64,
              "worst_ratio": pl.Float64}
    if devs.height == 0:
        return pl.DataFrame(schema=schema)
    grouped = (devs.with_columns(pl.col("sample_index").is_in(list(failed)).alias("in_failing"))
               .group_by("error")
               .agg(pl.len().alias("n_outside"), pl.col("sample_index").n_unique().alias("n_reducers"),
                    pl.col("in_failing").sum().alias("n_in_failing"), pl.col("zone_ratio").max().alias("worst_ratio"))
               .sort(["n_outside", "worst_ratio"], descending=True))
    total = grouped["n_outside"].sum()
    return grouped.with_columns(
        pl.col("error").replace_strict(FEATURES, default=pl.col("error")).alias("feature"),
        (100.0 * pl.col("n_outside") / total).alias("share_pct"),
        (100.0 * pl.col("n_outside").cum_sum() / total).alias("cumulative_pct"),
    ).select(list(schema)).cast(schema)


def write_pareto_csv(lake, results_run: str, path) -> Path:
    frame = pareto(lake, results_run)
    return _atomic(path, lambda tmp: frame.write_csv(tmp), "--pareto")


def _summary_rows(lake, results_run: str) -> list[tuple[str, object]]:
    sample_run, lot = _results_and_sample_run(lake, results_run)
    rel = run_query(lake, "reliability", {"run_id": results_run}).row(0, named=True)
    rows = [("lot", lot or "(Monte Carlo samples)"), ("results run", results_run), ("samples run", sample_run),
            ("solver", rel["solver"]), ("reducers", rel["n_samples"]),
            ("max KE limit (arcsec)", rel["ke_limit_arcsec"]), ("max backlash limit (arcsec)", rel["backlash_limit_arcsec"])]
    for mode, name in (("ke", "KE"), ("backlash", "backlash")):
        rows += [(f"{name} failures", rel[f"n_{mode}_failures"]),
                 (f"{name} failure rate", rel[f"{mode}_failure_rate"]),
                 (f"{name} rate, 95 % CP lower", rel[f"{mode}_failure_rate_lower"]),
                 (f"{name} rate, 95 % CP upper", rel[f"{mode}_failure_rate_upper"]),
                 (f"Ppk of max {name} (upper limit)", rel[f"ppk_{mode}"])]
    rows.append(("interfering reducers (count as failures)", rel["n_interfering"]))
    rows.append(("verdict", "FAIL" if rel["n_failures"] else "PASS"))
    return rows


def _check_names(frame: pl.DataFrame, sheet: str) -> None:
    long = [c for c in frame.columns if len(c) > MAX_COLUMN_NAME]
    if long:
        raise AssertionError(f"sheet {sheet}: column names over {MAX_COLUMN_NAME} characters: {long}")


def workbook_frames(lake, results_run: str) -> dict[str, pl.DataFrame]:
    """The workbook's sheets as frames (name -> frame); *Summary* as two columns (item, value)."""
    sample_run, lot = _results_and_sample_run(lake, results_run)
    from .query_causes import failing_causes

    failing = failing_causes(run_query(lake, "failing", {"run_id": results_run}), {"run_id": results_run}, lake)
    failing = failing.drop("sample_run_id")
    devs = part_deviations(lake, sample_run, failing["sample_index"].to_list(), results_run=results_run)
    outside = (devs.filter(pl.col("is_outside_zone"))
               .join(failing.select("sample_index", "verdict"), on="sample_index", how="left")
               .select("serial", "verdict", "part_kind", "part_serial", "position", "disk",
                       pl.col("quantity").alias("feature"), "error", "deviation_um",
                       pl.col("zone_half_um").alias("zone_um"), "zone_ratio")
               .sort(["verdict", "serial", "zone_ratio"], descending=[False, False, True]))
    summary = pl.DataFrame({"item": [r[0] for r in _summary_rows(lake, results_run)],
                            "value": [("" if v is None else str(v)) for _, v in _summary_rows(lake, results_run)]})
    frames = {"Summary": summary, "Failing": failing, "Out of zone": outside, "Pareto": pareto(lake, results_run)}
    for name, frame in frames.items():
        _check_names(frame, name)
    return frames


def write_workbook(lake, results_run: str, path) -> Path:
    """The lot workbook (``.xlsx``): Summary, Failing (causes), Out of zone (highlighted), Pareto."""
    import xlsxwriter

    frames = workbook_frames(lake, results_run)

    def write(tmp: Path) -> None:
        book = xlsxwriter.Workbook(str(tmp), {"nan_inf_to_errors": True, "strings_to_formulas": False,
                                              "strings_to_urls": False})
        head = book.add_format({"bold": True, "bg_color": "#f4f4f4", "border": 1})
        bad = book.add_format({"bg_color": "#fce8e6", "font_color": "#9c0006"})
        fail = book.add_format({"bg_color": "#fce8e6", "bold": True})
        for name, frame in frames.items():
            sheet = book.add_worksheet(name)
            for c, column in enumerate(frame.columns):
                sheet.write(0, c, column, head)
                width = max([len(column)] + [len(str(v)) for v in frame[column].head(200).to_list()])
                sheet.set_column(c, c, min(60, width + 2))
            for r, row in enumerate(frame.iter_rows(), start=1):
                for c, value in enumerate(row):
                    column = frame.columns[c]
                    fmt = None
                    if name == "Out of zone" and column in ("deviation_um", "zone_ratio"):
                        fmt = bad
                    elif name == "Failing" and column.startswith("cause") and value not in (None, ""):
                        fmt = bad
                    elif column == "verdict" and value == "FAIL" or (name == "Summary" and value == "FAIL"):
                        fmt = fail
                    if value is None or (isinstance(value, float) and not math.isfinite(value)):
                        sheet.write_blank(r, c, None, fmt)
                    else:
                        sheet.write(r, c, value, fmt)
            sheet.freeze_panes(1, 0)
            if frame.height:
                sheet.autofilter(0, 0, frame.height, max(0, frame.width - 1))
        book.close()

    return _atomic(path, write, "--xlsx")


def _aqdef_text(text: str) -> str:
    """A field's text on one AQDEF line (no line breaks or control characters)."""
    return "".join(ch if ch.isprintable() else " " for ch in str(text))


def aqdef_lines(lake, results_run: str) -> list[str]:
    """The predictions of ``results_run`` as AQDEF K-field lines (one value record per reducer)."""
    sample_run, lot = _results_and_sample_run(lake, results_run)
    d = lake.read("designs", sample_run).row(0, named=True)
    results = lake.read("results", results_run).sort("sample_index")
    ke_limit = results["ke_limit_arcsec"][0] if results.height else None
    bl_limit = results["backlash_limit_arcsec"][0] if results.height else None
    lines = ["K0100 2",
             f"K1001 {_aqdef_text(lot or sample_run)}",
             f"K1002 cycloidal reducer nc {d['nc']} Rp {d['Rp_mm']:g} Rrp {d['Rrp_mm']:g} e {d['e_mm']:g} mm "
             f"(cyclo predictions, run {_aqdef_text(results_run)})"]
    for i, (number, text, limit) in enumerate((("KE", "max kinematic error", ke_limit),
                                               ("BL", "max backlash", bl_limit)), start=1):
        lines += [f"K2001/{i} {number}", f"K2002/{i} {text}", f"K2142/{i} arcsec"]  # upper limit only
        if limit is not None:
            lines.append(f"K2111/{i} {limit:.6g}")
    for r in results.iter_rows(named=True):
        serial = _aqdef_text(r["serial"] or f"sample {r['sample_index']}")
        for i, key in enumerate(("max_ke_arcsec", "max_backlash_arcsec"), start=1):
            value = r[key]
            # attribute 255 marks a value that is not there (interfering at every angle)
            lines.append(f"K0001/{i} {value:.4f}" if value is not None else f"K0001/{i} 0")
            if value is None:
                lines.append(f"K0002/{i} 255")
            lines.append(f"K0014/{i} {serial}")
            if lot:
                lines.append(f"K0006/{i} {_aqdef_text(lot)}")
    return lines


def write_aqdef(lake, results_run: str, path) -> Path:
    """The predictions as one ``.dfq`` file (header and values), CRLF lines as Q-DAS writes them."""
    text = "\r\n".join(aqdef_lines(lake, results_run)) + "\r\n"
    return _atomic(path, lambda tmp: tmp.write_bytes(text.encode("utf-8")), "--aqdef")
