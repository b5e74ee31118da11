"""AQDEF characteristics → cyclo measurements, by the naming convention of docs/inspection-format.md.

A characteristic's name is its description K2002 (else its number K2001), compared in lower
case with spaces and '-' read as '_'. Names that follow none of the patterns below are ignored
(and listed); the others must all belong to one part kind. The part serial is K0014 of each
value record; the unit K2142 is required and checked.
"""
from __future__ import annotations

import re

from .aqdef import AqdefFile, read_aqdef
from .features import Measurement, feature
from .problems import Loc
from .source import ParsedFile, number_problem, parse_number, parse_timestamp, serial_problem
from .units import CANONICAL, check_unit, normalise_unit, to_canonical

#: (pattern, part kind, feature, has index)
PATTERNS = (
    (re.compile(r"hole_0*([0-9]+)_x"), "ring", "hole_x"),
    (re.compile(r"hole_0*([0-9]+)_y"), "ring", "hole_y"),
    (re.compile(r"hole_0*([0-9]+)_radial_deviation"), "ring", "hole_radial_deviation"),
    (re.compile(r"hole_0*([0-9]+)_angular_deviation"), "ring", "hole_angular_deviation"),
    (re.compile(r"(?:pin_)?diameter"), "pin", "pin_diameter"),
    (re.compile(r"profile_form_deviation"), "disk", "profile_form_deviation"),
    (re.compile(r"cumulative_pitch_deviation"), "disk", "cumulative_pitch_deviation"),
    (re.compile(r"tooth_0*([0-9]+)_cumulative_pitch_deviation"), "disk", "cumulative_pitch_deviation"),
    (re.compile(r"(?:crank_)?eccentricity"), "crank", "eccentricity"),
    (re.compile(r"(?:crank_)?eccentricity_deviation"), "crank", "eccentricity_deviation"),
    (re.compile(r"(?:crank_)?eccentric_0*([0-9]+)_eccentricity"), "crank", "eccentricity"),
    (re.compile(r"(?:crank_)?eccentric_0*([0-9]+)_eccentricity_deviation"), "crank", "eccentricity_deviation"),
    *((re.compile(rf"(?:output_)?pin_0*([0-9]+)_{q}"), "flange", f"output_pin_{q}")
      for q in ("x", "y", "radial_deviation", "tangential_deviation", "diameter")),
    *((re.compile(rf"disk_hole_0*([0-9]+)_{q}"), "disk", f"disk_hole_{q}")
      for q in ("x", "y", "radial_deviation", "tangential_deviation", "diameter")),
)
TABLE_OF_KIND = {"ring": "rings", "pin": "pins", "disk": "disks", "crank": "cranks", "flange": "flange_pins"}


def characteristic_name(text: str | None) -> str:
    return re.sub(r"[\s\-]+", "_", (text or "").strip().lower())


def match(name: str):
    """(part kind, feature, index or None) for a conventional name, else None."""
    for pattern, kind, feat in PATTERNS:
        m = pattern.fullmatch(name)
        if m:
            return kind, feat, int(m.group(1)) if m.groups() else None
    return None


def read_aqdef_file(sources: list[tuple[str, bytes]], sha256: str = "") -> ParsedFile:
    """Parse an AQDEF file (or .dfd + .dfx pair) into measurements; problems are collected."""
    aq: AqdefFile = read_aqdef(sources)
    out = ParsedFile(path=" + ".join(aq.paths), sha256=sha256, format="aqdef")
    out.problems.extend(aq.problems)
    p = out.problems
    first = aq.paths[0]
    used, kinds = _characteristics(aq, out)
    if not used:
        p.add(Loc(first), "no characteristic follows the naming convention (docs/inspection-format.md)"
              " — nothing to ingest")
        out.incomplete = True
        return out
    if len(kinds) > 1:
        listed = ", ".join(f"{k} (characteristic {i})" for k, i in kinds.items())
        p.add(Loc(first), f"characteristics of several part kinds in one file: {listed}; one part kind per file")
        out.incomplete = True
        return out
    kind = next(iter(kinds))
    out.table = TABLE_OF_KIND[kind]
    for r in aq.records:
        _read_record(r, kind, used, out)
    return out


def _characteristics(aq: AqdefFile, out: ParsedFile) -> tuple[dict, dict]:
    """Characteristics that follow the naming convention: index -> (kind, feature, index, unit, name),
    and part kind -> first characteristic of it; the others are listed in ``out.ignored``."""
    p, first = out.problems, aq.paths[0]
    used = {}  # char index -> (kind, feature, index, unit, name)
    kinds = {}
    for i, c in sorted(aq.characteristics.items()):
        hit, name = None, None
        for key in ("K2002", "K2001"):
            name = characteristic_name(c.text(key))
            hit = match(name) if name else None
            if hit:
                break
        if hit is None:
            out.ignored.append(f"characteristic {i} ({c.text('K2001') or ''} {c.text('K2002') or ''})".replace("  ", " ").strip())
            continue
        kind, feat, index = hit
        f = feature(feat, indexed=index is not None)
        unit_field = c.fields.get("K2142")
        if unit_field is None or not unit_field.text:
            p.add(Loc(first, c.loc.line, f"K2142/{i}"), f"characteristic {i} ({name}) states no unit (K2142/{i})")
            unit = None
        else:
            unit = normalise_unit(unit_field.text)
            msg = check_unit(unit, f.dimension)
            if msg:
                p.add(unit_field.loc, f"characteristic {i} ({name}): {msg}")
                unit = None
        used[i] = (kind, f, index, unit, name)
        kinds.setdefault(kind, i)
    return used, kinds


def _read_record(r, kind: str, used: dict, out: ParsedFile) -> None:
    """The measurements of one value record (one part) into ``out``; problems are collected."""
    p = out.problems
    serials = {}
    for i in used:
        f = r.get("K0014", i)
        if f is not None:
            serials.setdefault(f.text, f)
    if not serials:
        p.add(r.loc, "value record without a part ident (K0014): every measured part needs its serial number")
        return
    if len(serials) > 1:
        p.add(r.loc, f"value record with several part idents (K0014): {', '.join(sorted(serials))}")
        return
    serial, sf = next(iter(serials.items()))
    msg = serial_problem(serial)
    if msg:
        p.add(sf.loc, msg)
        return
    out.serials.append((kind, serial, r.loc))
    for i, (kind_, f, index, unit, name) in used.items():
        vf = r.get("K0001", i) if ("K0001", i) in r.fields else None
        if vf is None:
            continue  # not measured in this record: completeness is checked per part
        value = parse_number(vf.text)
        loc = Loc(vf.loc.file, vf.loc.line, f"{vf.loc.field} ({name})")
        if value is None:
            p.add(loc, number_problem(vf.text))
            out.flawed.add((kind, serial))
            continue
        measured_at = None
        tf = r.get("K0004", i)
        if tf is not None and tf.text:
            measured_at = parse_timestamp(tf.text)
            if measured_at is None:
                p.add(tf.loc, f"must be a date and time (dd.mm.yyyy/hh:mm:ss or ISO 8601), got {tf.text!r}")
                out.flawed.add((kind, serial))
        if unit is None:
            continue
        out.measurements.append(Measurement(
            kind, serial, f.name, index, to_canonical(value, unit, f.dimension), CANONICAL[f.dimension], loc, measured_at,
        ))
