"""What a query file cannot do in DuckDB alone: tables registered before it runs (``PREPARE``) and
columns added after it (``POSTPROCESS``).

DuckDB has no beta quantile, so the Clopper–Pearson intervals of ``queries/lots.sql``,
``queries/failure_weeks.sql``, ``queries/reliability.sql`` and ``queries/loaded_reliability.sql`` (whose SQL
gives Wilson score bounds to plain-SQL users) are computed here from their counts with
:mod:`pipelines.model.bounds`; ``queries/columns.sql`` reads the ``lake_columns`` table built
from :mod:`pipelines.lake.schema`.
"""
from __future__ import annotations

import polars as pl

#: failure modes of the lots query: count column -> prefix of the rate columns
LOT_MODES = {"n_ke_failures": "ke_failure", "n_backlash_failures": "backlash_failure",
             "n_interfering": "interference"}


def add_clopper_pearson(frame: pl.DataFrame, level: float = 0.95) -> pl.DataFrame:
    """``<mode>_rate``, ``_rate_lower``, ``_rate_upper`` (two-sided ``level`` Clopper–Pearson) per mode."""
    from ..model.bounds import clopper_pearson_interval

    n = frame["n_reducers"].to_list()
    columns = []
    for count, prefix in LOT_MODES.items():
        k = frame[count].to_list()
        bounds = [clopper_pearson_interval(ki, ni, level) for ki, ni in zip(k, n)]
        columns += [pl.Series(f"{prefix}_rate", [ki / ni for ki, ni in zip(k, n)], pl.Float64),
                    pl.Series(f"{prefix}_rate_lower", [b[0] for b in bounds], pl.Float64),
                    pl.Series(f"{prefix}_rate_upper", [b[1] for b in bounds], pl.Float64)]
    return frame.with_columns(columns)


def reliability_clopper_pearson(frame: pl.DataFrame, params: dict | None = None,
                                modes: tuple[str, ...] = ("ke", "backlash")) -> pl.DataFrame:
    """Replace the SQL's Wilson score bounds of ``queries/reliability.sql`` by exact two-sided
    Clopper–Pearson bounds at the level of its ``$z`` (95 % by default), from the counts
    ``n_<mode>_failures`` of ``modes`` (the rate columns ``<mode>_failure_rate_lower/_upper``)."""
    from scipy.special import ndtr  # what scipy.stats.norm.cdf computes, without importing scipy.stats

    from ..model.bounds import clopper_pearson_arrays

    z = float((params or {}).get("z") or 1.959963984540054)
    level = 2.0 * float(ndtr(z)) - 1.0
    n = frame["n_samples"].cast(pl.Float64).to_numpy()
    columns = []
    for mode in modes:
        k = frame[f"n_{mode}_failures"].cast(pl.Float64).to_numpy()  # a null count: NaN, no bound
        lower, upper = clopper_pearson_arrays(k, n, level)  # one call per column, not one per run
        columns += [pl.Series(f"{mode}_failure_rate_lower", lower, pl.Float64, nan_to_null=True),
                    pl.Series(f"{mode}_failure_rate_upper", upper, pl.Float64, nan_to_null=True)]
    return frame.with_columns(columns)


#: query name -> function of its result frame (and, where it takes them, the query's parameters)
POSTPROCESS = {"lots": add_clopper_pearson, "failure_weeks": add_clopper_pearson,
               "reliability": reliability_clopper_pearson,
               "loaded_reliability": lambda frame, params=None: reliability_clopper_pearson(
                   frame, params, ("lost_motion", "rigidity", "hertz"))}
#: postprocessors that also read the query's bound parameters
POSTPROCESS_WITH_PARAMS = {"reliability", "loaded_reliability"}


def register_columns(con) -> None:
    """Register ``lake_columns``: every declared column of every lake table with its unit and doc."""
    from .schema import COLUMNS, TABLE_COLUMNS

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
