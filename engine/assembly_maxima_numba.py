"""Refined maxima of assemblies: KE, backlash, clearance and binding over the continuous input angle.

Five objectives of the output are maximised over φ1 ∈ [first, last grid angle]:
0 the lag δ− and 1 −δ− over free angles (max KE = max δ− − min δ−, Eq. 2.25), 2 the backlash δ+ − δ−
over free angles, 3 −g_min (the smallest clearance of every disk against the pin ring, DESIGN.md §2)
over every angle, and 4 the overlap δ− − δ+ over angles where no disk interferes (positive where the
disks bind). The output lag is a maximum over disks (and over each disk's pins, plus hole terms), the
lead a minimum: the curves are piecewise smooth with kinks where the contact changes disk, pin or
output pin, and there is no curvature bound to prove a supremum with (as engine/maxima_numba.py does
for one disk). Method, per objective:

1. The grid curves (:func:`engine.assembly_numba.assembly_curves`, the grid summaries unchanged).
2. Candidates: every grid angle i that is a local maximum of the objective (≥ both neighbours; ends
   compare with their one neighbour), with the ceiling F_i + MARGIN·(F_i − min of its neighbours) +
   tol — for a parabola or a kink (Λ) peaking between grid neighbours the peak exceeds the best
   sample by at most that drop, MARGIN = 2 doubles it; and, for −δ− and the backlash (minima of
   branches, whose maxima are Λ kinks), every grid interval where the contact (disk and pin) at the
   lag or lead changes, with the ceiling max(F_i, F_i+1) + MARGIN·|F_i+1 − F_i| + tol: a kink there
   may peak between two grid angles without making either a local maximum. Candidates are refined
   in order of decreasing ceiling while the ceiling exceeds the best value found (one far below the
   best is skipped, every one within the margin is refined, not only the best).
3. Refinement: a golden-section search on a local maximum's bracket [φ_{i−1}, φ_{i+1}] (clipped to
   the range) from the grid triple, then on the half of the bracket it did not end in when that half's
   ceiling exceeds the best (a second peak); on a contact-change interval [φ_i, φ_i+1]. It runs on the
   compiled single-angle output (:func:`engine.assembly_numba.assembly_angle`). Bracketing by
   comparisons only, it needs no derivative and is unaffected by kinks. It stops when the three
   bracket samples differ by at most tol (then, for the golden-ratio brackets it keeps, a parabola or
   a kink inside exceeds the best sample by less than the spread) or the bracket is narrower than
   XTOL_RAD.

Every evaluated angle updates every objective, so the results are never below the grid's. Assumption
(stated in docs/assemblies.md, checked against dense scans in tests/test_engine_assembly_maxima.py):
each maximum of the continuous curve lies in a refined bracket and the curve is unimodal there; a
peak that leaves no local maximum on the grid and no contact change (e.g. a kink where the output pin
that bounds a hole interval changes, which is not tracked) can be missed.
The tolerance is then tol per extremum (KE: 2·tol, the sum of two).
"""
import math
from collections import namedtuple

import numpy as np

from .accelerate import njit
from .assembly_numba import (BINDING, FREE, HOLE_INTERFERING, INTERFERING, N_SUMMARY, RAD_TO_ARCSEC, assembly_angle,
                             grid_summary, new_angle_work)
from .errors import INTERFERENCE_TOL_MM

N_OBJ = 5
MARGIN = 2.0
#: golden-section ratio (3 − √5)/2
GOLD = 0.3819660112501051
#: a bracket narrower than this (rad of input angle) ends the search
XTOL_RAD = 1e-10
#: golden-section steps per candidate at most (from a 20° bracket to XTOL_RAD takes about 45)
MAX_STEPS = 80
#: a refined row: the N_SUMMARY grid-style columns, the evaluations beyond the grid (column N_SUMMARY),
#: then where the first four objectives peak (input angles, rad; NaN where undefined): the lag's maximum,
#: its minimum, the backlash's maximum and the clearance's minimum
N_REFINED = N_SUMMARY + 1 + 4
#: the first column of the angles
ARG_COLUMN = N_SUMMARY + 1

#: what every evaluation of a refinement needs: the (prepared) reducer, the solver, the single-angle
#: scratch, the objective values at the angle (N_OBJ,), the best values so far (N_OBJ,), the angles where
#: they were found (N_OBJ,) and the flags (interference seen, hole interference seen, binding seen,
#: evaluations)
Refinement = namedtuple("Refinement", ["reducer", "use_tpdpm", "work", "vals", "best", "arg", "flags"])


@njit
def objectives(lag, lead, state, gmin, vals):
    """The five objective values at one angle (−inf where an objective is undefined)."""
    free = state == FREE
    vals[0] = lag if free else -math.inf
    vals[1] = -lag if free else -math.inf
    vals[2] = lead - lag if free else -math.inf
    vals[3] = -gmin if not math.isnan(gmin) else -math.inf
    vals[4] = lag - lead if (free or state == BINDING) else -math.inf


