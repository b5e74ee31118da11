"""Random batches of assemblies (reproducible from a seed) and the per-assembly loop the batch kernel replaces."""
from __future__ import annotations

import numpy as np

from engine.analysis import RAD_TO_ARCSEC
from engine.assembly import OutputDesign
from engine.assembly_batch import SUMMARY_COLUMNS, build_assemblies
from engine.analysis import curves
from engine.assembly_numba import BINDING, HOLE_INTERFERING, INTERFERING
from engine.records import assembly_batch, one
from engine.geometry import Design, Modification

DESIGN = Design(10, 30.0, 3.0, 1.1)
MODIFICATION = Modification(0.01, 0.03)
OUTPUT = OutputDesign(8, 18.0, 3.0, 4.11)


def random_assemblies(seed: int, n: int, disks: int, output: bool = True, phase_zone_rad: float = 0.004,
                      scale: float = 1.0):
    """n assemblies of the thesis design with class-1-like zones (× ``scale``) on every error."""
    rng = np.random.default_rng(seed)
    u = lambda tz, shape: rng.uniform(-scale * tz / 2, scale * tz / 2, shape)
    npins, nw = DESIGN.np, OUTPUT.nw
    errors = dict(A_Rrp=u(0.005, (n, npins)), A_Rp=u(0.003, (n, npins)), Re=np.abs(u(0.003, (n, npins))),
                  Re_theta=rng.uniform(0, 2 * np.pi, (n, npins)), D_A=u(0.012, (n, disks)), Fp=u(0.016, (n, disks)),
                  A_A=u(0.004, (n, disks)), crank_phase_error_rad=rng.uniform(-phase_zone_rad / 2, phase_zone_rad / 2,
                                                                             (n, disks)))
    if output:
        errors.update(A_Rw=u(0.004, (n, nw)), A_Tw=u(0.004, (n, nw)), A_rw=u(0.004, (n, nw)),
                      A_Rh=u(0.004, (n, disks, nw)), A_Th=u(0.004, (n, disks, nw)), A_rh=u(0.004, (n, disks, nw)))
    return build_assemblies(DESIGN, MODIFICATION, disks, OUTPUT if output else None, errors, n=n)


def loop_reference(g, input_deg, solver="exact"):
    """Per-assembly Python loop over ``engine.analysis.curves`` with numpy summaries (the batch kernel's spec)."""
    rad = np.ascontiguousarray(np.deg2rad(np.asarray(input_deg, dtype=float)))
    m, N, n = rad.shape[0], g.disks, g.n
    out = {c: np.empty(n) for c in SUMMARY_COLUMNS}
    for c in ("n_interfering_angles", "n_hole_interfering_angles", "n_binding_angles"):
        out[c] = np.empty(n, np.int64)
    for i in range(n):
        dc, oc = curves(one(assembly_batch(g, slice(i, i + 1))), rad, solver)
        d_clear, lag, lead, state = dc.clearance, oc.lag, oc.lead, oc.state
        free, binding = state == 0, state == BINDING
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
