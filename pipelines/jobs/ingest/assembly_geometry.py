"""Measured assemblies (N disks, output flange) → ``engine.assembly.AssemblyGeometry`` (docs/assemblies.md).

Disk d of a reducer (d = 1..N, the order of its ``disk_serials``) is the measured disk on the shared
measured pin ring, with the eccentricity of the crank's eccentric d; its eccentric sits at
2π(d−1)/N + ε_d (ε_d from the assembly row's phases), its interval is shifted by ε_d/nc. Output pins
are the flange's pins (flange frame), the holes each disk's (its hole frame), both measured.
"""
from __future__ import annotations

import math

import numpy as np

from engine.assembly import AssemblyGeometry
from engine.geometry import Design, ReducerGeometry

from .features import Layout
from .parts import PartSet
from .problems import Problems
from .source import AssemblyRow


def phase_errors_rad(row: AssemblyRow, layout: Layout) -> np.ndarray:
    """ε_d (rad, (N,)) of a row: the phase deviations, or the measured eccentric angles less their
    nominal 2π(d−1)/N, wrapped to [−π, π); zeros without a phase column."""
    n = layout.disks
    if row.phases is None:
        return np.zeros(n)
    form, values_deg = row.phases
    eps = np.radians(np.asarray(values_deg, dtype=float))
    if form == "eccentric_phase":
        eps = eps - 2.0 * np.pi * np.arange(len(eps)) / n
        eps = (eps + np.pi) % (2.0 * np.pi) - np.pi
    return eps


def _once_per_file(rows: list[AssemblyRow], test, role: str, message: str, problems: Problems) -> None:
    """One problem at the first line of each file with a row where ``test(row)``."""
    first: dict = {}
    for row in rows:
        if test(row) and (row.loc.file not in first or row.loc.line < first[row.loc.file].loc.line):
            first[row.loc.file] = row
    for row in first.values():
        problems.add(row.at(role), message)


def check_layout(rows: list[AssemblyRow], parts: PartSet, design: Design, layout: Layout, max_deviation_mm: float,
                 problems: Problems) -> None:
    """Counts of the assembly rows against ``[assembly]``: N disks, N phases, a flange with an output
    mechanism (and none without), cranks with N eccentrics; phases within ``max_deviation_mm`` as arc
    length at e."""
    n, output = layout.disks, layout.output
    if output is not None:
        _once_per_file(rows, lambda r: r.flange_serial is None, "flange_serial",
                       f"no flange_serial column: [assembly] nw = {layout.nw} output pins need each reducer's output "
                       "flange", problems)
    else:
        _once_per_file(rows, lambda r: r.flange_serial is not None, "flange_serial",
                       "output flanges given, but the config has no output-pin mechanism: set [assembly] nw, Rw, rw, rh",
                       problems)
    if n > 1:
        _once_per_file(rows, lambda r: r.phases is None, "phase_deviations_<unit>",
                       f"no eccentric phases: [assembly] disks = {n} needs a column phase_deviations_<unit> (ε_d) or "
                       "eccentric_phases_<unit> (one angle per disk, separated by ';')", problems)
    for row in rows:
        if len(row.disk_serials) != n:
            problems.add(row.at("disk_serial"), f"lists {len(row.disk_serials)} disk serial"
                         f"{'s' if len(row.disk_serials) != 1 else ''}, expected [assembly] disks = {n} (disk 1 first)")
        if row.phases is None or row.phases[1] is None:
            pass
        elif len(row.phases[1]) != n:
            problems.add(row.at("phases"), f"lists {len(row.phases[1])} phases, expected [assembly] disks = {n} "
                         "(eccentric 1 first)")
        else:
            for d, eps in enumerate(phase_errors_rad(row, layout), start=1):
                arc = abs(eps) * design.e
                if arc > max_deviation_mm:
                    problems.add(row.at("phases"), f"eccentric {d}: phase deviation {math.degrees(eps):.6g} deg is "
                                 f"{arc:.4g} mm of arc at e, more than --max-deviation-mm {max_deviation_mm:g}: check "
                                 "the unit and the eccentrics' order")
        count = len(parts.crank_eccentrics_mm.get(row.crank_serial, ())) or \
            (1 if row.crank_serial in parts.crank_eccentricity_mm else None)
        if count is not None and count != n:
            problems.add(row.at("crank_serial"), f"crank {row.crank_serial!r} has {count} eccentric"
                         f"{'s' if count != 1 else ''}, the reducer has [assembly] disks = {n}: give each eccentric's "
                         "eccentricity (crank_serial, eccentric, eccentricity_<unit>)")
        if output is not None:
            for d, s in enumerate(row.disk_serials, start=1):
                if s in parts.disks and s not in parts.disks_with_holes:
                    problems.add(row.at("disk_serial"), f"disk {s!r} (disk {d}) has no holes: give its nw = {layout.nw} "
                                 "holes (disk_serial, hole, ...)")


