"""Measured parts from measurements: value checks, duplicates, completeness, part geometry.

Checks (each failure is a :class:`Problem` at the value's file, line and field):
* the index is in range (hole 1..np, tooth 1..nc); diameters and eccentricities are positive;
* every value lies within ``max_deviation_mm`` of its nominal (angles as arc length at Rp,
  diameters as radii) — a wrong unit, hole numbering or coordinate frame shows up here;
* no value is given twice (same part, feature and index), in one file or across files;
* a ring has all np holes in one form (x/y or radial/angular deviation); a disk has its
  profile-form deviation and either Fp or every tooth's cumulative pitch deviation; a crank
  has its eccentricity or its deviation.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from engine.geometry import Design, nominal_pin_angles, tooth_angles

from .features import Measurement, describe, deviation_mm, feature
from .problems import Loc, Problems

RING_FORMS = (("hole_x", "hole_y"), ("hole_radial_deviation", "hole_angular_deviation"))


@dataclass(slots=True)
class Part:
    kind: str
    serial: str
    loc: Loc  # first row of the part
    values: dict = field(default_factory=dict)  # (feature, index) -> Measurement


@dataclass(frozen=True)
class Ring:
    serial: str
    pin_x_mm: np.ndarray  # (np,)
    pin_y_mm: np.ndarray


@dataclass(frozen=True)
class Disk:
    serial: str
    profile_form_deviation_mm: float  # D_A
    tooth_angle_rad: np.ndarray  # (nc,)


@dataclass
class PartSet:
    """Validated parts by kind: serial -> Ring | pin radius (mm) | Disk | crank eccentricity (mm)."""

    rings: dict = field(default_factory=dict)
    pin_radius_mm: dict = field(default_factory=dict)
    disks: dict = field(default_factory=dict)
    crank_eccentricity_mm: dict = field(default_factory=dict)
    #: (kind, serial) -> Loc of every part seen, valid or not (for assembly references)
    seen: dict = field(default_factory=dict)


def check_values(measurements: list[Measurement], design: Design, max_deviation_mm: float, problems: Problems) -> list[Measurement]:
    """The measurements that pass the per-value checks; the others become problems."""
    good = []
    for m in measurements:
        if m.feature_index is not None:
            top = design.np if m.part_kind == "ring" else design.nc
            what, whats = ("hole", "holes") if m.part_kind == "ring" else ("tooth", "teeth")
            if not 1 <= m.feature_index <= top:
                loc = Loc(m.loc.file, m.loc.line, m.index_field) if m.index_field else m.loc
                problems.add(loc, f"{what} {m.feature_index} does not exist: {whats} are numbered 1..{top}"
                             + (" (np = nc + 1)" if what == "hole" else " (nc)"))
                continue
        if feature(m.feature, m.feature_index is not None).positive and m.value <= 0:
            problems.add(m.loc, f"{m.feature.replace('_', ' ')} must be positive, got {m.value:g} {m.unit}")
            continue
        dev = deviation_mm(design, m)
        if dev > max_deviation_mm:
            problems.add(m.loc, f"{describe(m)} = {m.value:.6g} {m.unit} is {dev:.4g} mm from nominal, more than "
                         f"--max-deviation-mm {max_deviation_mm:g}: check the unit, the numbering and the frame")
            continue
        good.append(m)
    return good


def numbering_problems(measurements: list[Measurement], design: Design, problems: Problems) -> set:
    """(ring, serial) of rings whose holes are renumbered: a hole on two rows (and so another missing).

    One problem per ring, at the second row of the first doubled hole, e.g. "hole 2 twice (lines 5 and 6),
    hole 3 missing", instead of the deviations the shifted numbering would give.
    """
    rows: dict = {}
    for m in measurements:
        if m.part_kind == "ring" and m.feature_index is not None and 1 <= m.feature_index <= design.np:
            lines = rows.setdefault(m.part_serial, {}).setdefault(m.feature_index, {})
            lines.setdefault((m.loc.file, m.loc.line), m)
    bad = set()
    for serial, holes in rows.items():
        doubled = {i: list(at.values()) for i, at in sorted(holes.items()) if len(at) > 1}
        if not doubled:
            continue
        missing = [i for i in range(1, design.np + 1) if i not in holes]
        i, ms = next(iter(doubled.items()))
        where = " and ".join(f"line {m.loc.line}" if m.loc.file == ms[0].loc.file else f"{m.loc.file} line {m.loc.line}"
                             for m in ms)
        said = ", ".join(f"hole {j} {'twice' if len(v) == 2 else f'{len(v)} times'}" for j, v in doubled.items())
        if missing:
            said += ", hole" + ("s " if len(missing) > 1 else " ") + ", ".join(map(str, missing)) + " missing"
        problems.add(Loc(ms[1].loc.file, ms[1].loc.line, ms[1].index_field or "hole"),
                     f"ring {serial}: {said} (hole {i} at {where}): check the hole numbering")
        bad.add(("ring", serial))
    return bad


def group_parts(measurements: list[Measurement], problems: Problems) -> dict:
    """(kind, serial) -> :class:`Part`; a value given twice is a problem at its second place."""
    parts: dict = {}
    for m in measurements:
        part = parts.setdefault((m.part_kind, m.part_serial), Part(m.part_kind, m.part_serial, m.loc))
        key = (m.feature, m.feature_index)
        if key in part.values:
            first = part.values[key].loc
            problems.add(m.loc, f"duplicated: {describe(m)} is already given at {first.file}, line {first.line}")
            continue
        part.values[key] = m
    return parts


def build_parts(measurements: list[Measurement], design: Design, max_deviation_mm: float,
                problems: Problems, seen: dict | None = None, skip: set = frozenset()) -> PartSet:
    """Validate measurements into a :class:`PartSet` (only complete, valid parts are in it).

    ``skip``: (kind, serial) of parts with rows in a broken file; their completeness is not
    checked (it would only repeat that file's problem).
    """
    out = PartSet(seen=seen if seen is not None else {})  # the caller's dict, not a copy (one entry per part)
    renumbered = numbering_problems(measurements, design, problems)
    for m in measurements:
        if m.key[:2] in renumbered:
            out.seen.setdefault(m.key[:2], m.loc)
    measurements = [m for m in measurements if m.key[:2] not in renumbered]
    good = check_values(measurements, design, max_deviation_mm, problems)
    bad_parts = set(skip) | renumbered
    if len(good) < len(measurements):
        kept = {id(m) for m in good}
        bad_parts |= {m.key[:2] for m in measurements if id(m) not in kept}
    for (kind, serial), part in group_parts(good, problems).items():
        out.seen.setdefault((kind, serial), part.loc)
        if (kind, serial) in bad_parts:
            continue
        if kind == "ring":
            ring = _ring(part, design, problems)
            if ring is not None:
                out.rings[serial] = ring
        elif kind == "pin":
            out.pin_radius_mm[serial] = part.values[("pin_diameter", None)].value / 2.0
        elif kind == "disk":
            disk = _disk(part, design, problems)
            if disk is not None:
                out.disks[serial] = disk
        elif kind == "crank":
            ea = _crank(part, design, problems)
            if ea is not None:
                out.crank_eccentricity_mm[serial] = ea
    for m in measurements:
        out.seen.setdefault(m.key[:2], m.loc)
    return out


def _missing(part: Part, what: str, problems: Problems, field: str) -> None:
    problems.add(Loc(part.loc.file, part.loc.line, field), f"{part.kind} {part.serial}: {what}")


def _ring(part: Part, design: Design, problems: Problems) -> Ring | None:
    np_ = design.np
    forms = [f for f in RING_FORMS if any(feat in f for feat, _ in part.values)]
    if len(forms) > 1:
        _missing(part, "mixes x/y and radial/angular deviation holes; give one form per ring", problems, "hole")
        return None
    form = forms[0]
    holes = {i for _, i in part.values}
    missing_holes = [i for i in range(1, np_ + 1) if i not in holes]
    if missing_holes:
        _missing(part, f"has {len(holes)} holes, expected np = nc + 1 = {np_} (missing hole "
                 f"{', '.join(map(str, missing_holes))})", problems, "hole")
        return None
    incomplete = [(feat, i) for i in range(1, np_ + 1) for feat in form if (feat, i) not in part.values]
    if incomplete:
        listed = ", ".join(f"hole {i} {feat}" for feat, i in incomplete)
        _missing(part, f"missing {listed}", problems, incomplete[0][0])
        return None
    a, b = ([np.array([part.values[(feat, i)].value for i in range(1, np_ + 1)]) for feat in form])
    if form[0] == "hole_x":
        x, y = a, b
    else:  # radius Rp + dr at angle ψ_i + dθ
        r = design.Rp + a
        angle = nominal_pin_angles(np_) + np.radians(b)
        x, y = r * np.cos(angle), r * np.sin(angle)
    return Ring(part.serial, x, y)


def _disk(part: Part, design: Design, problems: Problems) -> Disk | None:
    da = part.values.get(("profile_form_deviation", None))
    if da is None:
        _missing(part, "has no profile_form_deviation (D_A)", problems, "profile_form_deviation")
        return None
    scalar = part.values.get(("cumulative_pitch_deviation", None))
    teeth = {i: m for (feat, i), m in part.values.items() if feat == "cumulative_pitch_deviation" and i is not None}
    if scalar is not None and teeth:
        first = next(iter(teeth.values())).loc
        _missing(part, f"gives both Fp (cumulative_pitch_deviation) and per-tooth pitch deviations "
                 f"({first.file}, line {first.line}): give one", problems, "cumulative_pitch_deviation")
        return None
    if scalar is not None:
        angles = tooth_angles(design.nc, scalar.value, design.Rp, design.Rrp)[0]
    elif teeth:
        missing = [k for k in range(1, design.nc + 1) if k not in teeth]
        if missing:
            _missing(part, f"has pitch deviations of {len(teeth)} teeth, expected nc = {design.nc} (missing tooth "
                     f"{', '.join(map(str, missing))})", problems, "tooth")
            return None
        # tooth k (1-based) is the engine's tooth k − 1; arc length at Rp − Rrp as in Eq. 3.2
        angles = np.array([teeth[k].value for k in range(1, design.nc + 1)]) / (design.Rp - design.Rrp)
    else:
        _missing(part, "has no cumulative pitch deviation: give Fp (disks file) or every tooth (per-tooth file)",
                 problems, "cumulative_pitch_deviation")
        return None
    return Disk(part.serial, da.value, np.asarray(angles, dtype=float))


def _crank(part: Part, design: Design, problems: Problems) -> float | None:
    ea = part.values.get(("eccentricity", None))
    dev = part.values.get(("eccentricity_deviation", None))
    if ea is not None and dev is not None:
        _missing(part, "gives both eccentricity and eccentricity_deviation: give one", problems, "eccentricity")
        return None
    return ea.value if ea is not None else design.e + dev.value
