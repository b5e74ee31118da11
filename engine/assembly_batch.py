"""Many assemblies at once: geometry from error arrays and per-assembly summaries (Monte Carlo).

Error arrays carry a leading reducer axis: pin-ring errors (n, np), disk errors (n, N), output pin
errors (n, nw), hole errors (n, N, nw) — the scopes of :data:`engine.errors.ASSEMBLY_ERRORS`.
"""
from __future__ import annotations

import numpy as np

from .analysis import RAD_TO_ARCSEC, SOLVERS
from .assembly import AssemblyGeometry, OutputDesign
from .errors import ASSEMBLY_ERRORS
from .geometry import Design, Modification, geometry_from_errors

SUMMARY_COLUMNS = ("max_ke_arcsec", "max_backlash_arcsec", "n_interfering_angles", "n_hole_interfering_angles",
                   "n_binding_angles", "max_binding_overlap_arcsec", "min_clearance_mm")


def build_assemblies(design: Design, modification: Modification | None, disks: int, output: OutputDesign | None,
                     errors: dict, n: int | None = None) -> AssemblyGeometry:
    """Geometry of n assemblies from error arrays (absent errors are zero).

    The same mapping as :func:`engine.assembly.assembly_from_errors` for one assembly, vectorised:
    disk d is :func:`engine.geometry.geometry_from_errors` with disk d's D_A, Fp, A_A on the shared
    pin ring; output pin m at radius Rw + A_Rw shifted A_Tw counter-clockwise, hole m of disk d at
    Rw + A_Rh shifted A_Th, radii rw + A_rw and rh + A_rh.
    """
    def arr(name, shape):
        v = errors.get(name)
        return np.zeros(shape) if v is None else np.broadcast_to(np.asarray(v, dtype=float), shape)

    if n is None:
        n = next((np.shape(v)[0] for v in errors.values() if v is not None and np.ndim(v) >= 1), 1)
    pin = {k: arr(k, (n, design.np)) for k, s in ASSEMBLY_ERRORS.items() if s.per_pin}
    parts = [geometry_from_errors(design, modification, n=n, D_A=arr("D_A", (n, disks))[:, d],
                                  Fp=arr("Fp", (n, disks))[:, d], A_A=arr("A_A", (n, disks))[:, d], **pin)
             for d in range(disks)]
    eps = arr("crank_phase_error_rad", (n, disks))

    def stack(field):
        return np.ascontiguousarray(np.stack([getattr(p, field) for p in parts], axis=1))

    out = {}
    if output is not None:
        output.check(design, modification)
        nw = int(output.nw)
        chi = output.angles_rad
        cos, sin = np.cos(chi), np.sin(chi)
        r_w, t_w = output.Rw + arr("A_Rw", (n, nw)), arr("A_Tw", (n, nw))
        r_h, t_h = output.Rw + arr("A_Rh", (n, disks, nw)), arr("A_Th", (n, disks, nw))
        c = np.ascontiguousarray
        out = dict(output_pin_x_mm=c(r_w * cos - t_w * sin), output_pin_y_mm=c(r_w * sin + t_w * cos),
                   output_pin_radius_mm=c(output.rw + arr("A_rw", (n, nw))),
                   hole_x_mm=c(r_h * cos - t_h * sin), hole_y_mm=c(r_h * sin + t_h * cos),
                   hole_radius_mm=c(output.rh + arr("A_rh", (n, disks, nw))))
    return AssemblyGeometry(
        nc=design.nc, disks=disks, pin_x_mm=parts[0].pin_x_mm, pin_y_mm=parts[0].pin_y_mm,
        pin_radius_mm=parts[0].pin_radius_mm, profile_Rg_mm=stack("profile_Rg_mm"),
        profile_rg_mm=stack("profile_rg_mm"), profile_eg_mm=stack("profile_eg_mm"),
        crank_eccentricity_mm=stack("crank_eccentricity_mm"), tooth_angle_rad=stack("tooth_angle_rad"),
        crank_offset_rad=np.ascontiguousarray(2.0 * np.pi * np.arange(disks)[None, :] / disks + eps),
        output_shift_rad=np.ascontiguousarray(eps / design.nc), **out,
    )


