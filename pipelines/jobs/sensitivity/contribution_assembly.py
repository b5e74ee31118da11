"""The errors of a Monte Carlo run of assemblies, as feature groups of :mod:`.contribution`.

Groups (docs/assemblies.md, ``engine.errors.ASSEMBLY_ERRORS``): the pin ring's errors as for one
disk (A_Rrp, A_Rp, Re), each disk's D_A, Fp, A_A and eccentric phase error as its own group
(``D_A[disk 2]``; no suffix for one disk), the output pins' A_Rw, A_Tw, A_rw and each disk's hole
errors (``A_Th[disk 1]``). Output pins and holes enter by four statistics of their nw values that do
not depend on the numbering (:func:`item_statistics`: mean, standard deviation, smallest, largest — the
play is set by the tightest pin in its hole), fewer than the pin ring's ten, so that a run of a few
hundred samples can still fit every group.

Error values: for a ``sample`` run the draws are regenerated from its seed and recorded zones
(``pipelines.model.assembly_sampling``, common random numbers) and kept when they rebuild the stored
geometry; otherwise they are read back from the geometry: per disk D_A = eg − e, A_A = ea − e, Fp
from the tooth angles, the phase error from the eccentric's offset beyond 2π(d−1)/N; output pins and
holes from their centres' radial (− Rw) and tangential deviations and their radii (− rw, − rh).
"""
from __future__ import annotations

import numpy as np

from engine.assembly import AssemblyGeometry, OutputDesign
from engine.assembly_batch import build_assemblies
from engine.errors import ASSEMBLY_ERRORS
from engine.geometry import Design, Modification
from pipelines.model.assembly_sampling import assembly_standard_draws

CHECKED_FIELDS = ("pin_x_mm", "pin_y_mm", "pin_radius_mm", "profile_eg_mm", "crank_eccentricity_mm",
                  "tooth_angle_rad", "crank_offset_rad", "output_pin_x_mm", "output_pin_y_mm", "output_pin_radius_mm",
                  "hole_x_mm", "hole_y_mm", "hole_radius_mm")


def run_assembly(config: dict) -> tuple[int, OutputDesign | None, dict]:
    """(disks, output mechanism, zone per error) of a sample run's recorded config."""
    from pipelines.settings.config import load_config

    c = load_config(base=config)
    return c.assembly.disks, c.assembly.output(), {**c.tolerances.engine().as_dict(), **c.assembly.zones()}


def assembly_errors_from_draws(info: dict, sample_index: np.ndarray, g: AssemblyGeometry, design: Design,
                      modification: Modification) -> dict[str, np.ndarray] | None:
    """The exact sampled errors of an assembly ``sample`` run, or None if they do not rebuild ``g``."""
    config = (info.get("parameters") or {}).get("config")
    if info.get("kind") != "sample" or info.get("seed") is None or not config:
        return None
    disks, output, zones = run_assembly(config)
    if disks != g.disks or (0 if output is None else output.nw) != g.nw:
        return None
    lo, hi = int(sample_index.min()), int(sample_index.max())
    draws = assembly_standard_draws(int(info["seed"]), lo, hi - lo + 1, design.np, disks, g.nw)
    e = {k: ASSEMBLY_ERRORS[k].scale(v[sample_index - lo], zones.get(k, ASSEMBLY_ERRORS[k].default_zone_mm))
         for k, v in draws.items()}
    check = build_assemblies(design, modification, disks, output, e, n=g.n)
    for f in CHECKED_FIELDS:
        a, b = getattr(check, f), getattr(g, f)
        if (a is None) != (b is None) or (a is not None and not np.allclose(a, b, rtol=0, atol=1e-9)):
            return None
    out = {k: v for k, v in e.items() if k not in ("Re", "Re_theta")}
    out["Re_t"], out["Re_r"] = e["Re"] * np.cos(e["Re_theta"]), -e["Re"] * np.sin(e["Re_theta"])
    return out


def item_statistics(a: np.ndarray) -> np.ndarray:
    """(n, 4) mean, standard deviation, smallest and largest of per-output-pin or per-hole values (n, nw)."""
    return np.column_stack([a.mean(1), a.std(1), a.min(1), a.max(1)])


def group_name(name: str, disk: int | None, disks: int) -> str:
    """``D_A`` for one disk, ``D_A[disk 2]`` for disk 2 of several."""
    return name if disk is None or disks == 1 else f"{name}[disk {disk}]"


def assembly_features(errors: dict[str, np.ndarray], disks: int, pin_statistics, scalar_basis) -> tuple[dict, dict]:
    """(feature groups, description per group) of an assembly run's errors."""
    features, descriptions = {}, {}
    for name, spec in ASSEMBLY_ERRORS.items():
        if not spec.has_zone:
            continue
        if spec.per_pin:
            parts = [errors[name]] if name in errors else [errors[name + "_t"], errors[name + "_r"]]
            features[name] = np.hstack([pin_statistics(p) for p in parts])
            descriptions[name] = spec.description + " (per pin)"
        elif spec.scope == "output_pin":
            if name in errors:
                features[name] = item_statistics(errors[name])
                descriptions[name] = spec.description + " (per output pin)"
        else:
            if name not in errors:
                continue
            for d in range(disks):
                g = group_name(name, d + 1, disks)
                v = errors[name][:, d]
                features[g] = scalar_basis(v) if spec.scope == "disk" else item_statistics(v)
                descriptions[g] = spec.description + (f" (disk {d + 1})" if spec.scope == "disk"
                                                      else f" (per hole of disk {d + 1})")
    return features, descriptions
