"""Assemblies → reducers: which measured ring, pins, disk(s), crank and flange make each reducer.

Checks: reducer serials are unique; every referenced part was measured; each reducer lists
np pins (and, for assemblies, ``[assembly]`` disks N disks, N phases, a flange: see
:mod:`.assembly_geometry`); no physical part is in two reducers (or twice in one). The reducers come out sorted
by serial (``sample_index`` 0, 1, … in that order), so the order of files and rows does not
change the samples. Geometry: engine.geometry.geometry_from_measurements with the profile's
Rg = Rp + dRp, rg = Rrp + dRrp (the modification) and eg = e + D_A (DESIGN.md §2–3).
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from engine.geometry import (ARRAY_FIELDS, Design, GeometryError, Modification, ReducerGeometry,
                             geometry_from_measurements)

from engine.assembly import AssemblyGeometry

from .assembly_geometry import check_layout, complete, crank_eccentricity_mm, to_assembly
from .features import Layout
from .parts import PartSet
from .problems import Problems
from .source import AssemblyRow

#: engine geometry field -> assembly column to blame
BLAME = {
    "pin_x_mm": "ring_serial", "pin_y_mm": "ring_serial", "pin_radius_mm": "pin_serials",
    "profile_eg_mm": "disk_serial", "tooth_angle_rad": "disk_serial", "crank_eccentricity_mm": "crank_serial",
}


@dataclass(frozen=True)
class Reducers:
    rows: tuple[AssemblyRow, ...]  # sorted by reducer serial
    geometry: ReducerGeometry | AssemblyGeometry | None  # None when there were problems

    @property
    def serials(self) -> list[str]:
        return [r.reducer_serial for r in self.rows]


def check_assemblies(rows: list[AssemblyRow], parts: PartSet, design: Design, problems: Problems,
                     check_references: bool = True, layout: Layout = Layout(),
                     max_deviation_mm: float = 0.2) -> list[AssemblyRow]:
    """The assembly rows in serial order; every bad reference or count becomes a problem."""
    by_serial: dict = {}
    used: dict = {}  # (kind, serial) -> (reducer serial, row loc)
    for row in rows:
        if row.reducer_serial in by_serial:
            first = by_serial[row.reducer_serial].loc
            problems.add(row.at("reducer_serial"),
                         f"duplicated reducer serial {row.reducer_serial!r} (already at {first.file}, line {first.line})")
            continue
        by_serial[row.reducer_serial] = row
        if len(row.pin_serials) != design.np:
            problems.add(row.at("pin_serials"),
                         f"lists {len(row.pin_serials)} pin serials, expected np = nc + 1 = {design.np} (hole 1 first)")
        refs = [("ring", row.ring_serial, "ring_serial")] + [("disk", s, "disk_serial") for s in row.disk_serials]
        refs += [("crank", row.crank_serial, "crank_serial")]
        refs += [("pin", s, "pin_serials") for s in row.pin_serials]
        if row.flange_serial is not None:
            refs.append(("flange", row.flange_serial, "flange_serial"))
        for kind, serial, role in refs:
            if check_references and (kind, serial) not in parts.seen:
                problems.add(row.at(role), f"{kind} {serial!r} is in no {kind}s file")
            key = (kind, serial)
            if key in used:
                other, loc = used[key]
                where = "twice in this reducer" if other == row.reducer_serial else \
                    f"already in reducer {other!r} ({loc.file}, line {loc.line})"
                problems.add(row.at(role), f"{kind} {serial!r} is {where}: a part can be in one reducer only")
            else:
                used[key] = (row.reducer_serial, row.loc)
    ordered = [by_serial[s] for s in sorted(by_serial)]
    if layout.is_assembly or any(r.is_assembly for r in ordered):
        check_layout(ordered, parts, design, layout, max_deviation_mm, problems)
    return ordered


#: reducers checked by the engine at a time (its undercut check holds n × 4001 doubles per temporary)
CHUNK = 256


def reducer_geometry(rows: list[AssemblyRow], parts: PartSet, design: Design, modification: Modification,
                     problems: Problems, disk: int = 0) -> ReducerGeometry | None:
    """Geometry of the reducers (rows in order) with their disk ``disk`` (0-based); None (and problems) if
    the engine rejects one."""
    if not rows:
        return None
    chunks = [_chunk_geometry(rows[i:i + CHUNK], parts, design, modification, problems, disk)
              for i in range(0, len(rows), CHUNK)]
    if any(c is None for c in chunks):
        return None
    return ReducerGeometry(design.nc, *(np.ascontiguousarray(np.concatenate([getattr(c, f) for c in chunks]))
                                        for f in ARRAY_FIELDS))


def _arrays(rows: list[AssemblyRow], parts: PartSet, design: Design, modification: Modification, disk: int = 0) -> dict:
    rings = [parts.rings[r.ring_serial] for r in rows]
    disks = [parts.disks[r.disk_serials[disk]] for r in rows]
    n = len(rows)
    return dict(
        pin_x_mm=np.stack([g.pin_x_mm for g in rings]),
        pin_y_mm=np.stack([g.pin_y_mm for g in rings]),
        pin_radius_mm=np.array([[parts.pin_radius_mm[s] for s in r.pin_serials] for r in rows]),
        profile_Rg_mm=np.full(n, design.Rp + modification.dRp),
        profile_rg_mm=np.full(n, design.Rrp + modification.dRrp),
        profile_eg_mm=np.array([design.e + d.profile_form_deviation_mm for d in disks]),
        crank_eccentricity_mm=np.array([crank_eccentricity_mm(parts, r.crank_serial, disk) for r in rows]),
        tooth_angle_rad=np.stack([d.tooth_angle_rad for d in disks]),
    )


def _chunk_geometry(rows, parts, design, modification, problems, disk: int = 0) -> ReducerGeometry | None:
    arrays = _arrays(rows, parts, design, modification, disk)
    try:
        return geometry_from_measurements(design.nc, **arrays)
    except GeometryError:
        pass
    for i, row in enumerate(rows):  # name every reducer the engine rejects
        try:
            geometry_from_measurements(design.nc, **{k: v[i:i + 1] for k, v in arrays.items()})
        except GeometryError as exc:
            message = re.sub(r" \(reducer 1\)$", "", str(exc))  # the engine counts within the one checked
            which = f" disk {disk + 1}" if len(row.disk_serials) > 1 else ""
            problems.add(row.at(BLAME.get(exc.field, "reducer_serial")), f"reducer {row.reducer_serial}{which}: {message}")
    return None


def assemble(rows: list[AssemblyRow], parts: PartSet, design: Design, modification: Modification,
             problems: Problems, check_references: bool = True, layout: Layout = Layout(),
             max_deviation_mm: float = 0.2) -> Reducers:
    """Checked, sorted assemblies and (when nothing is wrong) their geometry: ``ReducerGeometry`` for
    one-disk reducers with the ideal output, ``AssemblyGeometry`` when ``layout.is_assembly``."""
    ordered = check_assemblies(rows, parts, design, problems, check_references, layout, max_deviation_mm)
    if problems:
        return Reducers(tuple(ordered), None)
    if any(not complete(r, parts, layout) for r in ordered):  # a part was invalid; its problem is reported
        return Reducers(tuple(ordered), None)
    if not layout.is_assembly:
        return Reducers(tuple(ordered), reducer_geometry(ordered, parts, design, modification, problems))
    disks = [reducer_geometry(ordered, parts, design, modification, problems, d) for d in range(layout.disks)]
    if problems or any(g is None for g in disks):
        return Reducers(tuple(ordered), None)
    return Reducers(tuple(ordered), to_assembly(ordered, disks, parts, design, layout))
