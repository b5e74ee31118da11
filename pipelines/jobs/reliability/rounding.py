"""Manufacturable tolerance zones: rounding down to a step (ISO 286-1 grades: :mod:`.drawing`).

A recommended zone is only as good as the drawing that carries it: zones are rounded *down* to
the step the drawings use (1 µm by default), never up, so a rounded design is at least as tight
as the verified one. The IT grades are the standard tolerances of ISO 286-1:2010, Table 1
(nominal sizes up to 500 mm, grades IT1–IT18).
"""
from __future__ import annotations

import math
from dataclasses import fields, replace

from ...model.sampling import Tolerances

#: default manufacturable step of a zone, mm (1 µm)
DEFAULT_STEP_MM = 0.001

# the ISO 286-1 table and grades live with the drawing callouts (one module, pipelines.jobs.reliability.drawing)
from .drawing import (GRADE_MULTIPLIERS, GRADES, IT_TABLE_UM, SIZE_RANGE_ENDS_MM, it_grade_of,  # noqa: F401
                      it_tolerance_mm, standard_tolerance_factor_um)


def round_down_mm(zone_mm: float, step_mm: float = DEFAULT_STEP_MM) -> float:
    """The largest multiple of ``step_mm`` that is ≤ ``zone_mm`` (0 stays 0; never rounds up)."""
    if not (math.isfinite(step_mm) and step_mm > 0):
        raise ValueError(f"step_mm: must be a positive step, got {step_mm!r}")
    if not (math.isfinite(zone_mm) and zone_mm >= 0):
        raise ValueError(f"zone_mm: must be a finite zone >= 0 mm, got {zone_mm!r}")
    k = math.floor(zone_mm / step_mm)
    if round((k + 1) * step_mm, 12) <= zone_mm:  # zone/step fell just below an integer
        k += 1
    while k > 0 and round(k * step_mm, 12) > zone_mm:
        k -= 1
    return round(k * step_mm, 12) if k > 0 else 0.0


def round_tolerances_down(tol: Tolerances, step_mm: float = DEFAULT_STEP_MM) -> Tolerances:
    """Every zone of ``tol`` rounded down to ``step_mm``."""
    return replace(tol, **{f.name: round_down_mm(getattr(tol, f.name), step_mm) for f in fields(tol)})
