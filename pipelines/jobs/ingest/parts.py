"""Measured parts from measurements: value checks, duplicates, completeness, part geometry.

Checks (each failure is a :class:`Problem` at the value's file, line and field):
* the index is in range (hole 1..np, tooth 1..nc); diameters and eccentricities are positive;
* every value lies within ``max_deviation_mm`` of its nominal (angles as arc length at Rp,
  diameters as radii) — a wrong unit, hole numbering or coordinate frame shows up here;
* no value is given twice (same part, feature and index), in one file or across files;
* a ring has all np holes in one form (x/y or radial/angular deviation); a disk has its
  profile-form deviation and either Fp or every tooth's cumulative pitch deviation; a crank
  has its eccentricity or its deviation (for several disks, per eccentric 1..N);
* assemblies (docs/assemblies.md): an output flange has all nw pins, a disk with holes all nw
  holes, each in one form (x/y or radial/tangential deviation) with its diameter.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from engine.geometry import Design, nominal_pin_angles, tooth_angles

from .features import INDEX_WORDS, Layout, Measurement, describe, deviation_mm, feature
from .problems import Loc, Problems

RING_FORMS = (("hole_x", "hole_y"), ("hole_radial_deviation", "hole_angular_deviation"))
#: output flange pins and disk holes: feature prefix -> word in messages
CIRCLE_PARTS = {"output_pin": "pins", "disk_hole": "holes"}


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


@dataclass(frozen=True)
class Circle:
    """Output pins of a flange or holes of a disk, m = 1..nw: centres and radii (mm)."""

    serial: str
    x_mm: np.ndarray  # (nw,)
    y_mm: np.ndarray
    radius_mm: np.ndarray


@dataclass
class PartSet:
    """Validated parts by kind: serial -> Ring | pin radius (mm) | Disk | crank eccentricity (mm) |
    per-eccentric eccentricities (mm, (k,)) | flange pins and disk holes (:class:`Circle`)."""

    rings: dict = field(default_factory=dict)
    pin_radius_mm: dict = field(default_factory=dict)
    disks: dict = field(default_factory=dict)
    crank_eccentricity_mm: dict = field(default_factory=dict)
    crank_eccentrics_mm: dict = field(default_factory=dict)
    flanges: dict = field(default_factory=dict)
    disk_holes: dict = field(default_factory=dict)
    #: serials of disks with hole values (valid or not)
    disks_with_holes: set = field(default_factory=set)
    #: (kind, serial) -> Loc of every part seen, valid or not (for assembly references)
    seen: dict = field(default_factory=dict)


def _index_range(kind: str, design: Design, layout: Layout) -> tuple[int, str]:
    """Highest number of an index kind and how the message explains it."""
    return {"hole": (design.np, " (np = nc + 1)"), "tooth": (design.nc, " (nc)"),
            "output_pin": (layout.nw, " (nw, [assembly])"), "disk_hole": (layout.nw, " (nw, [assembly])"),
            "eccentric": (layout.disks, " (one per disk, [assembly] disks)")}[kind]


def check_values(measurements: list[Measurement], design: Design, max_deviation_mm: float, problems: Problems,
                 layout: Layout = Layout()) -> list[Measurement]:
    """The measurements that pass the per-value checks; the others become problems."""
    good = []
    for m in measurements:
        if m.feature_index is not None:
            kind = feature(m.feature, True).index
            top, why = _index_range(kind, design, layout)
            what, whats = INDEX_WORDS[kind]
            if not 1 <= m.feature_index <= top:
                loc = Loc(m.loc.file, m.loc.line, m.index_field) if m.index_field else m.loc
                problems.add(loc, f"{what} {m.feature_index} does not exist: {whats} are numbered 1..{top}{why}")
                continue
        if feature(m.feature, m.feature_index is not None).positive and m.value <= 0:
            problems.add(m.loc, f"{m.feature.replace('_', ' ')} must be positive, got {m.value:g} {m.unit}")
            continue
        dev = deviation_mm(design, m, layout)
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
                problems: Problems, seen: dict | None = None, skip: set = frozenset(),
                layout: Layout = Layout()) -> PartSet:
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
    good = check_values(measurements, design, max_deviation_mm, problems, layout)
    out.disks_with_holes = {m.part_serial for m in measurements if m.feature.startswith("disk_hole_")}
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
            holes = _circle(part, "disk_hole", layout, problems) if serial in out.disks_with_holes else None
            disk = _disk(part, design, problems)
            if disk is not None and (holes is not None or serial not in out.disks_with_holes):
                out.disks[serial] = disk
                if holes is not None:
                    out.disk_holes[serial] = holes
        elif kind == "crank":
            ea = _crank(part, design, problems)
            if isinstance(ea, np.ndarray):
                out.crank_eccentrics_mm[serial] = ea
            elif ea is not None:
                out.crank_eccentricity_mm[serial] = ea
        elif kind == "flange":
            flange = _circle(part, "output_pin", layout, problems)
            if flange is not None:
                out.flanges[serial] = flange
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


def _crank(part: Part, design: Design, problems: Problems) -> float | np.ndarray | None:
    """The crank's eccentricity (mm), or the array of its eccentrics 1..k (crank eccentrics file)."""
    ea = part.values.get(("eccentricity", None))
    dev = part.values.get(("eccentricity_deviation", None))
    per = {(feat, i): m for (feat, i), m in part.values.items() if i is not None}
    if ea is not None and dev is not None:
        _missing(part, "gives both eccentricity and eccentricity_deviation: give one", problems, "eccentricity")
        return None
    if per and (ea is not None or dev is not None):
        _missing(part, "gives an eccentricity for the crank and per eccentric: give one", problems, "eccentric")
        return None
    if not per:
        return ea.value if ea is not None else design.e + dev.value
    forms = {feat for feat, _ in per}
    if len(forms) > 1:
        _missing(part, "mixes eccentricity and eccentricity_deviation eccentrics: give one form per crank",
                 problems, "eccentric")
        return None
    numbers = sorted({i for _, i in per})
    if numbers != list(range(1, len(numbers) + 1)):
        gaps = [k for k in range(1, numbers[-1] + 1) if k not in numbers]
        _missing(part, f"has eccentrics {', '.join(map(str, numbers))} (missing eccentric {', '.join(map(str, gaps))})",
                 problems, "eccentric")
        return None
    feat = forms.pop()
    values = np.array([per[(feat, k)].value for k in numbers])
    return values if feat == "eccentricity" else design.e + values