@njit
def _evaluate(phi1, ctx):
    """Objectives at φ1 into ``ctx.vals``; raise ``ctx.best``; flags[0] interference seen, [1] hole
    interference seen, [2] binding seen, [3] evaluations (``ctx``: a :data:`Refinement`)."""
    vals, best, arg, flags = ctx.vals, ctx.best, ctx.arg, ctx.flags
    lag, lead, st, gmin = assembly_angle(ctx.reducer, phi1, ctx.use_tpdpm, ctx.work)
    objectives(lag, lead, st, gmin, vals)
    for o in range(N_OBJ):
        if vals[o] > best[o]:
            best[o], arg[o] = vals[o], phi1
    if st == INTERFERING or st == HOLE_INTERFERING:
        flags[0] = 1
    if st == HOLE_INTERFERING:
        flags[1] = 1
    if st == BINDING:
        flags[2] = 1
    flags[3] += 1


@njit
def _golden(o, a, fa, b, fb, c, fc, tol, ctx):
    """Golden-section search for the maximum of objective ``o`` on [a, c] from the triple (a, b, c);
    returns the best sample's angle."""
    for _ in range(MAX_STEPS):
        top = max(fa, fb, fc)
        if top == -math.inf or c - a < XTOL_RAD or top - min(fa, fb, fc) <= tol:
            break
        if c - b > b - a:
            x = b + GOLD * (c - b)
        else:
            x = b - GOLD * (b - a)
        _evaluate(x, ctx)
        fx = ctx.vals[o]
        if fx > fb:
            if x > b:
                a, fa = b, fb
            else:
                c, fc = b, fb
            b, fb = x, fx
        else:
            if x > b:
                c, fc = x, fx
            else:
                a, fa = x, fx
    return b


@njit
def _half(o, a, fa, c, fc, tol, ctx):
    """Golden-section search on one grid interval [a, c] from a first sample at its golden section."""
    b = a + GOLD * (c - a) if fc >= fa else c - GOLD * (c - a)
    _evaluate(b, ctx)
    _golden(o, a, fa, b, ctx.vals[o], c, fc, tol, ctx)


@njit
def refine_objective(o, x, F, branch, tol, floor, ctx):
    """Refine every grid candidate of objective ``o`` (module docstring, steps 2–3).

    ``x`` (m,) grid angles (rad, increasing), ``F`` (m,) the objective there, ``branch`` (m,) the
    contact there (−1: not tracked); ``floor``: candidates whose ceiling does not exceed it are
    skipped (besides those below the best value).
    """
    best = ctx.best
    m = x.shape[0]
    ceiling = np.full(m, -math.inf)
    # kink candidates: the contact changes between grid angles i and i + 1 (a Λ kink may peak there)
    kink = np.full(m, -math.inf)
    for i in range(m - 1):
        if branch[i] >= 0 and branch[i + 1] >= 0 and branch[i] != branch[i + 1] \
                and F[i] > -math.inf and F[i + 1] > -math.inf:
            kink[i] = max(F[i], F[i + 1]) + MARGIN * abs(F[i + 1] - F[i]) + tol
    for i in range(m):
        f = F[i]
        if f == -math.inf:
            continue
        left = F[i - 1] if i > 0 else -math.inf
        right = F[i + 1] if i < m - 1 else -math.inf
        if (i > 0 and left > f) or (i < m - 1 and right > f):
            continue
        low = math.inf
        if left > -math.inf:
            low = left
        if right > -math.inf:
            low = min(low, right)
        ceiling[i] = math.inf if low == math.inf else f + MARGIN * (f - low) + tol
    order = np.argsort(-ceiling)
    for k in range(m):
        i = order[k]
        if ceiling[i] == -math.inf:
            break
        if ceiling[i] <= best[o] or ceiling[i] <= floor:
            continue
        if m == 1:
            continue
        if i == 0:
            a, fa, c, fc = x[0], F[0], x[1], F[1]
            b = a + GOLD * (c - a)
            _evaluate(b, ctx)
            fb = ctx.vals[o]
        elif i == m - 1:
            a, fa, c, fc = x[m - 2], F[m - 2], x[m - 1], F[m - 1]
            b = c - GOLD * (c - a)
            _evaluate(b, ctx)
            fb = ctx.vals[o]
        else:
            a, fa, b, fb, c, fc = x[i - 1], F[i - 1], x[i], F[i], x[i + 1], F[i + 1]
        peak = _golden(o, a, fa, b, fb, c, fc, tol, ctx)
        if 0 < i < m - 1 and peak != x[i]:
            # a second peak may hide on the other side of the grid angle: refine that half too
            j = i + 1 if peak < x[i] else i - 1
            if max(F[i], F[j]) + MARGIN * abs(F[j] - F[i]) + tol > best[o]:
                _half(o, x[min(i, j)], F[min(i, j)], x[max(i, j)], F[max(i, j)], tol, ctx)
    order = np.argsort(-kink)
    for k in range(m):
        i = order[k]
        if kink[i] == -math.inf:
            break
        if kink[i] <= best[o] or kink[i] <= floor:
            continue
        # a grid local maximum's bracket already covers the interval
        if ceiling[i] > -math.inf or ceiling[i + 1] > -math.inf:
            continue
        _half(o, x[i], F[i], x[i + 1], F[i + 1], tol, ctx)


