"""Columns a query file cannot compute in DuckDB, added in Python after the query.

DuckDB has no beta quantile, so the Clopper–Pearson intervals of ``queries/lots.sql`` are
computed here from its counts with :mod:`pipelines.reliability.bounds`.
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


#: query name -> function of its result frame
POSTPROCESS = {"lots": add_clopper_pearson}
