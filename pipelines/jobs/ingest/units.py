"""Units of inspection values: every value states its unit, unknown units are an error.

Canonical units (those stored in the lake's ``inspections`` table): mm for lengths, deg for angles.
"""
from __future__ import annotations

import math

LENGTH_UNITS = {"mm": 1.0, "um": 1e-3, "µm": 1e-3, "μm": 1e-3, "in": 25.4}
ANGLE_UNITS = {"deg": 1.0, "arcmin": 1.0 / 60.0, "arcsec": 1.0 / 3600.0, "rad": 180.0 / math.pi}
#: extra spellings accepted in AQDEF K2142 (CMM software writes symbols)
UNIT_ALIASES = {"°": "deg", "grad": "deg", "inch": "in", "micron": "um", "'": "arcmin", '"': "arcsec", "''": "arcsec"}
CANONICAL = {"length": "mm", "angle": "deg"}
UNITS = {"length": LENGTH_UNITS, "angle": ANGLE_UNITS}


def unit_names(dimension: str) -> str:
    """The accepted unit names of a dimension, for messages: 'mm, um, in'."""
    return ", ".join(u for u in UNITS[dimension] if u not in ("µm", "μm"))


def normalise_unit(unit: str) -> str:
    """Lower-case, trimmed, symbols mapped to names ('°' -> 'deg', 'µm' -> 'um')."""
    u = unit.strip()
    u = UNIT_ALIASES.get(u, u).lower()
    return "um" if u in ("µm", "μm") else UNIT_ALIASES.get(u, u)


def to_canonical(value: float, unit: str, dimension: str) -> float:
    """``value`` in ``unit`` as mm (length) or deg (angle); KeyError for an unknown unit."""
    return value * UNITS[dimension][unit]


def check_unit(unit: str, dimension: str) -> str | None:
    """None if ``unit`` is a known unit of ``dimension``, else the message to report."""
    if unit in UNITS[dimension]:
        return None
    other = "angle" if dimension == "length" else "length"
    if unit in UNITS[other]:
        article = "an" if other == "angle" else "a"
        return (f"unit {unit!r} is {article} {other} unit, but this value is {'an' if dimension == 'angle' else 'a'} "
                f"{dimension} (use {unit_names(dimension)})")
    return f"unknown unit {unit!r} (a {dimension}: use {unit_names(dimension)})"
