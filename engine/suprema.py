"""One reducer's maxima over the continuous input angle, whatever its model (DESIGN.md §8).

The one dispatch over the four models: a single disk on its parametric profile
(:func:`engine.maxima.maxima`, branch-and-bound on the exact solver), a single disk on a measured
trace (:func:`engine.measured_maxima.measured_maxima`), an assembly of parametric disks
(:func:`engine.assembly_batch.evaluate_assemblies` with ``refine``) and an assembly with traced disks
(:func:`engine.assembly_measured.measured_assembly_maxima`). Each maximum is within 1e-4″ of its
supremum under the assumptions its module states.
"""
from __future__ import annotations

import math

import numpy as np

from .analysis import input_grid_deg

KEYS = ("max_ke_arcsec", "max_backlash_arcsec", "min_clearance_mm")


def _scalars(values: dict) -> dict:
    return {k: float(np.asarray(values[k]).reshape(-1)[0]) for k in KEYS}


def reducer_suprema(start_deg: float, stop_deg: float, *, geometry=None, profile=None, assembly=None,
                    profiles=None, step_deg: float = 1.0, solver: str = "exact") -> dict:
    """Max KE, max backlash (arcsec) and min clearance (mm) of one reducer over φ1 ∈ [start, stop].

    Give ``geometry`` (a one-reducer ``ReducerGeometry``, optionally with its measured ``profile``) or
    ``assembly`` (a one-assembly ``AssemblyGeometry``, optionally with per-disk ``profiles``).
    Assemblies are refined from a grid of min(``step_deg``, 1°) on ``solver``; a single disk is
    refined on the exact solver. Maxima are NaN where every angle found interferes. Returns floats
    and ``solver``, the solver the suprema come from.
    """
    if (geometry is None) == (assembly is None):
        raise ValueError("reducer_suprema: give exactly one of geometry and assembly")
    if assembly is not None:
        from .assembly_batch import REFINE_GRID_STEP_DEG, evaluate_assemblies

        fine = input_grid_deg(start_deg, stop_deg, min(step_deg, REFINE_GRID_STEP_DEG))
        if profiles is not None and any(p is not None for p in profiles):
            from .assembly_measured import measured_assembly_maxima

            return {**_scalars(measured_assembly_maxima(assembly, profiles, fine, solver)), "solver": solver}
        return {**_scalars(evaluate_assemblies(assembly, fine, solver, refine=True)), "solver": solver}
    if profile is not None:
        from .measured_maxima import measured_maxima

        return {**_scalars(measured_maxima(geometry, profile, start_deg, stop_deg)), "solver": "exact"}
    from .maxima import maxima

    out = _scalars(maxima(geometry, start_deg, stop_deg))
    return {k: (math.nan if v is None else v) for k, v in out.items()} | {"solver": "exact"}
