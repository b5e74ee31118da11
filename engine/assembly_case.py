"""The assembly parts of a case file: ``design.disks``, ``errors.disk`` and ``output`` (docs/assemblies.md).

```
"design": {"nc": 10, "Rp": 30, "Rrp": 3, "e": 1.1, "disks": 2},
"errors": {"A_Rrp": [...], ..., "disk": [{"D_A": 0.004, "Fp": 0.005, "A_A": 0.001,
                                          "crank_phase_error_rad": 0.0002}, {...}]},
  (a disk's measured per-tooth pitch: "tooth_pitch_deviation_mm": [nc numbers] in its errors.disk entry, Fp 0)
"output": {"nw": 8, "Rw": 18, "rw": 3, "rh": 4.12,
           "errors": {"A_Rw": [nw], "A_Tw": [nw], "A_rw": [nw], "A_Rh": [[nw], [nw]], "A_Th": ..., "A_rh": ...}}
```
Top-level ``errors.D_A`` / ``Fp`` / ``A_A`` stay valid for one disk; with ``errors.disk`` they must be absent.
Measured disk profiles: ``"profiles": [{"teeth": [...]}, null, ...]`` (N entries, null for a parametric
disk; a traced disk's D_A and Fp 0 or absent); one disk may give its trace as ``profile`` instead.
"""
from __future__ import annotations

from .case_parts import CASE_FIELDS, CaseFileError, _number, _profile
from .assembly import DISK_ERROR_NAMES, HOLE_ERROR_NAMES, OUTPUT_PIN_ERROR_NAMES, AssemblyGeometry, OutputDesign, assembly_from_errors
from .errors import ERRORS
from .geometry import GeometryError

OUTPUT_KEYS = {"nw", "Rw", "rw", "rh", "errors"}
#: a disk's per-tooth pitch in a case file (``errors`` of one disk, ``errors.disk[d]`` of an assembly): each
#: tooth's cumulative pitch deviation, tooth 1 first, mm as an arc at Rp − Rrp (what a CMM reports)
PITCH_KEY = "tooth_pitch_deviation_mm"


def tooth_pitch_rad(path, field: str, value, design, fp) -> "np.ndarray":
    """The tooth rotations (rad, nc) of a case file's per-tooth pitch ``value`` at ``field`` (errors raise
    ``CaseFileError`` naming it): nc numbers, no Fp beside them, each within 10 % of Rp − Rrp."""
    import numpy as np

    if not isinstance(value, list) or len(value) != design.nc:
        _fail(path, field, f"must be a list of {design.nc} numbers (one per tooth, tooth 1 first)")
    if fp:
        _fail(path, field, "give either the per-tooth pitch or Fp (its model), not both")
    arc = np.array([_number(path, f"{field}[{k + 1}]", x) for k, x in enumerate(value)])
    if np.any(np.abs(arc) > 0.1 * (design.Rp - design.Rrp)):
        _fail(path, field, "a tooth turned by more than 10 % of Rp − Rrp is no pitch deviation (mm expected)")
    return arc / (design.Rp - design.Rrp)


def with_disk_tooth_pitch(assembly: AssemblyGeometry, pitch_rad: list) -> AssemblyGeometry:
    """``assembly`` with disk d's teeth turned by ``pitch_rad[d]`` (rad, nc; None: as its Fp model made them)."""
    import dataclasses

    import numpy as np

    if all(p is None for p in pitch_rad):
        return assembly
    teeth = np.array(assembly.tooth_angle_rad, dtype=float, copy=True)
    for d, p in enumerate(pitch_rad):
        if p is not None:
            teeth[:, d, :] = p
    return dataclasses.replace(assembly, tooth_angle_rad=np.ascontiguousarray(teeth))


def _fail(path, field, message):

    raise CaseFileError(path, field, message)


def _numbers(path, field, value, count):

    if not isinstance(value, list):
        _fail(path, field, f"must be a list of {count} numbers")
    if len(value) != count:
        _fail(path, field, f"needs {count} entries, got {len(value)}")
    return [_number(path, f"{field}[{i + 1}]", x) for i, x in enumerate(value)]


def _check_offsets(path, field: str, values: dict, e: float) -> None:
    """The eccentricities e + A_A (the eccentric) and e + D_A (the profile's) must stay positive (a design
    with e <= 0 is refused by its own check)."""
    if not e > 0:
        return
    for k, what in (("A_A", "the eccentric's eccentricity e + A_A"), ("D_A", "the profile's eccentricity e + D_A")):
        v = values.get(k)
        if v is not None and e + v <= 0:
            _fail(path, f"{field}.{k}", f"{what} must be positive (e = {e:g} mm), got {k} = {v:.6g} mm")


