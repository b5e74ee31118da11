"""The failure rule and the allowed failure count, written once for Python and SQL.

A reducer fails a limit (thesis §4.4.4, Eq. 4.1–4.2; DESIGN.md §5) if it interferes at some input
angle, or its maximum (max KE, or max backlash) exceeds the limit; a missing maximum (every angle
interferes) counts as exceeding. With no limit there is no verdict (null). A lot of Ns reducers
meets the target failure rate Pc if each constraint has at most ``floor(Pc·Ns)`` failures.

The rule itself lives in :mod:`engine.errors` (``is_failure``, ``allowed_failures``). Python computes the ``is_ke_failure`` / ``is_backlash_failure`` columns of ``results`` with
:func:`is_failure`; SQL reads those columns, or, where a query judges against a limit given at
query time (``reliability``), calls the macro ``cyclo_is_failure(interfering, value, limit)``
(``is_binding := b`` for assemblies: binding fails both limits; NULL, a single disk, does not)
that :data:`FAILURE_MACRO_SQL` defines on every connection of ``pipelines.lake.queries.run_query``.
"""
from __future__ import annotations

from engine.errors import allowed_failures, is_failure

__all__ = ["FAILURE_MACRO_SQL", "allowed_failures", "is_failure"]

#: the rule as a DuckDB macro: same verdict as :func:`is_failure`, NULL where the limit is NULL
FAILURE_MACRO_SQL = """
CREATE OR REPLACE TEMP MACRO cyclo_is_failure(interfering, value_arcsec, limit_arcsec, is_binding := FALSE) AS
    CASE WHEN limit_arcsec IS NULL THEN NULL
         ELSE interfering OR COALESCE(is_binding, FALSE) OR COALESCE(value_arcsec > limit_arcsec, TRUE) END
"""
