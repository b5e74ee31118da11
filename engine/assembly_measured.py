"""Assemblies whose disks carry measured profiles (docs/assemblies.md, docs/measured-profiles.md).

Disk d of an assembly has either its parametric profile (Rg, rg, eg and tooth angles of
:class:`engine.assembly.AssemblyGeometry`) or a traced one (per-tooth splines,
:class:`engine.measured_profile.MeasuredProfile`, in the disk's own frame). Both are profile records of
the one reducer model (engine/records.py): the same exact solver, TPDPM, combination and refinement
run on them (engine/contact_numba.py holds where the two profiles differ). With no traced disk the
curves are the parametric assembly's bit for bit; one traced disk with the ideal output gives
``engine.analyze(..., profile=)``'s curves.
"""
from __future__ import annotations

import numpy as np

from .analysis import SOLVERS, curves
from .records import assembly_batch, one, traces_of

__all__ = ["measured_assembly_maxima"]


def _curves(geometry, profiles, rad: np.ndarray, solver: str) -> tuple:
    """Grid curves of assembly 0 of ``geometry``: (disk lag, lead, pins, clearance, hole lo, hi, output
    lag, lead, disks at lag, lead, state), as :func:`engine.analysis.curves` gives them."""
    traces, rows = traces_of(profiles, geometry.nc)
    dc, oc = curves(one(assembly_batch(geometry, slice(0, 1), traces, rows[None])), rad, solver)
    return (*dc, oc.hole_lo, oc.hole_hi, oc.lag, oc.lead, oc.disk_at_lag, oc.disk_at_lead, oc.state)


def measured_assembly_maxima(geometry, profiles, input_deg, solver: str = "exact", *, refine: bool = True,
                             tol_arcsec: float = 1e-4, tol_mm: float = 1e-7) -> dict:
    """Summaries of the single assembly in ``geometry`` with disk profiles ``profiles`` (per disk a
    MeasuredProfile or None), the keys of ``engine.assembly_batch.evaluate_assemblies`` as scalars.

    ``refine``: extrema over the continuous input angle between the first and last of ``input_deg``
    (increasing, at most 1° apart advised), by the refinement of engine/assembly_maxima_numba.py,
    within ``tol_arcsec`` per extremum (KE twice that) and ``tol_mm``; ``n_evaluations`` counts the
    single-angle evaluations beyond the grid (0 for grid maxima).
    """
    from .assembly_batch import evaluate_assemblies

    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {SOLVERS}, got {solver!r}")
    if geometry.n != 1:
        raise ValueError(f"measured_assembly_maxima takes one assembly, got {geometry.n}")
    res = evaluate_assemblies(geometry, input_deg, solver, refine=refine, tol_arcsec=tol_arcsec, tol_mm=tol_mm,
                              profiles=list(profiles))
    out = {}
    for c, v in res.items():
        x = v[0].item()
        out[c] = x
    out.setdefault("n_evaluations", 0)
    return out
