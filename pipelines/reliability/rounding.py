"""Manufacturable tolerance zones: rounding down to a step, and ISO 286-1 standard tolerance grades.

A recommended zone is only as good as the drawing that carries it: zones are rounded *down* to
the step the drawings use (1 µm by default), never up, so a rounded design is at least as tight
as the verified one. The IT grades are the standard tolerances of ISO 286-1:2010, Table 1
(nominal sizes up to 500 mm, grades IT1–IT18).
"""
from __future__ import annotations

import bisect
import math
from dataclasses import fields, replace

from ..sampling import Tolerances

#: default manufacturable step of a zone, mm (1 µm)
DEFAULT_STEP_MM = 0.001

#: upper ends (mm, inclusive) of the nominal size ranges of ISO 286-1:2010 Table 1; each range
#: is "above the previous end, up to and including this one" (the first from 0)
SIZE_RANGE_ENDS_MM = (3, 6, 10, 18, 30, 50, 80, 120, 180, 250, 315, 400, 500)

#: ISO 286-1:2010 Table 1, standard tolerance values in µm, IT1..IT18 by size range
IT_TABLE_UM = {
    1: (0.8, 1, 1, 1.2, 1.5, 1.5, 2, 2.5, 3.5, 4.5, 6, 7, 8),
    2: (1.2, 1.5, 1.5, 2, 2.5, 2.5, 3, 4, 5, 7, 8, 9, 10),
    3: (2, 2.5, 2.5, 3, 4, 4, 5, 6, 8, 10, 12, 13, 15),
    4: (3, 4, 4, 5, 6, 7, 8, 10, 12, 14, 16, 18, 20),
    5: (4, 5, 6, 8, 9, 11, 13, 15, 18, 20, 23, 25, 27),
    6: (6, 8, 9, 11, 13, 16, 19, 22, 25, 29, 32, 36, 40),
    7: (10, 12, 15, 18, 21, 25, 30, 35, 40, 46, 52, 57, 63),
    8: (14, 18, 22, 27, 33, 39, 46, 54, 63, 72, 81, 89, 97),
    9: (25, 30, 36, 43, 52, 62, 74, 87, 100, 115, 130, 140, 155),
    10: (40, 48, 58, 70, 84, 100, 120, 140, 160, 185, 210, 230, 250),
    11: (60, 75, 90, 110, 130, 160, 190, 220, 250, 290, 320, 360, 400),
    12: (100, 120, 150, 180, 210, 250, 300, 350, 400, 460, 520, 570, 630),
    13: (140, 180, 220, 270, 330, 390, 460, 540, 630, 720, 810, 890, 970),
    14: (250, 300, 360, 430, 520, 620, 740, 870, 1000, 1150, 1300, 1400, 1550),
    15: (400, 480, 580, 700, 840, 1000, 1200, 1400, 1600, 1850, 2100, 2300, 2500),
    16: (600, 750, 900, 1100, 1300, 1600, 1900, 2200, 2500, 2900, 3200, 3600, 4000),
    17: (1000, 1200, 1500, 1800, 2100, 2500, 3000, 3500, 4000, 4600, 5200, 5700, 6300),
    18: (1400, 1800, 2200, 2700, 3300, 3900, 4600, 5400, 6300, 7200, 8100, 8900, 9700),
}
GRADES = tuple(IT_TABLE_UM)
#: IT5..IT18 = multiplier · i (ISO 286-1:2010 Table A.1 / Annex A)
GRADE_MULTIPLIERS = {5: 7, 6: 10, 7: 16, 8: 25, 9: 40, 10: 64, 11: 100, 12: 160, 13: 250, 14: 400,
                     15: 640, 16: 1000, 17: 1600, 18: 2500}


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


def _size_range(nominal_mm: float) -> int:
    if not (math.isfinite(nominal_mm) and 0 < nominal_mm <= SIZE_RANGE_ENDS_MM[-1]):
        raise ValueError(f"nominal_mm: ISO 286-1 Table 1 covers sizes above 0 up to 500 mm, got {nominal_mm!r}")
    return bisect.bisect_left(SIZE_RANGE_ENDS_MM, nominal_mm)


def it_tolerance_mm(grade: int, nominal_mm: float) -> float:
    """Standard tolerance of grade IT``grade`` at ``nominal_mm`` (ISO 286-1:2010 Table 1), mm.

    IT14–IT18 do not apply to nominal sizes up to 1 mm (Table 1, note).
    """
    if grade not in IT_TABLE_UM:
        raise ValueError(f"grade: must be one of IT1..IT18, got {grade!r}")
    if grade >= 14 and nominal_mm <= 1:
        raise ValueError(f"grade: IT{grade} does not apply to nominal sizes <= 1 mm, got {nominal_mm!r}")
    return IT_TABLE_UM[grade][_size_range(nominal_mm)] / 1000.0


def it_grade_of(zone_mm: float, nominal_mm: float) -> int | None:
    """The grade a zone corresponds to: the coarsest IT grade whose tolerance is ≤ ``zone_mm``.

    Parts made to that grade hold the zone; the next coarser grade's tolerance exceeds it. None
    when the zone is tighter than IT1.
    """
    if not (math.isfinite(zone_mm) and zone_mm >= 0):
        raise ValueError(f"zone_mm: must be a finite zone >= 0 mm, got {zone_mm!r}")
    col = _size_range(nominal_mm)
    zone_um = zone_mm * 1000.0 * (1 + 1e-12)  # a zone equal to a table value in mm is that grade
    best = None
    for grade in GRADES:
        if grade >= 14 and nominal_mm <= 1:
            break
        if IT_TABLE_UM[grade][col] <= zone_um:
            best = grade
    return best


def standard_tolerance_factor_um(nominal_mm: float) -> float:
    """i = 0.45·D^(1/3) + 0.001·D µm, D the geometric mean of the size range's ends (ISO 286-1 Annex A)."""
    col = _size_range(nominal_mm)
    lo = 1.0 if col == 0 else SIZE_RANGE_ENDS_MM[col - 1]  # the first range uses D = √(1·3)
    d = math.sqrt(lo * SIZE_RANGE_ENDS_MM[col])
    return 0.45 * d ** (1 / 3) + 0.001 * d
