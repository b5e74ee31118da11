"""What a query file cannot do in DuckDB alone: tables registered before it runs (``PREPARE``) and
columns added after it (``POSTPROCESS``).

DuckDB has no beta quantile, so the Clopper–Pearson intervals of ``queries/lots.sql``,
``queries/failure_weeks.sql`` and ``queries/reliability.sql`` (whose SQL gives Wilson score bounds to
plain-SQL users) are computed here from their counts with
:mod:`pipelines.reliability.bounds`; ``queries/columns.sql`` reads the ``lake_columns`` table built
from :mod:`pipelines.lake.schema`.
"""
from __future__ import annotations

import polars as pl

#: failure modes of the lots query: count column -> prefix of the rate columns
LOT_MODES = {"n_ke_failures": "ke_failure", "n_backlash_failures": "backlash_failure",
             "n_interfering": "interference"}


def add_clopper_pearson(frame: pl.DataFrame, level: float = 0.95) -> pl.DataFrame:
    """``<mode>_rate``, ``_rate_lower``, ``_rate_upper`` (two-sided ``level`` Clopper–Pearson) per mode."""
    from .reliability.bounds import clopper_pearson_interval

    n = frame["n_reducers"].to_list()
    columns = []
    for count, prefix in LOT_MODES.items():
        k = frame[count].to_list()
        bounds = [clopper_pearson_interval(ki, ni, level) for ki, ni in zip(k, n)]
        columns += [pl.Series(f"{prefix}_rate", [ki / ni for ki, ni in zip(k, n)], pl.Float64),
                    pl.Series(f"{prefix}_rate_lower", [b[0] for b in bounds], pl.Float64),
                    pl.Series(f"{prefix}_rate_upper", [b[1] for b in bounds], pl.Float64)]
    return frame.with_columns(columns)


def reliability_clopper_pearson(frame: pl.DataFrame, params: dict | None = None) -> pl.DataFrame:
    """Replace the SQL's Wilson score bounds of ``queries/reliability.sql`` by exact two-sided
    Clopper–Pearson bounds at the level of its ``$z`` (95 % by default), from the counts."""
    from scipy.stats import norm

    from .reliability.bounds import clopper_pearson_interval

    z = float((params or {}).get("z") or 1.959963984540054)
    level = 2.0 * norm.cdf(z) - 1.0
    n = frame["n_samples"].to_list()
    columns = []
    for mode in ("ke", "backlash"):
        k = frame[f"n_{mode}_failures"].to_list()
        bounds = [(None, None) if ki is None or not ni else clopper_pearson_interval(int(ki), int(ni), level)
                  for ki, ni in zip(k, n)]
        columns += [pl.Series(f"{mode}_failure_rate_lower", [b[0] for b in bounds], pl.Float64),
                    pl.Series(f"{mode}_failure_rate_upper", [b[1] for b in bounds], pl.Float64)]
    return frame.with_columns(columns)


#: query name -> function of its result frame (and, where it takes them, the query's parameters)
POSTPROCESS = {"lots": add_clopper_pearson, "failure_weeks": add_clopper_pearson,
               "reliability": reliability_clopper_pearson}
#: postprocessors that also read the query's bound parameters
POSTPROCESS_WITH_PARAMS = {"reliability"}


def register_columns(con) -> None:
    """Register ``lake_columns``: every declared column of every lake table with its unit and doc."""
    from .lake.schema import COLUMNS, TABLE_COLUMNS

    rows = []
    for t, (table, names) in enumerate(TABLE_COLUMNS.items()):
        for c, name in enumerate(names):
            col = COLUMNS[name.rstrip("?")]
            rows.append({"table_order": t, "column_order": c, "table_name": table, "column_name": col.name,
                         "type": str(col.type), "unit": col.unit, "is_nullable": name.endswith("?"),
                         "doc": col.doc + (" (partition: the run's directory)" if col.name == "run_id" else "")})
    con.register("lake_columns", pl.DataFrame(rows).to_arrow())


#: query name -> function of the connection, run before the query
PREPARE = {"columns": register_columns}


def _part_name(d: dict) -> str:
    where = f" (hole {d['position']})" if d["part_kind"] == "pin" and d["position"] is not None else ""
    return f"{d['part_kind']} {d['part_serial'] or '(no serial)'}{where}"


def failing_causes(frame: pl.DataFrame, params: dict, lake) -> pl.DataFrame:
    """``queries/failing.sql`` with its reducers' causes (:mod:`pipelines.diagnose`): the part outside
    its zone by the largest ratio (``cause_part``, ``cause_feature``, ``cause_deviation_um``,
    ``cause_zone_um``: ±TZ/2, or a traced disk's whole form zone), ``n_parts_outside`` and every
    such feature in words (``causes``). Column names ≤ 31 characters (Excel, Minitab)."""
    from .diagnose import part_deviations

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
        cols["causes"].append("; ".join(f"{_part_name(d)} {d['quantity']} {d['deviation_um']:+.2f} µm "
                                        f"(zone {'' if d['error'] == 'form' else '±'}{d['zone_half_um']:.2f} µm)"
                                        for d in mine) or None)
    return frame.with_columns([pl.Series(k, v, dtype=empty[k]) for k, v in cols.items()])


def failing_parts_outside(frame: pl.DataFrame, params: dict, lake) -> pl.DataFrame:
    """``queries/failing_parts.sql`` reduced to the features outside their zones (one row per feature),
    with the feature, its deviation and zone (:mod:`pipelines.diagnose`). ``$all_parts`` keeps every part."""
    from .diagnose import part_deviations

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


#: postprocessors that need the lake (query name -> function of frame, bound parameters, lake)
POSTPROCESS_WITH_LAKE = {"failing": failing_causes, "failing_parts": failing_parts_outside}