def _disk_errors(path, errors_block: dict, disks: int, e: float | None = None, design=None) -> list[dict]:
    """Each disk's errors (``errors.disk``, or the top level's for every disk); with ``design``, a disk's
    per-tooth pitch as rotations under ``PITCH_KEY`` (rad)."""
    top = [k for k in DISK_ERROR_NAMES if k in ERRORS and errors_block.get(k) is not None]
    listed = errors_block.get("disk")
    if listed is None:
        if top and disks != 1:
            _fail(path, f"errors.{top[0]}", f"with design.disks = {disks} give it per disk in errors.disk")
        return [{k: errors_block.get(k) for k in top} for _ in range(disks)]
    if top:
        _fail(path, f"errors.{top[0]}", "give it in errors.disk (per disk), not at the top level as well")
    if not isinstance(listed, list) or len(listed) != disks:
        _fail(path, "errors.disk", f"must be a list of {disks} objects (design.disks), got "
              f"{len(listed) if isinstance(listed, list) else type(listed).__name__}")
    out = []
    for d, entry in enumerate(listed):
        field = f"errors.disk[{d + 1}]"
        if not isinstance(entry, dict):
            _fail(path, field, f"must be an object, got {type(entry).__name__}")
        unknown = set(entry) - set(DISK_ERROR_NAMES) - {PITCH_KEY}
        if unknown:
            _fail(path, f"{field}.{sorted(unknown)[0]}",
                  f"unknown key (allowed: {', '.join([*DISK_ERROR_NAMES, PITCH_KEY])})")
        out.append({k: _number(path, f"{field}.{k}", v) for k, v in entry.items() if v is not None and k != PITCH_KEY})
        if entry.get(PITCH_KEY) is not None and design is not None:
            out[-1][PITCH_KEY] = tooth_pitch_rad(path, f"{field}.{PITCH_KEY}", entry[PITCH_KEY], design,
                                                 out[-1].get("Fp"))
        if e is not None:
            _check_offsets(path, field, out[-1], e)
    return out


def _output(path, raw: dict, disks: int, reducer, modification=None):

    block = raw.get("output")
    if block is None:
        return None, None
    if not isinstance(block, dict):
        _fail(path, "output", f"must be an object, got {type(block).__name__}")
    unknown = set(block) - OUTPUT_KEYS
    if unknown:
        _fail(path, f"output.{sorted(unknown)[0]}", f"unknown key (allowed: {', '.join(sorted(OUTPUT_KEYS))})")
    for k in ("nw", "Rw", "rw", "rh"):
        if k not in block:
            _fail(path, f"output.{k}", "missing")
    nw = _number(path, "output.nw", block["nw"], integer=True)
    design = OutputDesign(nw, *(_number(path, f"output.{k}", block[k]) for k in ("Rw", "rw", "rh")))
    try:
        design.check(reducer, modification)
    except GeometryError as exc:
        _fail(path, exc.field, exc.message)
    errs = block.get("errors") or {}
    if not isinstance(errs, dict):
        _fail(path, "output.errors", f"must be an object, got {type(errs).__name__}")
    allowed = OUTPUT_PIN_ERROR_NAMES + HOLE_ERROR_NAMES
    unknown = set(errs) - set(allowed)
    if unknown:
        _fail(path, f"output.errors.{sorted(unknown)[0]}", f"unknown key (allowed: {', '.join(allowed)})")
    values = {}
    for k in OUTPUT_PIN_ERROR_NAMES:
        if errs.get(k) is not None:
            values[k] = _numbers(path, f"output.errors.{k}", errs[k], nw)
    for k in HOLE_ERROR_NAMES:
        v = errs.get(k)
        if v is None:
            continue
        if not isinstance(v, list) or len(v) != disks:
            _fail(path, f"output.errors.{k}", f"must be a list of {disks} lists (one per disk) of {nw} numbers")
        values[k] = [_numbers(path, f"output.errors.{k}[{d + 1}]", row, nw) for d, row in enumerate(v)]
    return design, values


def parse_assembly(path, raw: dict, design_block: dict, errors_block: dict, errors: dict, design, modification) -> AssemblyGeometry:
    """The validated assembly of a case file; errors raise ``CaseFileError`` naming the field."""

    disks = _number(path, "design.disks", design_block.get("disks", 1), integer=True)
    if disks < 1:
        _fail(path, "design.disks", f"must be an integer >= 1, got {disks}")
    disk_errors = _disk_errors(path, errors_block, disks, design.e, design)
    pitch = [d.pop(PITCH_KEY, None) for d in disk_errors]  # measured per-tooth pitch instead of the Fp model
    output, output_errors = _output(path, raw, disks, design, modification)
    pin_errors = {k: v for k, v in errors.items() if ERRORS[k].per_pin}
    try:
        return with_disk_tooth_pitch(assembly_from_errors(
            design, modification, disks=disks, disk_errors=disk_errors, output=output, output_errors=output_errors,
            **pin_errors), pitch).validate()
    except GeometryError as exc:
        _fail(path, CASE_FIELDS.get(exc.field, exc.field), exc.message)


def parse_profiles(path, raw: dict, errors_block: dict, disks: int, design, modification) -> tuple:
    """Per disk the measured profile of ``profiles`` (or, for one disk, ``profile``) or None."""

    listed, single = raw.get("profiles"), raw.get("profile")
    if listed is None and single is None:
        return (None,) * disks
    if single is not None:
        if listed is not None or disks != 1:
            _fail(path, "profile", f"with design.disks = {disks} give each disk's trace in profiles "
                  "(a list of one object per disk, null for a parametric disk)")
        listed = [single]
    if not isinstance(listed, list) or len(listed) != disks:
        _fail(path, "profiles", f"must be a list of {disks} entries (design.disks; null for a parametric disk), "
              f"got {len(listed) if isinstance(listed, list) else type(listed).__name__}")
    per_disk = errors_block.get("disk")
    out = []
    for d, block in enumerate(listed):
        if block is None:
            out.append(None)
            continue
        key = "profile" if single is not None else f"profiles[{d + 1}]"
        if per_disk is None:
            errs, field = {k: errors_block.get(k) for k in ("D_A", "Fp")}, "errors"
        else:
            errs, field = per_disk[d], f"errors.disk[{d + 1}]"
            if isinstance(errs, dict) and errs.get(PITCH_KEY) is not None:
                _fail(path, f"{field}.{PITCH_KEY}", "a traced disk's profile holds its own pitch: give one or the other")
        out.append(_profile(path, {key: block}, design, modification, errs, key, field))
    return tuple(out)
