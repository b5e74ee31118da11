"""The causes beside the failing reducers and parts of ``cyclo query failing`` / ``failing_parts``.

The SQL of ``queries/failing.sql`` and ``queries/failing_parts.sql`` cannot tell which part lies outside
its zone: the deviations are recomputed from the stored part dimensions (:mod:`pipelines.views.diagnose`),
whose own list of failing reducers is that SQL. So the command (and the exports) add the causes after
the query, here, rather than the query runner (which would make ``diagnose`` import itself).
"""
from __future__ import annotations

import polars as pl

from .diagnose import part_deviations
from ..lake.queries import bind, load_query


def _part_name(d: dict) -> str:
    where = f" (hole {d['position']})" if d["part_kind"] == "pin" and d["position"] is not None else ""
    return f"{d['part_kind']} {d['part_serial'] or '(no serial)'}{where}"


def _cause_words(d: dict) -> str:
    """'pin P-A0143 (hole 3) radius − Rrp +29.50 µm (zone ±1.25 µm)'; a traced disk's form p-p has no sign
    (a peak-to-peak is ≥ 0) and is judged against the whole form zone: '... 20.38 µm (form zone 5.00 µm)'."""
    if d["error"] == "form":
        return f"{_part_name(d)} {d['quantity']} {d['deviation_um']:.2f} µm (form zone {d['zone_half_um']:.2f} µm)"
    return f"{_part_name(d)} {d['quantity']} {d['deviation_um']:+.2f} µm (zone ±{d['zone_half_um']:.2f} µm)"


def failing_causes(frame: pl.DataFrame, params: dict, lake) -> pl.DataFrame:
    """``queries/failing.sql`` with its reducers' causes (:mod:`pipelines.views.diagnose`): the part outside
    its zone by the largest ratio (``cause_part``, ``cause_feature``, ``cause_deviation_um``,
    ``cause_zone_um``: ±TZ/2, or a traced disk's whole form zone), ``n_parts_outside`` and every
    such feature in words (``causes``). Column names ≤ 31 characters (Excel, Minitab)."""
    empty = {"cause_part": pl.String, "cause_feature": pl.String, "cause_deviation_um": pl.Float64,
             "cause_zone_um": pl.Float64, "n_parts_outside": pl.Int64, "causes": pl.String}
    if frame.height == 0:
        return frame.with_columns([pl.lit(None, dtype=t).alias(k) for k, t in empty.items()])
    sample_run = frame["sample_run_id"][0]
    devs = part_deviations(lake, sample_run, frame["sample_index"].to_list(), results_run=params.get("run_id"))
    outside = devs.filter(pl.col("is_outside_zone")).sort(["sample_index", "zone_ratio"], descending=[False, True])
    by_index: dict[int, list[dict]] = {}
    for d in outside.iter_rows(named=True):
        by_index.setdefault(d["sample_index"], []).append(d)
    cols = {k: [] for k in empty}
    for index in frame["sample_index"].to_list():
        mine = by_index.get(index, [])
        first = mine[0] if mine else None
        cols["cause_part"].append(_part_name(first) if first else None)
        cols["cause_feature"].append(first["quantity"] if first else None)
        cols["cause_deviation_um"].append(first["deviation_um"] if first else None)
        cols["cause_zone_um"].append(first["zone_half_um"] if first else None)
        cols["n_parts_outside"].append(len(mine))
        cols["causes"].append("; ".join(_cause_words(d) for d in mine) or None)
    return frame.with_columns([pl.Series(k, v, dtype=empty[k]) for k, v in cols.items()])


def failing_parts_outside(frame: pl.DataFrame, params: dict, lake) -> pl.DataFrame:
    """``queries/failing_parts.sql`` reduced to the features outside their zones (one row per feature),
    with the feature, its deviation and zone (:mod:`pipelines.views.diagnose`). ``$all_parts`` keeps every part."""
    if params.get("all_parts"):
        return frame
    extra = {"feature": pl.String, "deviation_um": pl.Float64, "zone_um": pl.Float64}
    if frame.height == 0:
        return frame.with_columns([pl.lit(None, dtype=t).alias(k) for k, t in extra.items()])
    pieces = []
    for (results_run,), rows in frame.group_by(["results_run_id"], maintain_order=True):
        sample_run = lake.run_info(results_run)["parameters"].get("sample_run_id")
        devs = part_deviations(lake, sample_run, results_run=results_run).filter(pl.col("is_outside_zone"))
        devs = devs.filter(pl.col("serial").is_in(rows["serial"].unique().to_list())).select(
            "serial", "part_kind", "part_serial", pl.col("position").cast(frame.schema["position"]),
            pl.col("quantity").alias("feature"), "deviation_um", pl.col("zone_half_um").alias("zone_um"))
        # one row per part (a ring is one part with a row per hole in the deviations); its features' positions
        keyed = rows.drop("position").unique(subset=["serial", "part_kind", "part_serial"], maintain_order=True)
        joined = keyed.join(devs, on=["serial", "part_kind", "part_serial"], how="inner").select(frame.columns + list(extra))
        pieces.append(joined)
    out = pl.concat(pieces, how="vertical_relaxed") if pieces else frame
    return out.sort(["lot", "serial", "part_kind", "position"], nulls_last=True)



#: query name -> function of (frame, bound parameters, lake) adding the causes
CAUSES = {"failing": failing_causes, "failing_parts": failing_parts_outside,
          "loaded_failing": failing_causes}  # the loaded modes' failing reducers (queries/loaded_failing.sql)


def with_causes(lake, name: str, frame: pl.DataFrame, values: dict | None = None) -> pl.DataFrame:
    """``frame`` of query ``name`` with its cause columns (unchanged for a query without them)."""
    if name not in CAUSES:
        return frame
    return CAUSES[name](frame, bind(load_query(name), values or {}), lake)