#: refinement tolerance per extremum (engine.assembly_maxima_numba): angles ″, clearance mm
DEFAULT_TOL_ARCSEC = 1e-4
DEFAULT_TOL_MM = 1e-7
#: the coarsest grid to refine from: measured against dense scans (docs/assemblies.md), 2° and 1°
#: grids missed nothing on random assemblies and 1° nothing on the bundled example's Monte Carlo
REFINE_GRID_STEP_DEG = 1.0


def batch_kernel_args(geometry: AssemblyGeometry) -> tuple:
    """Geometry arguments of the batch kernels (engine/assembly_batch_numba.py), reducer axis first."""
    g, c = geometry, np.ascontiguousarray
    if g.has_output:
        out = (True, c(g.output_pin_x_mm), c(g.output_pin_y_mm), c(g.output_pin_radius_mm), c(g.hole_x_mm),
               c(g.hole_y_mm), c(g.hole_radius_mm))
    else:
        one, holes = np.zeros((g.n, 1)), np.zeros((g.n, g.disks, 1))
        out = (False, one, one, one, holes, holes, holes)
    return (c(g.pin_x_mm), c(g.pin_y_mm), c(g.pin_radius_mm), c(g.profile_Rg_mm), c(g.profile_rg_mm),
            c(g.profile_eg_mm), c(g.crank_eccentricity_mm), c(g.tooth_angle_rad), int(g.nc), c(g.crank_offset_rad),
            c(g.output_shift_rad), *out)


def evaluate_assemblies(geometry: AssemblyGeometry, input_deg, solver: str = "exact", *, refine: bool = False,
                        tol_arcsec: float = DEFAULT_TOL_ARCSEC, tol_mm: float = DEFAULT_TOL_MM) -> dict[str, np.ndarray]:
    """Per-assembly summaries over ``input_deg`` (degrees), on the calling thread (one compiled kernel).

    Returns arrays of length n: :data:`SUMMARY_COLUMNS` (maxima NaN when no angle is free), and
    ``is_interfering`` (a disk meets the pin ring or its holes cannot hold the pins at some angle) and
    ``is_binding`` (the disks preload each other at some angle). A failure under a limit is
    ``is_interfering | is_binding | max > limit`` (:func:`engine.errors.is_failure` on
    ``is_interfering | is_binding``).

    With ``refine`` (``input_deg`` increasing, at most :data:`REFINE_GRID_STEP_DEG` apart advised) max KE, max backlash, min clearance and the binding
    overlap are extrema over the continuous input angle between the first and last grid angle: the
    grid's candidates refined by golden-section search on the single-angle output, within
    ``tol_arcsec`` per extremum (KE: twice that) and ``tol_mm`` (method and assumption:
    :mod:`engine.assembly_maxima_numba`, docs/assemblies.md); the angle counts stay the grid's, but
    interference or binding found only between grid angles counts one angle. The refinement uses the
    same solver as the grid.
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {SOLVERS}, got {solver!r}")
    rad = np.ascontiguousarray(np.deg2rad(np.asarray(input_deg, dtype=float)))
    if rad.ndim != 1 or rad.shape[0] == 0:
        raise ValueError("input_deg: needs at least one angle")
    if refine and np.any(np.diff(rad) <= 0):
        raise ValueError("input_deg: must be increasing to refine the maxima")
    g = geometry
    if refine:
        from .assembly_maxima_numba import N_REFINED, batch_refined

        res = np.empty((g.n, N_REFINED))
        if g.n:
            batch_refined(*batch_kernel_args(g), rad, solver == "tpdpm", float(tol_arcsec) / RAD_TO_ARCSEC,
                          float(tol_mm), res)
    else:
        from .assembly_batch_numba import N_SUMMARY, batch_grid

        res = np.empty((g.n, N_SUMMARY))
        if g.n:
            batch_grid(*batch_kernel_args(g), rad, solver == "tpdpm", res)
    out = {c: np.ascontiguousarray(res[:, k]) for k, c in enumerate(SUMMARY_COLUMNS)}
    for c in ("n_interfering_angles", "n_hole_interfering_angles", "n_binding_angles"):
        out[c] = out[c].astype(np.int64)
    out["is_interfering"] = out["n_interfering_angles"] > 0
    out["is_binding"] = out["n_binding_angles"] > 0
    return out
