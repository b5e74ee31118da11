"""JSON has no NaN: the one place that writes NaN (and infinities) as ``null``."""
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