def _circle(part: Part, prefix: str, layout: Layout, problems: Problems) -> Circle | None:
    """Output pins (``prefix`` output_pin) or disk holes (disk_hole) m = 1..nw of a part.

    x/y in the part's frame, or the deviations of docs/assemblies.md: centre at radius Rw + radial
    deviation, shifted by the tangential deviation counter-clockwise along the tangent (as
    ``engine.assembly_batch.build_assemblies`` places them); radius = diameter / 2.
    """
    out, nw, what = layout.output, layout.nw, CIRCLE_PARTS[prefix]
    values = {(feat[len(prefix) + 1:], i): m for (feat, i), m in part.values.items() if feat.startswith(prefix + "_")}
    forms = [f for f in (("x", "y"), ("radial_deviation", "tangential_deviation")) if any(q in f for q, _ in values)]
    if len(forms) > 1:
        _missing(part, f"mixes x/y and radial/tangential deviation {what}; give one form per part", problems, what[:-1])
        return None
    numbers = {i for _, i in values}
    missing = [m for m in range(1, nw + 1) if m not in numbers]
    if missing:
        _missing(part, f"has {len(numbers)} {what}, expected nw = {nw} ([assembly]; missing {what[:-1]} "
                 f"{', '.join(map(str, missing))})", problems, what[:-1])
        return None
    need = (forms[0] if forms else ("x", "y")) + ("diameter",)
    incomplete = [(q, m) for m in range(1, nw + 1) for q in need if (q, m) not in values]
    if incomplete:
        listed = ", ".join(f"{what[:-1]} {m} {q}" for q, m in incomplete)
        _missing(part, f"missing {listed}", problems, incomplete[0][0])
        return None
    a, b, d = (np.array([values[(q, m)].value for m in range(1, nw + 1)]) for q in need)
    if need[0] == "x":
        x, y = a, b
    else:
        chi = out.angles_rad
        r = out.Rw + a
        x, y = r * np.cos(chi) - b * np.sin(chi), r * np.sin(chi) + b * np.cos(chi)
    return Circle(part.serial, x, y, d / 2.0)
