"""Sweeps of assemblies (docs/assemblies.md): base errors as arrays, the points' geometry, the one-disk twin.

A sweep whose base case has ``design.disks``, ``errors.disk`` or an ``output`` section is an
assembly sweep: its points are :class:`engine.assembly.AssemblyGeometry` built by
:func:`engine.assembly_batch.build_assemblies` and evaluated by
:func:`engine.assembly_batch.evaluate_assemblies` (grid maxima), exactly what ``cyclo analyze`` of
each point's case file gives.

The *one-disk twin* of an assembly sweep (``compare_one_disk = true``) sweeps the same parameters
over the same values on disk 1 alone — its D_A, Fp, A_A and eccentric phase, its holes, the same
pin ring and the same output pins — so that each slope of the assembly can be set beside the slope
of the same error on a reducer with one disk (``queries/sensitivity_one_disk.sql``).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from engine.assembly import AssemblyGeometry, OutputDesign
from engine.assembly_batch import build_assemblies
from engine.errors import ASSEMBLY_ERRORS
from engine.geometry import Design, Modification

#: one-disk twins are named ``<sweep><TWIN_SUFFIX>``
TWIN_SUFFIX = "-one-disk"


@dataclass(frozen=True)
class AssemblyBase:
    """The assembly of a sweep's base case: disk count, output mechanism and every error as an array.

    ``errors`` holds one reducer's values in the shapes of :func:`engine.assembly_batch.build_assemblies`
    without the leading reducer axis: pin ring (np,), per disk (N,), output pin (nw,), hole (N, nw).
    """

    disks: int
    output: OutputDesign | None
    errors: dict

    @property
    def nw(self) -> int:
        return 0 if self.output is None else int(self.output.nw)

    def one_disk(self) -> "AssemblyBase":
        """Disk 1 alone: its own errors and holes, the same pin ring and output pins."""
        errors = {}
        for name, v in self.errors.items():
            scope = ASSEMBLY_ERRORS[name].scope
            errors[name] = v[:1].copy() if scope in ("disk", "hole") else v.copy()
        return AssemblyBase(1, self.output, errors)

    def case_blocks(self) -> dict:
        """``errors.disk`` and ``output`` of a case file with these values (design.disks is ``disks``)."""
        disk = [{k: float(self.errors[k][d]) for k in ("D_A", "Fp", "A_A", "crank_phase_error_rad")}
                for d in range(self.disks)]
        out = {}
        if self.output is not None:
            o = self.output
            out = {"output": {"nw": o.nw, "Rw": o.Rw, "rw": o.rw, "rh": o.rh,
                              "errors": {k: self.errors[k].tolist() for k in
                                         ("A_Rw", "A_Tw", "A_rw", "A_Rh", "A_Th", "A_rh")}}}
        return {"disk": disk, **out}


def is_assembly_case(raw: dict) -> bool:
    """Whether a case dict describes an assembly (the rule of ``engine.casefile.parse_case``)."""
    design = raw.get("design") or {}
    return design.get("disks", 1) != 1 or "disk" in (raw.get("errors") or {}) or raw.get("output") is not None


def assembly_base(raw: dict, case) -> AssemblyBase | None:
    """The :class:`AssemblyBase` of a case dict already validated by ``parse_case`` (None: one disk)."""
    if not is_assembly_case(raw):
        return None
    design = case.design
    disks = int((raw.get("design") or {}).get("disks", 1))
    block = raw.get("errors") or {}
    listed = block.get("disk") or [{k: block.get(k) for k in ("D_A", "Fp", "A_A")}] * disks
    errors = {k: np.zeros(design.np) if case.errors.get(k) is None else np.asarray(case.errors[k], float)
              for k, s in ASSEMBLY_ERRORS.items() if s.per_pin}
    for k in ("D_A", "Fp", "A_A", "crank_phase_error_rad"):
        errors[k] = np.array([float(d.get(k) or 0.0) for d in listed])
    output = None
    o = raw.get("output")
    if o is not None:
        output = OutputDesign(int(o["nw"]), float(o["Rw"]), float(o["rw"]), float(o["rh"]))
        oe = o.get("errors") or {}
        for k in ("A_Rw", "A_Tw", "A_rw"):
            errors[k] = np.zeros(output.nw) if oe.get(k) is None else np.asarray(oe[k], float)
        for k in ("A_Rh", "A_Th", "A_rh"):
            errors[k] = np.zeros((disks, output.nw)) if oe.get(k) is None else np.asarray(oe[k], float)
    return AssemblyBase(disks, output, errors)


def point_arrays(base: AssemblyBase, n: int) -> dict[str, np.ndarray]:
    """Every error of ``base`` repeated for ``n`` points (leading axis n), to be set by the axes."""
    return {k: np.repeat(v[None], n, axis=0) for k, v in base.errors.items()}


def build_points(design: Design, dRp: np.ndarray, dRrp: np.ndarray, base: AssemblyBase,
                 arrays: dict[str, np.ndarray]) -> AssemblyGeometry:
    """Geometry of the points (one per row of ``arrays``); the modification may change from point to point."""
    n = dRp.shape[0]
    pairs = np.stack([dRp, dRrp], axis=1)
    keys, inverse = np.unique(pairs, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    parts, order = [], []
    for k, (a, b) in enumerate(keys):
        idx = np.flatnonzero(inverse == k)
        parts.append(build_assemblies(design, Modification(float(a), float(b)), base.disks, base.output,
                                      {name: v[idx] for name, v in arrays.items()}, n=idx.size))
        order.append(idx)
    if len(parts) == 1:
        return parts[0]
    return take(concat(parts), np.argsort(np.concatenate(order)))


def _array_fields(g: AssemblyGeometry) -> list[str]:
    return [f.name for f in dataclasses.fields(g) if isinstance(getattr(g, f.name), np.ndarray)]


def take(g: AssemblyGeometry, index) -> AssemblyGeometry:
    """The assemblies ``index`` (a slice or integer array) of ``g``."""
    return dataclasses.replace(g, **{f: np.ascontiguousarray(getattr(g, f)[index]) for f in _array_fields(g)})


def concat(parts: list[AssemblyGeometry]) -> AssemblyGeometry:
    """The assemblies of ``parts`` one after the other (same disks and output pins)."""
    return dataclasses.replace(parts[0], **{f: np.concatenate([getattr(p, f) for p in parts])
                                            for f in _array_fields(parts[0])})
