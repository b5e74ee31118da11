"""Per-mode failure flags of a batch of assemblies (N phased disks, the output-pin mechanism).

The one place where the Monte Carlo passes of an assembly optimisation and its fresh verification
evaluate assemblies (``Executor.evaluate_assemblies``, i.e. ``engine.assembly_batch.evaluate_assemblies``
split over the executor's slots). A failure of either mode is
interference (a disk meets the pin ring, or its holes cannot hold the output pins), binding (the disks
preload each other) or a maximum above the limit (``engine.errors.is_failure``, docs/assemblies.md).
"""
from __future__ import annotations

import numpy as np

from engine.analysis import input_grid_deg
from engine.assembly_batch import REFINE_GRID_STEP_DEG
from engine.errors import is_failure

from .screened import MaximaMethod, ModeFlags, _worst


def assembly_mode_flags(executor, geometry, how: MaximaMethod, ke_limit_arcsec: float,
                        backlash_limit_arcsec: float) -> ModeFlags:
    """KE and backlash failure flags of every assembly of ``geometry`` (an ``AssemblyGeometry``) on ``executor``.

    ``how.method == "refined"``: the output's max KE and max backlash over the continuous input angle
    (``engine.assembly_maxima_numba``: golden-section refinement of every candidate of a grid of
    min(``how.step_deg``, ``REFINE_GRID_STEP_DEG``), tolerance 1e-4″; docs/assemblies.md). ``"grid"``:
    the maxima over the input grid of ``how`` (the thesis's approximation).

    ``ModeFlags.interfering`` counts interference only; binding assemblies fail both modes and, like
    interfering ones, are left out of the worst maxima. ``n_refined`` is the batch size (no assembly is
    decided by bounds alone).
    """
    refine = how.method == "refined"
    step = min(how.step_deg, REFINE_GRID_STEP_DEG) if refine else how.step_deg
    r = executor.evaluate_assemblies(geometry, input_grid_deg(how.start_deg, how.stop_deg, step), how.solver,
                                     refine=refine)
    interf = np.asarray(r["is_interfering"], bool)
    binding = np.asarray(r["is_binding"], bool)
    ke = is_failure(interf, r["max_ke_arcsec"], ke_limit_arcsec, binding)
    bl = is_failure(interf, r["max_backlash_arcsec"], backlash_limit_arcsec, binding)
    ok = ~interf & ~binding
    return ModeFlags(ke, bl, interf, geometry.n, _worst(r["max_ke_arcsec"], ok), _worst(r["max_backlash_arcsec"], ok))
