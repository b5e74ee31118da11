"""Many assemblies at once: geometry from error arrays and per-assembly summaries (Monte Carlo).

Error arrays carry a leading reducer axis: pin-ring errors (n, np), disk errors (n, N), output pin
errors (n, nw), hole errors (n, N, nw) — the scopes of :data:`engine.errors.ASSEMBLY_ERRORS`.
"""
from __future__ import annotations

import numpy as np

from .analysis import RAD_TO_ARCSEC, SOLVERS
from .assembly import AssemblyGeometry, build_assemblies, errors_from_assemblies  # noqa: F401 (the builder's home)

SUMMARY_COLUMNS = ("max_ke_arcsec", "max_backlash_arcsec", "n_interfering_angles", "n_hole_interfering_angles",
                   "n_binding_angles", "max_binding_overlap_arcsec", "min_clearance_mm")


#: refinement tolerance per extremum (engine.assembly_maxima_numba): angles ″, clearance mm
DEFAULT_TOL_ARCSEC = 1e-4
DEFAULT_TOL_MM = 1e-7
#: the coarsest grid to refine from: measured against dense scans (docs/assemblies.md), 2° and 1°
#: grids missed nothing on random assemblies and 1° nothing on the bundled example's Monte Carlo
REFINE_GRID_STEP_DEG = 1.0


def evaluate_assemblies(geometry: AssemblyGeometry, input_deg, solver: str = "exact", *, refine: bool = False,
                        tol_arcsec: float = DEFAULT_TOL_ARCSEC, tol_mm: float = DEFAULT_TOL_MM,
                        profiles=None, row_profiles=None) -> dict[str, np.ndarray]:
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
    parametric. ``row_profiles`` instead: per assembly such a list (each assembly its own traces; None
    for an assembly whose disks are all parametric), one table of the traces the batch references.
    Traced disks run through the same kernels (engine/contact_numba.py). With ``refine``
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
    if row_profiles is not None:
        if profiles is not None:
            raise ValueError("give profiles (per disk) or row_profiles (per assembly), not both")
        if len(row_profiles) != g.n:
            raise ValueError(f"row_profiles: needs {g.n} entries (one per assembly), got {len(row_profiles)}")
        flat = [p for row in row_profiles for p in ([None] * g.disks if row is None else _per_disk(row, g.disks))]
        traces, rows = traces_of(flat, g.nc)
        rows = rows.reshape(g.n, g.disks)
    else:
        traces, rows = traces_of(_per_disk([None] * g.disks if profiles is None else profiles, g.disks), g.nc)
        rows = rows[None]
    res = np.empty((g.n, N_REFINED if refine else N_SUMMARY))
    if g.n:
        evaluate_batch(assembly_batch(g, slice(None), traces, rows), rad, solver == "tpdpm", bool(refine),
                       float(tol_arcsec) / RAD_TO_ARCSEC, float(tol_mm), res)
    out = {c: np.ascontiguousarray(res[:, k]) for k, c in enumerate(SUMMARY_COLUMNS)}  # the refined row's angles are left out
    for c in ("n_interfering_angles", "n_hole_interfering_angles", "n_binding_angles"):
        out[c] = out[c].astype(np.int64)
    out["is_interfering"] = out["n_interfering_angles"] > 0
    out["is_binding"] = out["n_binding_angles"] > 0
    if refine:
        out["n_evaluations"] = res[:, N_SUMMARY].astype(np.int64)
    return out


def _per_disk(profiles, disks: int) -> list:
    profiles = list(profiles)
    if len(profiles) != disks:
        raise ValueError(f"profiles: needs {disks} entries (one per disk, None for parametric), got {len(profiles)}")
    return profiles
