"""A recommendation as a drawing states it: each zone ± µm around nominal, and its callout.

A zone TZ of the model (σ = TZ/6, ``engine.errors``) holds the error within ±TZ/2 (3σ) around the
nominal. How a drawing carries it depends on what the error is:

- a **size** (pin radius A_Rrp; an assembly's output-pin and hole radii): the diameter 2·(R ± TZ/2),
  so the diameter tolerance is 2·TZ — its ISO 286-1 IT grade at the nominal diameter is stated, with
  a warning below IT3 (gauge-block class, not a production tolerance);
- a **position** of a pin or hole centre (ISO 1101): the position degree Re (radius of the centre
  shift) as a Ø position tolerance of diameter TZ; a radial or tangential position error as a
  position zone of width TZ (between two concentric circles about the datum axis, or two lines) —
  never an IT grade;
- the **profile form** D_A: a line-profile tolerance (ISO 1101) of the flank, modelled as the generating
  eccentricity e ± TZ/2;
- the cumulative **pitch** Fp: F_p within ±TZ/2 (total cumulative pitch deviation |F_p| ≤ TZ/2);
- the crank **eccentricity** A_A: a distance between axes e ± TZ/2 (a location, not an IT size);
- an **angle** (crank phase error): ±TZ/2 rad, also in arcsec.

The ISO 286-1:2010 Table 1 standard tolerances (nominal sizes up to 500 mm, IT1–IT18) are here too.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import asdict, dataclass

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


#: below this grade a size tolerance is gauge-block class (ISO 3650 grades), not a production tolerance
WARN_BELOW_GRADE = 3
ARCSEC_PER_RAD = 180 * 3600 / math.pi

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


#: zone name -> (kind, feature) ; kinds: size, position_diameter, position_radial, position_tangential,
#: profile, pitch, distance, angle
CALLOUTS = {
    "A_Rrp": ("size", "pin diameter"),
    "A_Rp": ("position_radial", "pin centre, radial (pin circle)"),
    "Re": ("position_diameter", "pin centre (position degree Re)"),
    "D_A": ("profile", "disk flank profile (generating eccentricity)"),
    "Fp": ("pitch", "disk cumulative pitch"),
    "A_A": ("distance", "crank eccentricity (distance between axes)"),
    "crank_phase_error_rad": ("angle", "eccentric phase angle"),
    "A_Rw": ("position_radial", "output pin centre, radial"),
    "A_Tw": ("position_tangential", "output pin centre, tangential"),
    "A_rw": ("size", "output pin diameter"),
    "A_Rh": ("position_radial", "disk hole centre, radial"),
    "A_Th": ("position_tangential", "disk hole centre, tangential"),
    "A_rh": ("size", "disk hole diameter"),
}


@dataclass(frozen=True)
class Callout:
    """One zone as a drawing states it."""

    zone: str
    kind: str
    feature: str
    tz: float  # the model's zone, in ``unit``
    unit: str  # mm or rad
    plus_minus_um: float | None  # ±TZ/2 around nominal, µm (None for an angle)
    plus_minus_arcsec: float | None  # an angle's ±TZ/2, arcsec
    nominal_mm: float | None  # the size's nominal diameter, or the nominal the zone is around
    callout: str  # the drawing's text
    standard: str
    it_grade: int | None = None  # sizes only: the grade of the diameter tolerance 2·TZ (None: finer than IT1)
    warning: str | None = None

    def as_dict(self) -> dict:
        return asdict(self)


def _um(mm: float) -> str:
    return f"{mm * 1000:.3g} µm"


def _nominals(design, assembly) -> dict:
    out = {"A_Rrp": 2 * design.Rrp, "A_Rp": design.Rp, "Re": None, "D_A": design.e, "Fp": None, "A_A": design.e}
    if assembly is not None:
        out |= {"A_rw": 2 * assembly.rw, "A_rh": 2 * assembly.rh, "A_Rw": assembly.Rw, "A_Rh": assembly.Rw}
    return out


def size_nominals(design, assembly=None) -> dict:
    """Zone name -> nominal diameter (mm) of every zone that is a *size* (ISO 286-1 applies), the
    zones of ``assembly`` included: the only zones an IT grade describes."""
    nominals = _nominals(design, assembly)
    return {k: nominals[k] for k, (kind, _) in CALLOUTS.items() if kind == "size" and k in nominals}


def callout(zone: str, tz: float, unit: str = "mm", nominal_mm: float | None = None) -> Callout:
    """The drawing form of zone ``zone`` of width ``tz`` (``unit``); ``nominal_mm``: a size's nominal diameter."""
    if not (math.isfinite(tz) and tz >= 0):
        raise ValueError(f"{zone}: zone must be a finite value >= 0, got {tz!r}")
    kind, feature = CALLOUTS.get(zone, ("position_width" if unit == "mm" else "angle", zone))
    half = tz / 2
    if kind == "angle":
        arcsec = half * ARCSEC_PER_RAD
        return Callout(zone, kind, feature, tz, unit, None, arcsec, None,
                       f"{feature}: ±{half:.3g} rad (±{arcsec:.3g}″)", "angle around nominal")
    pm = half * 1000
    if kind == "size":
        if nominal_mm is None or not nominal_mm > 0:
            raise ValueError(f"{zone}: a size needs its nominal diameter, got {nominal_mm!r}")
        grade = it_grade_of(2 * tz, nominal_mm)
        name = "finer than IT1" if grade is None else f"IT{grade}"
        warning = None
        if grade is None or grade < WARN_BELOW_GRADE:
            warning = (f"{zone}: diameter tolerance {_um(2 * tz)} at Ø{nominal_mm:g} mm is {name}, below IT3 — "
                       "gauge-block class, not a production tolerance")
        text = (f"{feature} Ø{nominal_mm:g} ±{_um(tz)} (diameter tolerance {_um(2 * tz)}, {name}; "
                f"radius ±{_um(half)})")
        return Callout(zone, kind, feature, tz, unit, pm, None, nominal_mm, text, "ISO 286-1", grade, warning)
    if kind == "position_diameter":
        text = f"{feature}: position ⌖ Ø{tz:.4g} mm (centre within ±{_um(half)} of its true position)"
        return Callout(zone, kind, feature, tz, unit, pm, None, nominal_mm, text, "ISO 1101 position")
    if kind in ("position_radial", "position_tangential", "position_width"):
        how = {"position_radial": "between two circles concentric with the datum axis",
               "position_tangential": "between two lines normal to the tangent"}.get(kind, "")
        text = f"{feature}: position ⌖ {tz:.4g} mm (a zone of that width{' ' + how if how else ''}; ±{_um(half)})"
        return Callout(zone, kind, feature, tz, unit, pm, None, nominal_mm, text, "ISO 1101 position")
    if kind == "profile":
        text = (f"{feature}: line profile ⌓ of the flank from the generating eccentricity "
                f"e{'' if nominal_mm is None else f' {nominal_mm:g} mm'} ±{_um(half)}")
        return Callout(zone, kind, feature, tz, unit, pm, None, nominal_mm, text, "ISO 1101 line profile")
    if kind == "pitch":
        text = f"{feature}: total cumulative pitch deviation |F_p| ≤ {_um(half)} (±{_um(half)})"
        return Callout(zone, kind, feature, tz, unit, pm, None, nominal_mm, text, "ISO 1328-1 style F_p")
    text = f"{feature}: e{'' if nominal_mm is None else f' {nominal_mm:g} mm'} ±{_um(half)}"
    return Callout(zone, kind, feature, tz, unit, pm, None, nominal_mm, text, "location (distance between axes)")


def drawing_callouts(zones: dict, design, registry=None, assembly=None) -> list[Callout]:
    """Callouts of every zone of ``zones`` (name -> TZ in its error's unit) for ``design`` (an
    ``engine.geometry.Design``) and an optional assembly (``pipelines.jobs.optimize.assembly.AssemblySpec``)."""
    nominals = _nominals(design, assembly)
    out = []
    for k, tz in zones.items():
        unit = registry[k].unit if registry is not None and k in registry.names else "mm"
        out.append(callout(k, float(tz), unit, nominals.get(k)))
    return out
