"""The one NaN → null rule of every JSON cyclo writes (journals, ``--json`` summaries, analyze)."""
from __future__ import annotations

import math

import numpy as np


def null_if_nan(v):
    """``v``, or None when it is a non-finite float (NaN, ±inf)."""
    return None if isinstance(v, float) and not math.isfinite(v) else v


def list_with_nulls(values) -> list:
    """A float array as a JSON-ready list, non-finite entries as None (vectorised: one pass in C).

    >>> list_with_nulls(np.array([1.5, np.nan, 2.0]))
    [1.5, None, 2.0]
    """
    a = np.asarray(values)
    out = a.tolist()
    if a.dtype.kind == "f":
        for i in np.flatnonzero(~np.isfinite(a)).tolist():
            out[i] = None
    return out


def json_ready(value):
    """A copy of ``value`` that ``json.dumps(..., allow_nan=False)`` accepts.

    NaN and ±inf become ``None`` (JSON null: "no value", e.g. the max KE of a reducer that
    interferes at every angle); numpy arrays become lists; dates and times become ISO 8601 text;
    dicts, lists and tuples are copied item by item. Anything else is returned as is.

    >>> json_ready({"max_ke_arcsec": float("nan"), "n": [1, float("inf")]})
    {'max_ke_arcsec': None, 'n': [1, None]}
    """
    if isinstance(value, float):
        return null_if_nan(value)
    if isinstance(value, np.ndarray):
        return list_with_nulls(value)
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if hasattr(value, "isoformat"):
        return value.isoformat()
    return value
