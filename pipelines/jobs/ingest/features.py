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

Assemblies (docs/assemblies.md; nominal dimensions nw, Rw, rw, rh from the config's ``[assembly]``):

========  ================================  ==========  ====  ========================================
part      feature                           index       unit  meaning
========  ================================  ==========  ====  ========================================
crank     eccentricity(_deviation)          eccentric   mm    ea_d (or A_A of disk d) of eccentric d
flange    output_pin_x, output_pin_y        pin 1..nw   mm    output pin centre, flange frame
flange    output_pin_radial_deviation       pin         mm    A_Rw: centre radius − Rw
flange    output_pin_tangential_deviation   pin         mm    A_Tw: along the tangent, ccw +
flange    output_pin_diameter               pin         mm    rw + A_rw = diameter / 2
disk      disk_hole_x, disk_hole_y          hole 1..nw  mm    hole centre, the disk's hole frame
disk      disk_hole_radial_deviation        hole        mm    A_Rh: centre radius − Rw
disk      disk_hole_tangential_deviation    hole        mm    A_Th: along the tangent, ccw +
disk      disk_hole_diameter                hole        mm    rh + A_rh = diameter / 2
========  ================================  ==========  ====  ========================================
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime

from engine.assembly import OutputDesign
from engine.geometry import Design, nominal_pin_angles

from .problems import Loc

PART_KINDS = ("ring", "pin", "disk", "crank", "flange")


@dataclass(frozen=True)
class Layout:
    """What the config says of the reducers beyond ``[design]``: ``disks`` N and the output-pin
    mechanism (``engine.assembly.OutputDesign``, None: ideal output), from ``[assembly]``."""

    disks: int = 1
    output: OutputDesign | None = None

    @property
    def is_assembly(self) -> bool:
        """More than one disk or an output mechanism: the samples rows are assemblies."""
        return self.disks > 1 or self.output is not None

    @property
    def nw(self) -> int:
        return 0 if self.output is None else int(self.output.nw)


@dataclass(frozen=True)
class Feature:
    part_kind: str
    name: str
    dimension: str  # "length" | "angle"
    index: str | None = None  # "hole" (1..np), "tooth" (1..nc), "output_pin", "disk_hole" (1..nw), "eccentric" (1..N)
    positive: bool = False


#: index kind -> (word in messages, plural)
INDEX_WORDS = {"hole": ("hole", "holes"), "tooth": ("tooth", "teeth"), "output_pin": ("pin", "pins"),
               "disk_hole": ("hole", "holes"), "eccentric": ("eccentric", "eccentrics")}
#: features of the output-pin mechanism (they need ``[assembly]`` nw, Rw, rw, rh)
OUTPUT_INDEXES = ("output_pin", "disk_hole")

FEATURES = {
    (f.name, f.index is not None): f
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
        Feature("crank", "eccentricity", "length", "eccentric", positive=True),
        Feature("crank", "eccentricity_deviation", "length", "eccentric"),
        *(Feature("flange", f"output_pin_{q}", "length", "output_pin")
          for q in ("x", "y", "radial_deviation", "tangential_deviation")),
        Feature("flange", "output_pin_diameter", "length", "output_pin", positive=True),
        *(Feature("disk", f"disk_hole_{q}", "length", "disk_hole")
          for q in ("x", "y", "radial_deviation", "tangential_deviation")),
        Feature("disk", "disk_hole_diameter", "length", "disk_hole", positive=True),
    )
}


def feature(name: str, indexed: bool = False) -> Feature:
    """The :class:`Feature` called ``name``: its indexed form (per hole, tooth, pin, eccentric) when
    ``indexed`` and there is one, else the only form it has."""
    return FEATURES.get((name, bool(indexed))) or FEATURES[(name, not indexed)]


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


def nominal(design: Design, feature_name: str, index: int | None, layout: Layout | None = None) -> float:
    """The design's nominal value of a feature, canonical unit (0 for deviations; NaN for an output
    mechanism feature without one in ``layout``)."""
    if feature_name in ("hole_x", "hole_y"):
        psi = nominal_pin_angles(design.np)[index - 1]
        return design.Rp * (math.cos(psi) if feature_name == "hole_x" else math.sin(psi))
    if feature_name == "pin_diameter":
        return 2.0 * design.Rrp
    if feature_name == "eccentricity":
        return design.e
    if feature_name.startswith(("output_pin_", "disk_hole_")) and not feature_name.endswith("deviation"):
        out = layout.output if layout is not None else None
        if out is None:
            return math.nan
        if feature_name.endswith("_diameter"):
            return 2.0 * (out.rw if feature_name.startswith("output_pin_") else out.rh)
        chi = 2.0 * math.pi * index / out.nw  # pin / hole m at 2π·m/nw, pin nw on +x (docs/assemblies.md)
        return out.Rw * (math.cos(chi) if feature_name.endswith("_x") else math.sin(chi))
    return 0.0


def deviation_mm(design: Design, m: Measurement, layout: Layout | None = None) -> float:
    """|value − nominal| as a length in mm (angles as arc length at Rp; diameters as radii)."""
    d = abs(m.value - nominal(design, m.feature, m.feature_index, layout))
    if m.feature == "hole_angular_deviation":
        return design.Rp * math.radians(d)
    if m.feature.endswith("diameter"):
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
        word = "hole" if kind == "ring" else "tooth"
        if feature_name and feature_name.startswith(("output_pin_", "disk_hole_", "eccentricity")):
            word = INDEX_WORDS[feature(feature_name, True).index][0]
        out += f" {word} {index}"
    if feature_name:
        out += f" {feature_name}"
    return out
