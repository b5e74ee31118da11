"""Run the sensitivity queries (``queries/sensitivity*.sql``, ``queries/contribution.sql``) on a lake.

A thin keyword-argument wrapper over :func:`pipelines.lake.queries.run_query` (parameters bound by
DuckDB, ``None`` binds SQL NULL, which these queries read as "all") that makes sure the
sensitivity tables are registered before the lake's DuckDB views are created.
"""
from __future__ import annotations

import polars as pl

from pipelines.lake import Lake
from pipelines.lake.queries import run_query as _run_query



def run_query(lake: Lake, name: str, **params) -> pl.DataFrame:
    """Result of ``queries/<name>.sql`` on ``lake`` with ``params`` bound (missing ones: their default)."""
    return _run_query(lake, name, params)
