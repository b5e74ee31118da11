"""Error values read back from the geometry of assemblies (docs/assemblies.md, ``engine.errors.ASSEMBLY_ERRORS``).

The inverse of :func:`engine.assembly_batch.build_assemblies`, as :func:`engine.geometry.errors_from_geometry`
is for one disk: the pin ring as for one disk (A_Rrp, A_Rp and the tangential deviation ``Re_t``), per
disk D_A = eg − e, A_A = ea − e, Fp from the tooth angles (Eq. 3.2) and the eccentric phase error from
its offset beyond 2π(d−1)/N; output pins and holes from their centres' radial (− Rw) and tangential
(counter-clockwise) deviations and their radii (− rw, − rh).
"""
from __future__ import annotations

import numpy as np

from engine.assembly import AssemblyGeometry, OutputDesign
from engine.geometry import Design, ReducerGeometry, errors_from_geometry


def disk_geometry(g: AssemblyGeometry, d: int) -> ReducerGeometry:
    """Disk ``d`` (0-based) of every assembly of ``g`` as single-disk reducers on the shared pin ring."""
    return ReducerGeometry(g.nc, g.pin_x_mm, g.pin_y_mm, g.pin_radius_mm, g.profile_Rg_mm[:, d], g.profile_rg_mm[:, d],
                           g.profile_eg_mm[:, d], g.crank_eccentricity_mm[:, d],
                           np.ascontiguousarray(g.tooth_angle_rad[:, d]))


def nominal_output(g: AssemblyGeometry) -> OutputDesign:
    """The output mechanism's nominal dimensions when none is recorded: the medians of the parts."""
    return OutputDesign(g.nw, float(np.median(np.hypot(g.output_pin_x_mm, g.output_pin_y_mm))),
                        float(np.median(g.output_pin_radius_mm)), float(np.median(g.hole_radius_mm)))


def errors_from_assembly(g: AssemblyGeometry, design: Design, output: OutputDesign | None) -> dict[str, np.ndarray]:
    """Error values read back from the geometry of assemblies (measured parts, or any run)."""
    ring = errors_from_geometry(disk_geometry(g, 0), design)
    out = {k: ring[k] for k in ("A_Rrp", "A_Rp", "Re_t", "Re_r")}
    per_disk = [errors_from_geometry(disk_geometry(g, d), design) for d in range(g.disks)]
    for k in ("D_A", "Fp", "A_A"):
        out[k] = np.stack([p[k] for p in per_disk], axis=1)
    out["crank_phase_error_rad"] = g.crank_offset_rad - 2.0 * np.pi * np.arange(g.disks)[None, :] / g.disks
    if g.has_output:
        if output is None:  # no recorded nominal: the medians of the parts
            output = nominal_output(g)
        chi = output.angles_rad
        cos, sin = np.cos(chi), np.sin(chi)
        out["A_Rw"] = g.output_pin_x_mm * cos + g.output_pin_y_mm * sin - output.Rw
        out["A_Tw"] = -g.output_pin_x_mm * sin + g.output_pin_y_mm * cos
        out["A_rw"] = g.output_pin_radius_mm - output.rw
        out["A_Rh"] = g.hole_x_mm * cos + g.hole_y_mm * sin - output.Rw
        out["A_Th"] = -g.hole_x_mm * sin + g.hole_y_mm * cos
        out["A_rh"] = g.hole_radius_mm - output.rh
    return out
