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
        output.check(design)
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


def evaluate_assemblies(geometry: AssemblyGeometry, input_deg, solver: str = "exact") -> dict[str, np.ndarray]:
    """Per-assembly summaries over ``input_deg`` (degrees), on the calling thread.

    Returns arrays of length n: :data:`SUMMARY_COLUMNS` (maxima NaN when no angle is free), and
    ``is_interfering`` (a disk meets the pin ring or its holes cannot hold the pins at some angle) and
    ``is_binding`` (the disks preload each other at some angle). A failure under a limit is
    ``is_interfering | is_binding | max > limit`` (:func:`engine.errors.is_failure` on
    ``is_interfering | is_binding``).
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {SOLVERS}, got {solver!r}")
    from .assembly_numba import BINDING, HOLE_INTERFERING, INTERFERING, assembly_curves

    g = geometry
    rad = np.ascontiguousarray(np.deg2rad(np.asarray(input_deg, dtype=float)))
    m, N, n = rad.shape[0], g.disks, g.n
    out = {c: np.empty(n) for c in SUMMARY_COLUMNS}
    for c in ("n_interfering_angles", "n_hole_interfering_angles", "n_binding_angles"):
        out[c] = np.empty(n, np.int64)
    d_lag, d_lead, d_clear = np.empty((N, m)), np.empty((N, m)), np.empty((N, m))
    d_pl, d_pd = np.empty((N, m), np.int64), np.empty((N, m), np.int64)
    h_lo, h_hi = np.empty((N, m)), np.empty((N, m))
    lag, lead = np.empty(m), np.empty(m)
    at_lag, at_lead, state = np.empty(m, np.int64), np.empty(m, np.int64), np.empty(m, np.int64)
    for i in range(n):
        assembly_curves(*g.kernel_args(i), rad, solver == "tpdpm", d_lag, d_lead, d_pl, d_pd, d_clear, h_lo, h_hi,
                        lag, lead, at_lag, at_lead, state)
        free = state == 0
        binding = state == BINDING
        out["n_interfering_angles"][i] = int(((state == INTERFERING) | (state == HOLE_INTERFERING)).sum())
        out["n_hole_interfering_angles"][i] = int((state == HOLE_INTERFERING).sum())
        out["n_binding_angles"][i] = int(binding.sum())
        out["max_binding_overlap_arcsec"][i] = ((lag - lead)[binding].max() * RAD_TO_ARCSEC) if binding.any() else np.nan
        out["max_ke_arcsec"][i] = (np.ptp(lag[free]) * RAD_TO_ARCSEC) if free.any() else np.nan
        out["max_backlash_arcsec"][i] = ((lead - lag)[free].max() * RAD_TO_ARCSEC) if free.any() else np.nan
        out["min_clearance_mm"][i] = d_clear.min()
    out["is_interfering"] = out["n_interfering_angles"] > 0
    out["is_binding"] = out["n_binding_angles"] > 0
    return out
