"""The pieces of a case file that every section's parser uses: the error type, numbers, blocks and the
measured profile block (engine/casefile.py: the single disk; engine/assembly_case.py: the assembly parts).
"""
from __future__ import annotations

import math

from .geometry import Design, Modification
from .measured_profile import MeasuredProfile, ProfileError, measured_profile

#: the case-file field behind each physical-geometry field the engine's validation may name
CASE_FIELDS = {
    "pin_x_mm": "errors.A_Rp", "pin_y_mm": "errors.A_Rp", "pin_radius_mm": "errors.A_Rrp",
    "profile_Rg_mm": "modification.dRp", "profile_rg_mm": "modification.dRrp", "profile_eg_mm": "errors.D_A",
    "crank_eccentricity_mm": "errors.A_A", "tooth_angle_rad": "errors.Fp",
}


class CaseFileError(ValueError):
    def __init__(self, path, field: str, message: str):
        super().__init__(f"{path}: {field}: {message}")
        self.path, self.field, self.message = str(path), field, message



def _number(path, field, value, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CaseFileError(path, field, f"must be a number, got {value!r}")
    if not math.isfinite(value):
        raise CaseFileError(path, field, f"must be finite, got {value!r}")
    if integer and int(value) != value:
        raise CaseFileError(path, field, f"must be an integer, got {value!r}")
    return int(value) if integer else float(value)


def _block(path, raw, key, allowed, required=()):
    block = raw.get(key)
    if block is None:
        block = {}
    if not isinstance(block, dict):
        raise CaseFileError(path, key, f"must be an object, got {type(block).__name__}")
    unknown = set(block) - set(allowed)
    if unknown:
        raise CaseFileError(path, f"{key}.{sorted(unknown)[0]}", f"unknown key (allowed: {', '.join(sorted(allowed))})")
    for r in required:
        if r not in block:
            raise CaseFileError(path, f"{key}.{r}", "missing")
    return block


def _profile(path, raw: dict, design: Design, modification: Modification, errors: dict, key: str = "profile",
             errors_field: str = "errors", registered: bool = False) -> MeasuredProfile:
    """The ``profile`` block (DESIGN.md §8): ``{"teeth": [[[x_mm, y_mm], ...], ...]}``, nc lists.

    ``raw[key]`` is the block, named ``key`` in messages (``profiles[2]`` for an assembly's disk 2);
    ``errors`` the disk's errors, ``errors_field`` their name (``errors.disk[2]``); ``registered``: the
    splines in the trace's registered frame (a single disk with the ideal output, whose angle is arbitrary).
    """
    block = _block(path, raw, key, {"teeth"}, required=("teeth",))
    for name in ("D_A", "Fp"):
        if errors.get(name):
            raise CaseFileError(path, f"{errors_field}.{name}", f"must be 0 or absent with {key}.teeth (the measured "
                                "profile holds the form and pitch deviations)")
    teeth = block["teeth"]
    if not isinstance(teeth, list):
        raise CaseFileError(path, f"{key}.teeth", f"must be a list of {design.nc} lists of [x_mm, y_mm] points")
    for k, tooth in enumerate(teeth):
        if not isinstance(tooth, list) or not all(
                isinstance(p, list) and len(p) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                            for v in p) for p in tooth):
            raise CaseFileError(path, f"{key}.teeth[{k + 1}]", "must be a list of [x_mm, y_mm] number pairs")
    try:
        return measured_profile(teeth, design, modification, registered=registered)
    except ProfileError as exc:
        field = exc.field.replace("profile.", f"{key}.", 1) if exc.field.startswith("profile.") else exc.field
        raise CaseFileError(path, field, exc.message) from None
