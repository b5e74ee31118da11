"""Many assemblies at once: geometry from error arrays and per-assembly summaries (Monte Carlo).

Error arrays carry a leading reducer axis: pin-ring errors (n, np), disk errors (n, N), output pin
errors (n, nw), hole errors (n, N, nw) — the scopes of :data:`engine.errors.ASSEMBLY_ERRORS`.
"""
from __future__ import annotations

import numpy as np

from .analysis import RAD_TO_ARCSEC, SOLVERS
from .assembly import AssemblyGeometry, OutputDesign
from .errors import ASSEMBLY_ERRORS, ERRORS
from .geometry import Design, Modification, ReducerGeometry, errors_from_geometry, geometry_from_errors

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
    sizes = {"pin": design.np, "disk": disks, "hole": 0 if output is None else int(output.nw),
             "output_pin": 0 if output is None else int(output.nw)}

    def arr(name):
        """Error ``name`` as an array (n, *its dimensions' sizes) (absent: zeros)."""
        shape = (n,) + ASSEMBLY_ERRORS[name].shape(sizes)
        v = errors.get(name)
        return np.zeros(shape) if v is None else np.broadcast_to(np.asarray(v, dtype=float), shape)

    if n is None:
        n = next((np.shape(v)[0] for v in errors.values() if v is not None and np.ndim(v) >= 1), 1)
    # pin-ring errors go to the single-disk builder as given (it checks and broadcasts them), each
    # disk error as its disk's column
    pin = {k: errors.get(k) for k, s in ASSEMBLY_ERRORS.items() if s.per_pin}
    disk_errors = {k: arr(k) for k, s in ERRORS.items() if s.per_disk}
    parts = [geometry_from_errors(design, modification, n=n, **{k: v[:, d] for k, v in disk_errors.items()}, **pin)
             for d in range(disks)]
    eps = arr("crank_phase_error_rad")

    def stack(field):
        return np.ascontiguousarray(np.stack([getattr(p, field) for p in parts], axis=1))

    out = {}
    if output is not None:
        output.check(design)
        nw = int(output.nw)
        chi = output.angles_rad
        cos, sin = np.cos(chi), np.sin(chi)
        r_w, t_w = output.Rw + arr("A_Rw"), arr("A_Tw")
        r_h, t_h = output.Rw + arr("A_Rh"), arr("A_Th")
        c = np.ascontiguousarray
        out = dict(output_pin_x_mm=c(r_w * cos - t_w * sin), output_pin_y_mm=c(r_w * sin + t_w * cos),
                   output_pin_radius_mm=c(output.rw + arr("A_rw")),
                   hole_x_mm=c(r_h * cos - t_h * sin), hole_y_mm=c(r_h * sin + t_h * cos),
                   hole_radius_mm=c(output.rh + arr("A_rh")))
    return AssemblyGeometry(
        nc=design.nc, disks=disks, pin_x_mm=parts[0].pin_x_mm, pin_y_mm=parts[0].pin_y_mm,
        pin_radius_mm=parts[0].pin_radius_mm, profile_Rg_mm=stack("profile_Rg_mm"),
        profile_rg_mm=stack("profile_rg_mm"), profile_eg_mm=stack("profile_eg_mm"),
        crank_eccentricity_mm=stack("crank_eccentricity_mm"), tooth_angle_rad=stack("tooth_angle_rad"),
        crank_offset_rad=np.ascontiguousarray(2.0 * np.pi * np.arange(disks)[None, :] / disks + eps),
        output_shift_rad=np.ascontiguousarray(eps / design.nc), **out,
    )