@njit
def refine_assembly(reducer, x, grid, disk_clearance, lag_branch, lead_branch, use_tpdpm, tol_rad, tol_mm, row):
    """Refined summary row (N_REFINED,) of one reducer from its grid curves (module docstring).

    ``reducer`` prepared (:func:`engine.contact_numba.prepare`); ``grid``: its
    :data:`engine.records.OutputCurves` on the grid ``x`` (lag, lead, state used); ``disk_clearance``
    (N, m). Columns as :func:`engine.assembly_numba.grid_summary`, then the evaluations beyond the grid,
    then the angles of the extrema (:data:`N_REFINED`). ``lag_branch, lead_branch`` (m,): the contact (disk, pin) that sets the lag and lead at each grid
    angle (−1 where none), whose changes mark the kinks of −δ− and of the backlash.
    Interference, hole interference or binding met only between grid angles count as one angle.
    """
    lag, lead, state = grid.lag, grid.lead, grid.state
    grid_summary(lag, lead, state, disk_clearance, row)
    n_disks, m, npins = reducer.disks.Rg.shape[0], x.shape[0], reducer.ring.x.shape[0]
    vals = np.empty(N_OBJ)
    F = np.empty((N_OBJ, m))
    best = np.full(N_OBJ, -math.inf)
    arg = np.full(N_OBJ, math.nan)
    for i in range(m):
        gmin = math.inf
        for d in range(n_disks):
            gmin = min(gmin, disk_clearance[d, i])
        objectives(lag[i], lead[i], state[i], gmin, vals)
        for o in range(N_OBJ):
            F[o, i] = vals[o]
            if vals[o] > best[o]:
                best[o], arg[o] = vals[o], x[i]
    flags = np.zeros(4, np.int64)
    ctx = Refinement(reducer, use_tpdpm, new_angle_work(npins, n_disks), vals, best, arg, flags)
    tols = (tol_rad, tol_rad, tol_rad, tol_mm, tol_rad)
    untracked = np.full(m, -1, np.int64)
    both = np.empty(m, np.int64)
    for i in range(m):
        both[i] = -1 if lag_branch[i] < 0 or lead_branch[i] < 0 else lag_branch[i] * 4096 + lead_branch[i]
    for o in range(N_OBJ):
        # the overlap is refined only where the grid comes within its margin of binding
        floor = BINDING_FLOOR_RAD if o == 4 else -math.inf
        # kinks are maxima of the minimum-type objectives only: −δ− (lag contact) and the backlash (both)
        branch = lag_branch if o == 1 else (both if o == 2 else untracked)
        refine_objective(o, x, F[o], branch, tols[o], floor, ctx)
    if not math.isnan(row[0]):  # KE and backlash over the free angles, where the grid has any
        row[0] = (best[0] + best[1]) * RAD_TO_ARCSEC
        row[1] = best[2] * RAD_TO_ARCSEC
    if not math.isnan(row[6]):
        row[6] = -best[3]
    if row[2] == 0 and (flags[0] or row[6] < -INTERFERENCE_TOL_MM):
        row[2] = 1
    if row[3] == 0 and flags[1]:
        row[3] = 1
    if row[4] == 0 and flags[2]:
        row[4] = 1
    if row[4] > 0:
        row[5] = best[4] * RAD_TO_ARCSEC
    row[N_SUMMARY] = flags[3]
    for o in range(4):
        row[ARG_COLUMN + o] = arg[o]


@njit
def contact_branches(disks_out, out, lag_branch, lead_branch):
    """Fill the contact ids (disk·64 + pin, −1: none) that set the output's lag and lead at each angle."""
    at_lag, at_lead = out.disk_at_lag, out.disk_at_lead
    for i in range(at_lag.shape[0]):
        lag_branch[i] = -1 if at_lag[i] == 0 else at_lag[i] * 64 + disks_out.pin_lag[at_lag[i] - 1, i]
        lead_branch[i] = -1 if at_lead[i] == 0 else at_lead[i] * 64 + disks_out.pin_lead[at_lead[i] - 1, i]


#: the overlap objective δ− − δ+ is refined only for candidates whose ceiling exceeds this (rad):
#: the binding tolerance (engine.assembly_numba.BINDING_TOL_RAD)
BINDING_FLOOR_RAD = 1e-13
