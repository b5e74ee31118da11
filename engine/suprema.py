"""One reducer's maxima over the continuous input angle, whatever its model (DESIGN.md §8).

One method for every model: the reducer (one disk or N, parametric or traced disks, ideal output or
output pins) becomes its records (engine/records.py; a single disk is the one-disk reducer with the
ideal output), and the one batch loop (:func:`engine.batch_numba.evaluate_batch` with ``refine``)
refines its grid candidates by golden section under a margin ceiling, on the solver asked for, from
a grid of min(``step_deg``, 1°) (method and assumption: :mod:`engine.assembly_maxima_numba`). A
``ReducerGeometry`` and the ``AssemblyGeometry`` of the same one-disk reducer get the same suprema,
bit for bit; so do a disk with and without ``--solver tpdpm`` on one disk and on N disks (each on its
solver). Each maximum is within 1e-4″ of its supremum under that method's assumption (KE 2e-4″);
every evaluated angle counts, so the suprema are never below the grid's maxima.
"""
from __future__ import annotations

import math

import numpy as np

from .analysis import SOLVERS, input_grid_deg

KEYS = ("max_ke_arcsec", "max_backlash_arcsec", "min_clearance_mm")
#: the one refinement method, as results record it
METHOD = "golden-section refinement of the grid's candidates under a margin ceiling (engine.assembly_maxima_numba)"
#: refinement tolerance per extremum: angles ″, clearance mm
DEFAULT_TOL_ARCSEC = 1e-4
DEFAULT_TOL_MM = 1e-7
#: the coarsest grid the refinement starts from (engine.assembly_batch.REFINE_GRID_STEP_DEG)
REFINE_GRID_STEP_DEG = 1.0
#: where the refined extrema lie: the refined row's angle columns (engine.assembly_maxima_numba.N_REFINED)
ARG_KEYS = ("lag_max_deg", "lag_min_deg", "backlash_argmax_deg", "clearance_argmin_deg")


def reducer_records(*, geometry=None, profile=None, assembly=None, profiles=None):
    """The records (a batch of one, engine/records.py) of one reducer held as either type: a
    one-reducer ``ReducerGeometry`` is the N = 1 assembly with the ideal output
    (:meth:`engine.assembly.AssemblyGeometry.of_single_disk`, its disk on the measured ``profile`` if
    given); a one-assembly ``AssemblyGeometry`` has per disk a measured profile or None in ``profiles``.
    One builder for both."""
    from .assembly import AssemblyGeometry
    from .records import assembly_batch, traces_of

    if (geometry is None) == (assembly is None):
        raise ValueError("give exactly one of geometry and assembly")
    if geometry is not None:
        assembly, profiles = AssemblyGeometry.of_single_disk(geometry), [profile]
    if assembly.n != 1:
        raise ValueError(f"the suprema are of one reducer, got {assembly.n}")
    profiles = [None] * assembly.disks if profiles is None else list(profiles)
    if len(profiles) != assembly.disks:
        raise ValueError(f"profiles: needs {assembly.disks} entries (one per disk, None for parametric), "
                         f"got {len(profiles)}")
    traces, rows = traces_of(profiles, assembly.nc)
    return assembly_batch(assembly, slice(0, 1), traces, rows[None])


def refined_rows(batch, grid_rad, solver: str = "exact", tol_arcsec: float = DEFAULT_TOL_ARCSEC,
                 tol_mm: float = DEFAULT_TOL_MM) -> dict:
    """The refined summaries of every reducer of ``batch`` from the increasing grid ``grid_rad`` (rad),
    by the one refinement (one compiled loop): arrays of the summary columns of
    ``engine.assembly_batch.SUMMARY_COLUMNS`` (KE and backlash NaN where no angle found is free; the
    angle counts int64), ``is_interfering``, ``is_binding``, ``n_evaluations`` (single-angle
    evaluations beyond the grid) and the angles of the extrema (:data:`ARG_KEYS`, degrees; NaN where
    undefined)."""
    from .assembly_batch import SUMMARY_COLUMNS
    from .assembly_maxima_numba import ARG_COLUMN, N_REFINED
    from .batch_numba import evaluate_batch
    from .records import RAD_TO_ARCSEC

    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {SOLVERS}, got {solver!r}")
    rad = np.ascontiguousarray(np.asarray(grid_rad, dtype=float))
    if rad.ndim != 1 or rad.shape[0] == 0 or np.any(np.diff(rad) <= 0):
        raise ValueError("grid_rad: needs increasing angles")
    res = np.empty((batch.ring.x.shape[0], N_REFINED))
    if res.shape[0]:
        evaluate_batch(batch, rad, solver == "tpdpm", True, float(tol_arcsec) / RAD_TO_ARCSEC, float(tol_mm), res)
    out = {c: np.ascontiguousarray(res[:, k]) for k, c in enumerate(SUMMARY_COLUMNS)}
    for c in ("n_interfering_angles", "n_hole_interfering_angles", "n_binding_angles"):
        out[c] = out[c].astype(np.int64)
    out["is_interfering"] = out["n_interfering_angles"] > 0
    out["is_binding"] = out["n_binding_angles"] > 0
    out["n_evaluations"] = res[:, ARG_COLUMN - 1].astype(np.int64)
    for k, c in enumerate(ARG_KEYS):
        out[c] = np.rad2deg(res[:, ARG_COLUMN + k])
    return out


def refined_row(batch, grid_rad, solver: str = "exact", tol_arcsec: float = DEFAULT_TOL_ARCSEC,
                tol_mm: float = DEFAULT_TOL_MM) -> dict:
    """:func:`refined_rows` of a batch of one, as Python scalars, with ``solver`` and ``method``."""
    out = {k: v[0].item() for k, v in refined_rows(batch, grid_rad, solver, tol_arcsec, tol_mm).items()}
    return out | {"solver": solver, "method": METHOD}


def reducer_suprema(start_deg: float, stop_deg: float, *, geometry=None, profile=None, assembly=None,
                    profiles=None, step_deg: float = 1.0, solver: str = "exact") -> dict:
    """Max KE, max backlash (arcsec) and min clearance (mm) of one reducer over φ1 ∈ [start, stop].

    Give ``geometry`` (a one-reducer ``ReducerGeometry``, optionally with its measured ``profile``) or
    ``assembly`` (a one-assembly ``AssemblyGeometry``, optionally with per-disk ``profiles``): the same
    reducer either way gets the same suprema, refined on ``solver`` from a grid of min(``step_deg``,
    1°) (module docstring). Maxima are NaN where every angle found interferes. Returns floats,
    ``n_evaluations`` (solves beyond the grid), ``solver`` and ``method``.
    """
    batch = reducer_records(geometry=geometry, profile=profile, assembly=assembly, profiles=profiles)
    fine = input_grid_deg(start_deg, stop_deg, min(step_deg, REFINE_GRID_STEP_DEG))
    row = refined_row(batch, np.deg2rad(fine), solver)
    return {k: row[k] for k in KEYS + ("n_evaluations", "solver", "method")}