def errors_from_assemblies(geometry: AssemblyGeometry, design: Design, output: OutputDesign | None = None) -> dict:
    """The inverse of :func:`build_assemblies`: each error read back from the geometry, by its dimensions.

    Pin-ring errors as :func:`engine.geometry.errors_from_geometry` reads them (``A_Rrp``, ``A_Rp`` and
    the position degree as its tangential and radial parts ``Re_t``, ``Re_r``), (n, np); disk errors
    ``D_A``, ``Fp``, ``A_A`` and ``crank_phase_error_rad`` (n, N); with ``output``, the output pins'
    ``A_Rw``, ``A_Tw``, ``A_rw`` (n, nw) and the holes' ``A_Rh``, ``A_Th``, ``A_rh`` (n, N, nw): the
    radial and counter-clockwise tangential deviations from the nominal circle and the radius errors.
    """
    g = geometry
    per_disk = [errors_from_geometry(ReducerGeometry(g.nc, g.pin_x_mm, g.pin_y_mm, g.pin_radius_mm, g.profile_Rg_mm[:, d],
                                                     g.profile_rg_mm[:, d], g.profile_eg_mm[:, d],
                                                     g.crank_eccentricity_mm[:, d], g.tooth_angle_rad[:, d]), design)
                for d in range(g.disks)]
    out = {k: per_disk[0][k] for k in ("A_Rrp", "A_Rp", "Re_t", "Re_r")}
    for k in ("D_A", "Fp", "A_A"):
        out[k] = np.stack([e[k] for e in per_disk], axis=1)
    out["crank_phase_error_rad"] = g.crank_offset_rad - 2.0 * np.pi * np.arange(g.disks)[None, :] / g.disks
    if output is not None and g.has_output:
        chi = output.angles_rad
        cos, sin = np.cos(chi), np.sin(chi)
        out["A_Rw"] = g.output_pin_x_mm * cos + g.output_pin_y_mm * sin - output.Rw
        out["A_Tw"] = -g.output_pin_x_mm * sin + g.output_pin_y_mm * cos
        out["A_rw"] = g.output_pin_radius_mm - output.rw
        out["A_Rh"] = g.hole_x_mm * cos + g.hole_y_mm * sin - output.Rw
        out["A_Th"] = -g.hole_x_mm * sin + g.hole_y_mm * cos
        out["A_rh"] = g.hole_radius_mm - output.rh
    return out


#: refinement tolerance per extremum (engine.assembly_maxima_numba): angles ″, clearance mm
DEFAULT_TOL_ARCSEC = 1e-4
DEFAULT_TOL_MM = 1e-7
#: the coarsest grid to refine from: measured against dense scans (docs/assemblies.md), 2° and 1°
#: grids missed nothing on random assemblies and 1° nothing on the bundled example's Monte Carlo
REFINE_GRID_STEP_DEG = 1.0


def evaluate_assemblies(geometry: AssemblyGeometry, input_deg, solver: str = "exact", *, refine: bool = False,
                        tol_arcsec: float = DEFAULT_TOL_ARCSEC, tol_mm: float = DEFAULT_TOL_MM,
                        profiles=None) -> dict[str, np.ndarray]:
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

    ``profiles``: per disk a traced profile (``engine.measured_profile.MeasuredProfile``, the disk's
    profile in every assembly of the batch) or None (its parametric profile); absent, every disk is
    parametric. Traced disks run through the same kernels (engine/contact_numba.py). With ``refine``
    the result also has ``n_evaluations`` (single-angle evaluations beyond the grid).
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {SOLVERS}, got {solver!r}")
    rad = np.ascontiguousarray(np.deg2rad(np.asarray(input_deg, dtype=float)))
    if rad.ndim != 1 or rad.shape[0] == 0:
        raise ValueError("input_deg: needs at least one angle")
    if refine and np.any(np.diff(rad) <= 0):
        raise ValueError("input_deg: must be increasing to refine the maxima")
    from .batch_numba import N_REFINED, N_SUMMARY, evaluate_batch
    from .records import assembly_batch, traces_of

    g = geometry
    profiles = [None] * g.disks if profiles is None else list(profiles)
    if len(profiles) != g.disks:
        raise ValueError(f"profiles: needs {g.disks} entries (one per disk, None for parametric), got {len(profiles)}")
    traces, rows = traces_of(profiles, g.nc)
    res = np.empty((g.n, N_REFINED if refine else N_SUMMARY))
    if g.n:
        evaluate_batch(assembly_batch(g, slice(None), traces, rows[None]), rad, solver == "tpdpm", bool(refine), float(tol_arcsec) / RAD_TO_ARCSEC,
                       float(tol_mm), res)
    out = {c: np.ascontiguousarray(res[:, k]) for k, c in enumerate(SUMMARY_COLUMNS)}
    for c in ("n_interfering_angles", "n_hole_interfering_angles", "n_binding_angles"):
        out[c] = out[c].astype(np.int64)
    out["is_interfering"] = out["n_interfering_angles"] > 0
    out["is_binding"] = out["n_binding_angles"] > 0
    if refine:
        out["n_evaluations"] = res[:, N_SUMMARY].astype(np.int64)
    return out
