"""The failure rule and the allowed failure count, written once for Python and SQL.

A reducer fails a limit (thesis §4.4.4, Eq. 4.1–4.2; DESIGN.md §5) if it interferes at some input
angle, or its maximum (max KE, or max backlash) exceeds the limit; a missing maximum (every angle
interferes) counts as exceeding. With no limit there is no verdict (null). A lot of Ns reducers
meets the target failure rate Pc if each constraint has at most ``floor(Pc·Ns)`` failures.

Python computes the ``is_ke_failure`` / ``is_backlash_failure`` columns of ``results`` with
:func:`is_failure`; SQL reads those columns, or, where a query judges against a limit given at
query time (``reliability``), calls the macro ``cyclo_is_failure(interfering, value, limit)``
that :data:`FAILURE_MACRO_SQL` defines on every connection of ``pipelines.queries.run_query``.
"""
from __future__ import annotations

import math

import numpy as np

#: the rule as a DuckDB macro: same verdict as :func:`is_failure`, NULL where the limit is NULL
FAILURE_MACRO_SQL = """
CREATE OR REPLACE TEMP MACRO cyclo_is_failure(interfering, value_arcsec, limit_arcsec) AS
    CASE WHEN limit_arcsec IS NULL THEN NULL
         ELSE interfering OR COALESCE(value_arcsec > limit_arcsec, TRUE) END
"""


def is_failure(is_interfering, max_arcsec, limit_arcsec: float) -> np.ndarray:
    """Boolean per reducer: ``is_interfering`` or ``max_arcsec > limit_arcsec`` (NaN max: a failure).

    >>> is_failure([False, False, True], [120.0, float("nan"), 10.0], 150.0).tolist()
    [False, True, True]
    """
    value = np.nan_to_num(np.asarray(max_arcsec, dtype=float), nan=np.inf)
    return np.asarray(is_interfering, dtype=bool) | (value > limit_arcsec)


def allowed_failures(max_failure_rate: float, samples: int) -> int:
    """Most failures per constraint that still meet rate Pc among Ns samples: ``floor(Pc·Ns)``.

    The 1e-9 absorbs the binary rounding of Pc·Ns (0.0001 · 10000 must allow 1, not 0).
    """
    return int(math.floor(max_failure_rate * samples + 1e-9))
