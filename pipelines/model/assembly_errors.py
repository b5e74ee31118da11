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
from engine.geometry import Design, ReducerGeometry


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
    """Error values read back from the geometry of assemblies (measured parts, or any run):
    :func:`engine.assembly.errors_from_assemblies`, against the medians of the parts where no nominal
    output was recorded."""
    from engine.assembly import errors_from_assemblies

    if g.has_output and output is None:  # no recorded nominal: the medians of the parts
        output = nominal_output(g)
    return errors_from_assemblies(g, design, output)
