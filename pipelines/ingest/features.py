"""The measured features of each part kind, shared by the CSV and the AQDEF readers.

Every reader turns its file into :class:`Measurement` values (one per measured number, in the
canonical unit: mm or deg), the rows of the lake's long ``inspections`` table. Feature names:

========  ==========================  ======  ========  =============================================
part      feature                     index   unit      meaning (docs/inspection-format.md)
========  ==========================  ======  ========  =============================================
ring      hole_x, hole_y              hole    mm        hole centre in the ring frame (DESIGN.md §2)
ring      hole_radial_deviation       hole    mm        hole-centre radius − Rp
ring      hole_angular_deviation      hole    deg       hole-centre angle − ψ_i, counter-clockwise +
pin       pin_diameter                —       mm        pin diameter (radius = diameter / 2)
disk      profile_form_deviation      —       mm        D_A: eg = e + D_A (thesis §3.2.4)
disk      cumulative_pitch_deviation  —       mm        Fp of the thesis model (Eq. 3.2)
disk      cumulative_pitch_deviation  tooth   mm        F_k of tooth k, arc at Rp − Rrp, ccw +
crank     eccentricity                —       mm        ea, the measured crank eccentricity
crank     eccentricity_deviation      —       mm        A_A = ea − e
========  ==========================  ======  ========  =============================================
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime

from engine.geometry import Design, nominal_pin_angles

from .problems import Loc

PART_KINDS = ("ring", "pin", "disk", "crank")


@dataclass(frozen=True)
class Feature:
    part_kind: str
    name: str
    dimension: str  # "length" | "angle"
    index: str | None = None  # "hole" (1..np), "tooth" (1..nc) or None
    positive: bool = False


FEATURES = {
    f.name if f.index != "tooth" else f"{f.name}@tooth": f
    for f in (
        Feature("ring", "hole_x", "length", "hole"),
        Feature("ring", "hole_y", "length", "hole"),
        Feature("ring", "hole_radial_deviation", "length", "hole"),
        Feature("ring", "hole_angular_deviation", "angle", "hole"),
        Feature("pin", "pin_diameter", "length", positive=True),
        Feature("disk", "profile_form_deviation", "length"),
        Feature("disk", "cumulative_pitch_deviation", "length"),
        Feature("disk", "cumulative_pitch_deviation", "length", "tooth"),
        Feature("crank", "eccentricity", "length", positive=True),
        Feature("crank", "eccentricity_deviation", "length"),
    )
}


def feature(name: str, indexed: bool = False) -> Feature:
    """The :class:`Feature` called ``name`` (the per-tooth one when ``indexed`` for pitch)."""
    if indexed and f"{name}@tooth" in FEATURES:
        return FEATURES[f"{name}@tooth"]
    return FEATURES[name]


@dataclass(frozen=True, slots=True)
class Measurement:
    """One measured number of one part, in the canonical unit (mm or deg)."""

    part_kind: str
    part_serial: str
    feature: str
    feature_index: int | None
    value: float
    unit: str
    loc: Loc
    measured_at: datetime | None = None
    #: the column holding the hole/tooth number (CSV), to blame for an index out of range
    index_field: str | None = None

    @property
    def key(self) -> tuple:
        return (self.part_kind, self.part_serial, self.feature, self.feature_index)


def nominal(design: Design, feature_name: str, index: int | None) -> float:
    """The design's nominal value of a feature, canonical unit (0 for deviations)."""
    if feature_name in ("hole_x", "hole_y"):
        psi = nominal_pin_angles(design.np)[index - 1]
        return design.Rp * (math.cos(psi) if feature_name == "hole_x" else math.sin(psi))
    if feature_name == "pin_diameter":
        return 2.0 * design.Rrp
    if feature_name == "eccentricity":
        return design.e
    return 0.0


def deviation_mm(design: Design, m: Measurement) -> float:
    """|value − nominal| as a length in mm (angles as arc length at Rp; diameters as radii)."""
    d = abs(m.value - nominal(design, m.feature, m.feature_index))
    if m.feature == "hole_angular_deviation":
        return design.Rp * math.radians(d)
    if m.feature == "pin_diameter":
        return d / 2.0
    return d


def describe(m_or_kind, serial: str | None = None, feature_name: str | None = None, index: int | None = None) -> str:
    """'ring R-001 hole 3 hole_x' — how messages name a measured value."""
    if isinstance(m_or_kind, Measurement):
        kind, serial, feature_name, index = m_or_kind.part_kind, m_or_kind.part_serial, m_or_kind.feature, m_or_kind.feature_index
    else:
        kind = m_or_kind
    out = f"{kind} {serial}"
    if index is not None:
        out += f" {'hole' if kind == 'ring' else 'tooth'} {index}"
    if feature_name:
        out += f" {feature_name}"
    return out
