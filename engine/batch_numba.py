"""The one batch loop: many reducers (a batch of records, engine/records.py), one input grid, a summary
row per reducer — the grid's (:func:`engine.assembly_numba.grid_summary`) or the refined one
(:func:`engine.assembly_maxima_numba.refine_assembly`). Every reducer kind (one disk or N, parametric or
traced disks, ideal output or output pins) runs this loop; a one-disk reducer's first four summaries are
those of the single-disk thesis API (``engine.batch.evaluate``).
"""
import numpy as np

from .accelerate import njit
from .assembly_maxima_numba import N_REFINED, contact_branches, refine_assembly  # noqa: F401 (N_REFINED re-exported)
from .assembly_numba import N_SUMMARY, assembly_curves, grid_summary
from .contact_numba import reducer_at
from .records import DiskCurves, OutputCurves


@njit
def evaluate_batch(batch, input_rad, use_tpdpm, refine, tol_rad, tol_mm, results):
    """Summary rows (``results``, (n, N_SUMMARY) or with ``refine`` (n, N_REFINED)) of reducers 0..n−1
    of ``batch`` on the grid ``input_rad``; ``refine``: extrema over the continuous input angle within
    ``tol_rad`` (angles) and ``tol_mm`` (clearance), by the refinement of engine/assembly_maxima_numba.py.
    """
    n, n_disks, m = batch.ring.x.shape[0], batch.disks.Rg.shape[1], input_rad.shape[0]
    disks_out = DiskCurves(np.empty((n_disks, m)), np.empty((n_disks, m)), np.empty((n_disks, m), np.int64),
                           np.empty((n_disks, m), np.int64), np.empty((n_disks, m)))
    out = OutputCurves(np.empty(m), np.empty(m), np.empty(m, np.int64), np.empty(m, np.int64), np.empty(m, np.int64),
                       np.empty((n_disks, m)), np.empty((n_disks, m)))
    lag_branch, lead_branch = np.empty(m, np.int64), np.empty(m, np.int64)
    for r in range(n):
        reducer = reducer_at(batch, r)
        assembly_curves(reducer, input_rad, use_tpdpm, disks_out, out)
        if refine:
            contact_branches(disks_out, out, lag_branch, lead_branch)
            refine_assembly(reducer, input_rad, out, disks_out.clearance, lag_branch, lead_branch, use_tpdpm,
                            tol_rad, tol_mm, results[r])
        else:
            grid_summary(out.lag, out.lead, out.state, disks_out.clearance, results[r])
