"""The one NaN → null rule of every JSON the pipelines write (journals, ``--json`` summaries)."""
from __future__ import annotations

import math


def json_ready(value):
    """A copy of ``value`` that ``json.dumps(..., allow_nan=False)`` accepts.

    NaN and ±inf become ``None`` (JSON null: "no value", e.g. the max KE of a reducer that
    interferes at every angle); dates and times become ISO 8601 text; dicts, lists and tuples
    are copied item by item. Anything else is returned as is.

    >>> json_ready({"max_ke_arcsec": float("nan"), "n": [1, float("inf")]})
    {'max_ke_arcsec': None, 'n': [1, None]}
    """
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if hasattr(value, "isoformat"):
        return value.isoformat()
    return value
