"""Per-mode failure flags of a batch of assemblies (N phased disks, the output-pin mechanism).

The one place where the Monte Carlo passes of an assembly optimisation and its fresh verification
evaluate assemblies (``engine.assembly_batch.evaluate_assemblies``). A failure of either mode is
interference (a disk meets the pin ring, or its holes cannot hold the output pins), binding (the disks
preload each other) or a maximum above the limit (``engine.errors.is_failure``, docs/assemblies.md).
"""
from __future__ import annotations

import numpy as np

from engine.analysis import input_grid_deg
from engine.assembly_batch import evaluate_assemblies
from engine.errors import is_failure

from .screened import MaximaMethod, ModeFlags, _worst


def assembly_mode_flags(executor, geometry, how: MaximaMethod, ke_limit_arcsec: float,
                        backlash_limit_arcsec: float) -> ModeFlags:
    """KE and backlash failure flags of every assembly of ``geometry`` (an ``AssemblyGeometry``).

    The maxima are grid maxima: the output's max KE and max backlash over the input grid of ``how``
    (``start_deg``..``stop_deg`` by ``step_deg``, solver ``how.solver``), evaluated on the calling thread
    (``executor`` is accepted for the executor's assembly method and not used). ``how.method`` must be
    ``"grid"``: refined (continuous-angle) maxima of assemblies are not available here.

    ``ModeFlags.interfering`` counts interference only; binding assemblies fail both modes and, like
    interfering ones, are left out of the worst maxima. ``n_refined`` is the batch size (every assembly
    evaluated on the grid).
    """
    if how.method != "grid":
        raise ValueError(f"maxima: assemblies are evaluated on the grid of step_deg only, got {how.method!r}")
    r = evaluate_assemblies(geometry, input_grid_deg(how.start_deg, how.stop_deg, how.step_deg), how.solver)
    interf = np.asarray(r["is_interfering"], bool)
    binding = np.asarray(r["is_binding"], bool)
    ke = is_failure(interf, r["max_ke_arcsec"], ke_limit_arcsec, binding)
    bl = is_failure(interf, r["max_backlash_arcsec"], backlash_limit_arcsec, binding)
    ok = ~interf & ~binding
    return ModeFlags(ke, bl, interf, geometry.n, _worst(r["max_ke_arcsec"], ok), _worst(r["max_backlash_arcsec"], ok))