def crank_eccentricity_mm(parts: PartSet, serial: str, d: int) -> float:
    """Eccentricity of eccentric d (0-based) of crank ``serial``."""
    per = parts.crank_eccentrics_mm.get(serial)
    return float(per[d]) if per is not None else parts.crank_eccentricity_mm[serial]


def complete(row: AssemblyRow, parts: PartSet, layout: Layout) -> bool:
    """Whether every part of ``row`` is valid (a part's own problem is reported where it is)."""
    ok = row.ring_serial in parts.rings and all(s in parts.pin_radius_mm for s in row.pin_serials)
    ok = ok and all(s in parts.disks for s in row.disk_serials)
    ok = ok and (row.crank_serial in parts.crank_eccentrics_mm or row.crank_serial in parts.crank_eccentricity_mm)
    if layout.output is not None:
        ok = ok and row.flange_serial in parts.flanges and all(s in parts.disk_holes for s in row.disk_serials)
    return ok


def to_assembly(rows: list[AssemblyRow], disks: list[ReducerGeometry], parts: PartSet, design: Design,
                layout: Layout) -> AssemblyGeometry:
    """The assemblies of ``rows`` (in order) from each disk position's checked single-disk geometry."""
    def stack(field):
        return np.ascontiguousarray(np.stack([getattr(g, field) for g in disks], axis=1))

    eps = np.array([phase_errors_rad(r, layout) for r in rows]).reshape(len(rows), layout.disks)
    out = {}
    if layout.output is not None:
        flanges = [parts.flanges[r.flange_serial] for r in rows]
        holes = [[parts.disk_holes[s] for s in r.disk_serials] for r in rows]
        c = np.ascontiguousarray
        out = dict(output_pin_x_mm=c([f.x_mm for f in flanges]), output_pin_y_mm=c([f.y_mm for f in flanges]),
                   output_pin_radius_mm=c([f.radius_mm for f in flanges]),
                   hole_x_mm=c([[h.x_mm for h in hs] for hs in holes]),
                   hole_y_mm=c([[h.y_mm for h in hs] for hs in holes]),
                   hole_radius_mm=c([[h.radius_mm for h in hs] for hs in holes]))
    first = disks[0]
    return AssemblyGeometry(
        nc=design.nc, disks=layout.disks, pin_x_mm=first.pin_x_mm, pin_y_mm=first.pin_y_mm,
        pin_radius_mm=first.pin_radius_mm, profile_Rg_mm=stack("profile_Rg_mm"), profile_rg_mm=stack("profile_rg_mm"),
        profile_eg_mm=stack("profile_eg_mm"), crank_eccentricity_mm=stack("crank_eccentricity_mm"),
        tooth_angle_rad=stack("tooth_angle_rad"),
        crank_offset_rad=np.ascontiguousarray(2.0 * np.pi * np.arange(layout.disks)[None, :] / layout.disks + eps),
        output_shift_rad=np.ascontiguousarray(eps / design.nc), **out)
