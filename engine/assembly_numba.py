"""Kernels of an assembly: N phased disks on one pin ring, an ideal or an output-pin output.

Every reducer is an assembly (engine/records.py): the single disk is N = 1 with the ideal output, a
traced disk one whose profile record is a trace. Conventions (docs/assemblies.md, DESIGN.md §8). Disk
d = 0..N−1 (disk d + 1 in case files) is analysed by the one exact solver or TPDPM at crank angle
φ_d = φ1 + ``crank_offset[d]`` (= φ1 + 2πd/N + ε_d), with its own profile, pitch and eccentricity. Its
free interval [δ−_d, δ+_d] is measured from φ_d/nc; in the output's coordinates (the output's rotation
from φ1/nc, clockwise positive) it is [δ−_d, δ+_d] + ``output_shift[d]`` (= ε_d/nc): the mounting offset
2πd/(N·nc) that makes disk d mesh at φ_d is part of the disk, not of the output.

Ideal output: the disks are rigid with the output, lag = max_d, lead = min_d.

Output-pin mechanism: output pin m of the flange has centre A_m (flange frame) and radius rw_m; hole m
of disk d has centre H_dm, radius rh_dm, in the disk's frame aligned with the flange's when the disk's
output coordinate is 0 (nominally H_dm = A_m). With the disk at output coordinate x and the output at
y = x + u, pin m lies in its hole iff |Rot(−u)·A_m − B_dm(x)| ≤ rh_dm − rw_m, where
B_dm(x) = H_dm + Rot(φ1/nc + x)·O_c,d and O_c,d = ea_d·(cos φ_d, sin φ_d) is the disk centre (fixed
frame). For a pin this is cos(α_m − u) ≥ κ_m with α_m = arg A_m − arg B_dm: an arc of u, solved in
closed form (no linearisation); the hole interval [u−, u+] is the intersection of the nw arcs. The
output's interval for disk d is the exact projection {x + u : x ∈ [δ−_d, δ+_d] (output coordinates),
u ∈ hole interval at x}; the hole interval moves with x only through the eccentricity vector turning with
the disk (|du±/dx| < 1 but within a fraction of a µm of a pin's tangency to its hole), so it is
[δ−_d + u−(δ−_d), δ+_d + u+(δ+_d)].
The output's interval is the intersection over disks.

Per angle a state: 0 free, 1 a disk interferes with the pin ring, 2 a disk's holes cannot all hold
their pins (no common u at the disk's theoretical position), 3 binding (output lag > lead).
"""
import math
from collections import namedtuple

import numpy as np

from .accelerate import njit
from .contact_numba import disk_profile, prepare
from .errors import INTERFERENCE_TOL_MM
from .exact_numba import ExactWork, exact_angle, exact_curves
from .records import RAD_TO_ARCSEC, DiskCurves, OutputCurves
from .tpdpm_numba import TpdpmWork, tpdpm_angle, tpdpm_curves

FREE, INTERFERING, HOLE_INTERFERING, BINDING = 0, 1, 2, 3
#: the output binds when its lag exceeds its lead by more than this (rad, ~2e-8″)
BINDING_TOL_RAD = 1e-13
#: summary row: max KE ″, max backlash ″, interfering angles, hole-interfering angles, binding angles,
#: max binding overlap ″, min clearance mm (engine.assembly_batch.SUMMARY_COLUMNS)
N_SUMMARY = 7


@njit
def _pin_arc(a, arg_a, bx, by, c):
    """The arc of u with |Rot(−u)·A − B| ≤ c, A of length ``a`` and angle ``arg_a``: (centre α,
    half-width); half-width −1 when empty, inf when every u fits."""
    b = math.sqrt(bx * bx + by * by)
    diff = abs(a - b)
    if diff > c:
        return 0.0, -1.0
    if c >= a + b:
        return 0.0, math.inf
    # cos(α − u) ≥ κ with 1 − κ = (c² − (a − b)²)/(2ab): half-width 2·asin(√((c−|a−b|)(c+|a−b|)/(4ab)))
    half = 2.0 * math.asin(min(math.sqrt((c - diff) * (c + diff) / (4.0 * a * b)), 1.0))
    alpha = arg_a - math.atan2(by, bx)
    if alpha > math.pi:
        alpha -= 2.0 * math.pi
    elif alpha <= -math.pi:
        alpha += 2.0 * math.pi
    return alpha, half


@njit
def _edge_tangents(ax, ay, a, bx, by, c):
    """tan of the arc ends α ∓ half of :func:`_pin_arc`, without its atan2 and asin: the ends are
    arg A − arg(Rot(±half)·B), their tangents cross/dot of A with the turned B (cos and sin of the
    half-width from s = sin(half/2)). Returns (tan lower, tan upper, flag): flag 0 ok, 1 every u fits,
    2 not decided here (an empty arc, or an end beyond ±π/2)."""
    b = math.sqrt(bx * bx + by * by)
    diff = abs(a - b)
    if diff > c:
        return 0.0, 0.0, 2
    if c >= a + b:
        return -math.inf, math.inf, 1
    s2 = (c - diff) * (c + diff) / (4.0 * a * b)
    ch = 1.0 - 2.0 * s2
    sh = 2.0 * math.sqrt(max(s2 * (1.0 - s2), 0.0))
    lx, ly = bx * ch - by * sh, bx * sh + by * ch  # Rot(+half)·B: the lower end
    ux, uy = bx * ch + by * sh, -bx * sh + by * ch  # Rot(−half)·B: the upper end
    dl = lx * ax + ly * ay
    du = ux * ax + uy * ay
    if dl <= 0.0 or du <= 0.0:
        return 0.0, 0.0, 2
    return (lx * ay - ly * ax) / dl, (ux * ay - uy * ax) / du, 0


@njit
def hole_interval(wx, wy, w_len, w_arg, wr, hx, hy, hr, vx, vy):
    """:func:`hole_interval_arcs` (same arguments, with the output pins' Cartesian centres ``wx, wy``
    first), fast path: the arcs' ends compared by their tangents (ends within ±π/2, monotone), one
    arctangent per end. Empty, tangent or very wide arcs go to :func:`hole_interval_arcs`. The one-call
    form of what :func:`combine_curves` computes inline (same operations, same bits)."""
    lo, hi = -math.inf, math.inf
    for m in range(w_len.shape[0]):
        tl, tu, flag = _edge_tangents(wx[m], wy[m], w_len[m], hx[m] + vx, hy[m] + vy, hr[m] - wr[m])
        if flag == 2:
            return hole_interval_arcs(w_len, w_arg, wr, hx, hy, hr, vx, vy)
        lo, hi = max(lo, tl), min(hi, tu)
    if lo > hi:
        return hole_interval_arcs(w_len, w_arg, wr, hx, hy, hr, vx, vy)
    return (math.atan(lo) if lo > -math.inf else -math.inf), (math.atan(hi) if hi < math.inf else math.inf), True


@njit
def hole_interval_arcs(w_len, w_arg, wr, hx, hy, hr, vx, vy):
    """Free relative rotation u = y − x (rad, output minus disk, clockwise positive) of one disk's holes.

    ``w_len, w_arg, wr``: output pin centres (flange frame, polar: length and angle) and radii;
    ``hx, hy, hr``: the disk's hole centres and radii (disk frame aligned with the flange at u = 0);
    ``(vx, vy)`` = Rot(φ1/nc + x)·O_c. Returns (u−, u+, ok). ok is False when no u keeps every pin
    within its hole's clearance rh − rw + 1e-12 mm (the interference tolerance, in mm as for the pin
    ring); when only that tolerance makes them fit (a pin tangent to its hole, as with zero clearance)
    the interval is the single point midway between the arcs' ends.
    """
    lo, hi = -math.inf, math.inf
    tight = False
    for m in range(w_len.shape[0]):
        alpha, half = _pin_arc(w_len[m], w_arg[m], hx[m] + vx, hy[m] + vy, hr[m] - wr[m])
        if half < 0.0:
            tight = True
            half = 0.0
        lo, hi = max(lo, alpha - half), min(hi, alpha + half)
    if not tight and lo <= hi:
        return lo, hi, True
    # within the tolerance? the same arcs with the clearance widened by it
    lo_t, hi_t = -math.inf, math.inf
    for m in range(w_len.shape[0]):
        alpha, half = _pin_arc(w_len[m], w_arg[m], hx[m] + vx, hy[m] + vy, hr[m] - wr[m] + INTERFERENCE_TOL_MM)
        if half < 0.0:
            return math.nan, math.nan, False
        lo_t, hi_t = max(lo_t, alpha - half), min(hi_t, alpha + half)
    if lo_t > hi_t:
        return lo_t, hi_t, False
    if lo > hi:
        mid = 0.5 * (lo + hi)
        return mid, mid, True
    return lo, hi, True


@njit
def _eccentric_at(ea, phi_d, theta):
    """Rot(θ)·O_c for the disk centre O_c = ea·(cos φ_d, sin φ_d)."""
    return ea * math.cos(phi_d + theta), ea * math.sin(phi_d + theta)


#: positions of a disk at which its holes are evaluated (the theoretical one, the lag end, the lead
#: end) and rows per position of the hole scratch array (tan of each pin's lower and upper arc end,
#: its flag), see :func:`combine_curves`
HOLE_POSITIONS, HOLE_ROWS = 3, 3


@njit
def _tangent_interval(t):
    """Intersection of the arcs of one position, ``t`` (HOLE_ROWS, nw) from :func:`combine_curves`: (tan u−,
    tan u+, decided) as in :func:`hole_interval`; not decided (a pin :func:`_edge_tangents` leaves
    undecided, or an empty intersection) means the arc path."""
    lo, hi = -math.inf, math.inf
    for m in range(t.shape[1]):
        f = t[2, m]
        if f == 2.0:
            return lo, hi, False
        if f == 0.0:
            lo, hi = max(lo, t[0, m]), min(hi, t[1, m])
    return lo, hi, lo <= hi


@njit
def _atan_end(t):
    """The arc end from its tangent (±inf where every u fits), as :func:`hole_interval` returns it."""
    if t == -math.inf or t == math.inf:
        return t
    return math.atan(t)


@njit
def combine_curves(reducer, input_rad, disk_lag, disk_lead, out):
    """The output's interval at every input angle from the disks' intervals (module docstring).

    ``disk_lag, disk_lead`` (N, m): each disk's lag and lead in its own coordinates (rad, NaN where it
    interferes); ``reducer.output.w_len, w_arg`` (the output pins' centres in polar form) filled. Fills
    ``out`` (:data:`engine.records.OutputCurves`): ``hole_lo, hole_hi`` (N, m) with each disk's hole
    interval at its theoretical position (NaN without output mechanism) and, per angle, the output's lag
    and lead (rad, output coordinates; NaN unless free or binding), the disks that set them (1-based, 0
    if none) and the state (FREE, INTERFERING, HOLE_INTERFERING, BINDING: lag > lead + BINDING_TOL_RAD).

    A disk's hole interval is :func:`hole_interval`'s, bit for bit: per position (theoretical, lag
    end, lead end) every pin's :func:`_edge_tangents` in one loop without calls or branches (it is
    vectorised), intersected by :func:`_tangent_interval`, one arctangent per end used (both at the
    theoretical position, u− at the lag end, u+ at the lead end); what that leaves undecided goes to
    :func:`hole_interval_arcs` as in :func:`hole_interval`.
    """
    nc, disks, output = reducer.ring.nc, reducer.disks, reducer.output
    ea, crank_offset, output_shift = disks.ea, disks.crank_offset, disks.output_shift
    has_output, wx, wy, w_len, w_arg, wr = output.has_output, output.wx, output.wy, output.w_len, output.w_arg, output.wr
    hx, hy, hr = output.hx, output.hy, output.hr
    hole_lo, hole_hi, lag, lead = out.hole_lo, out.hole_hi, out.lag, out.lead
    disk_at_lag, disk_at_lead, state = out.disk_at_lag, out.disk_at_lead, out.state
    n_disks, nw = disk_lag.shape[0], wx.shape[0]
    work = np.empty((HOLE_POSITIONS, HOLE_ROWS, nw))
    x = np.empty(HOLE_POSITIONS)
    for i in range(input_rad.shape[0]):
        phi1 = input_rad[i]
        theta = phi1 / nc
        lo, hi = -math.inf, math.inf
        d_lo, d_hi = 0, 0
        st = FREE
        for d in range(n_disks):
            hole_lo[d, i] = math.nan
            hole_hi[d, i] = math.nan
            a = disk_lag[d, i]
            b = disk_lead[d, i]
            if math.isnan(a) or math.isnan(b):
                st = INTERFERING
                continue
            a += output_shift[d]
            b += output_shift[d]
            if has_output:
                phi_d = phi1 + crank_offset[d]
                x[0], x[1], x[2] = output_shift[d], a, b
                for p in range(HOLE_POSITIONS):
                    vx, vy = _eccentric_at(ea[d], phi_d, theta + x[p])
                    for m in range(nw):  # _edge_tangents, without branches
                        aw, c = w_len[m], hr[d, m] - wr[m]
                        ax, ay = wx[m], wy[m]
                        bx, by = hx[d, m] + vx, hy[d, m] + vy
                        bb = math.sqrt(bx * bx + by * by)
                        diff = abs(aw - bb)
                        s2 = (c - diff) * (c + diff) / (4.0 * aw * bb)
                        ch = 1.0 - 2.0 * s2
                        sh = 2.0 * math.sqrt(max(s2 * (1.0 - s2), 0.0))
                        lx, ly = bx * ch - by * sh, bx * sh + by * ch
                        ux, uy = bx * ch + by * sh, -bx * sh + by * ch
                        dl = lx * ax + ly * ay
                        du = ux * ax + uy * ay
                        work[p, 0, m] = (lx * ay - ly * ax) / dl
                        work[p, 1, m] = (ux * ay - uy * ax) / du
                        wide = c >= aw + bb
                        bad = diff > c or (not wide and (dl <= 0.0 or du <= 0.0))
                        work[p, 2, m] = 2.0 if bad else (1.0 if wide else 0.0)
                t_lo, t_hi, fast = _tangent_interval(work[0])
                if fast:
                    u_lo, u_hi, ok = _atan_end(t_lo), _atan_end(t_hi), True
                else:
                    vx, vy = _eccentric_at(ea[d], phi_d, theta + x[0])
                    u_lo, u_hi, ok = hole_interval_arcs(w_len, w_arg, wr, hx[d], hy[d], hr[d], vx, vy)
                hole_lo[d, i], hole_hi[d, i] = u_lo, u_hi
                if not ok:
                    if st == FREE:
                        st = HOLE_INTERFERING
                    continue
                t_lo, _, fast = _tangent_interval(work[1])
                if fast:
                    a += _atan_end(t_lo)
                else:
                    vx, vy = _eccentric_at(ea[d], phi_d, theta + x[1])
                    ua, _, ok_a = hole_interval_arcs(w_len, w_arg, wr, hx[d], hy[d], hr[d], vx, vy)
                    a += ua if ok_a else u_lo
                _, t_hi, fast = _tangent_interval(work[2])
                if fast:
                    b += _atan_end(t_hi)
                else:
                    vx, vy = _eccentric_at(ea[d], phi_d, theta + x[2])
                    _, ub, ok_b = hole_interval_arcs(w_len, w_arg, wr, hx[d], hy[d], hr[d], vx, vy)
                    b += ub if ok_b else u_hi
            if a > lo:
                lo, d_lo = a, d + 1
            if b < hi:
                hi, d_hi = b, d + 1
        if st != FREE:
            lag[i], lead[i] = math.nan, math.nan
            disk_at_lag[i], disk_at_lead[i] = 0, 0
        else:
            lag[i], lead[i] = lo, hi
            disk_at_lag[i], disk_at_lead[i] = d_lo, d_hi
            if lo > hi + BINDING_TOL_RAD:
                st = BINDING
        state[i] = st


@njit
def combine_angle(reducer, phi1, disk_lag, disk_lead, hole_lo, hole_hi):
    """:func:`combine_curves` at one input angle φ1 (rad): the output's (lag, lead, state) from the disks'
    ``disk_lag, disk_lead`` (N,); fills ``hole_lo, hole_hi`` (N,)."""
    n = disk_lag.shape[0]
    out = OutputCurves(np.empty(1), np.empty(1), np.empty(1, np.int64), np.empty(1, np.int64), np.empty(1, np.int64),
                       hole_lo.reshape((n, 1)), hole_hi.reshape((n, 1)))
    x = np.empty(1)
    x[0] = phi1
    combine_curves(reducer, x, disk_lag.reshape((n, 1)), disk_lead.reshape((n, 1)), out)
    return out.lag[0], out.lead[0], out.state[0]


@njit
def disk_curves(reducer, d, input_rad, use_tpdpm, out):
    """Disk ``d``'s curves at crank angles φ1 + crank_offset[d] into ``out`` (a
    :data:`engine.records.DiskCurves` of (m,) arrays), by the exact solver or TPDPM on its profile."""
    prof = disk_profile(reducer, d)
    phi = np.empty(input_rad.shape[0])
    for i in range(input_rad.shape[0]):
        phi[i] = input_rad[i] + reducer.disks.crank_offset[d]
    if use_tpdpm:
        tpdpm_curves(prof, reducer.ring, reducer.disks.ea[d], phi, out)
    else:
        exact_curves(prof, reducer.ring, reducer.disks.ea[d], phi, out)


@njit
def assembly_curves(reducer, input_rad, use_tpdpm, disks_out, out):
    """Fill the disks' and the output's curves of one reducer at every input angle.

    ``reducer``: an :data:`engine.records.Reducer` (filled by :func:`engine.contact_numba.prepare`
    here). Filled: ``disks_out`` (:data:`engine.records.DiskCurves`, (N, m)) per disk lag/lead in its
    own coordinates (rad, NaN interfering), contact pins, min clearance (mm); ``out``
    (:data:`engine.records.OutputCurves`) the hole interval at each disk's theoretical position (rad,
    NaN without output mechanism), per angle the output's lag/lead (rad, output coordinates; NaN when
    interfering, lag > lead when binding), the disks (1-based, 0 if none) that set them and the state
    (module docstring).
    """
    prepare(reducer)
    for d in range(reducer.disks.Rg.shape[0]):
        disk_curves(reducer, d, input_rad, use_tpdpm, DiskCurves(disks_out.lag[d], disks_out.lead[d],
                                                                 disks_out.pin_lag[d], disks_out.pin_lead[d],
                                                                 disks_out.clearance[d]))
    combine_curves(reducer, input_rad, disks_out.lag, disks_out.lead, out)


#: scratch of :func:`assembly_angle`: each solver's per-pin work and the disks' lag, lead and hole
#: intervals at the angle (N,)
AngleWork = namedtuple("AngleWork", ["exact", "tpdpm", "disk_lag", "disk_lead", "hole_lo", "hole_hi"])


def angle_work(npins: int, disks: int) -> AngleWork:
    return AngleWork(ExactWork(np.empty(npins), np.empty(npins), np.empty(npins)),
                     TpdpmWork(np.empty(npins), np.empty(npins), np.empty(npins), np.empty(npins), np.empty(npins),
                               np.empty(3)),
                     np.empty(disks), np.empty(disks), np.empty(disks), np.empty(disks))


@njit
def new_angle_work(npins, disks):
    """:func:`angle_work` inside the kernels."""
    return AngleWork(ExactWork(np.empty(npins), np.empty(npins), np.empty(npins)),
                     TpdpmWork(np.empty(npins), np.empty(npins), np.empty(npins), np.empty(npins), np.empty(npins),
                               np.empty(3)),
                     np.empty(disks), np.empty(disks), np.empty(disks), np.empty(disks))


@njit
def assembly_angle(reducer, phi1, use_tpdpm, work):
    """The output at one input angle φ1 (rad): (lag, lead, state, min clearance mm over the disks).

    The same model as one column of :func:`assembly_curves` (each disk's single-angle kernel, no warm
    start; then :func:`combine_curves` on one column); state FREE, INTERFERING, HOLE_INTERFERING or
    BINDING, lag and lead NaN unless FREE or BINDING. ``reducer`` prepared
    (:func:`engine.contact_numba.prepare`); ``work`` an :data:`AngleWork`, whose ``disk_lag, disk_lead,
    hole_lo, hole_hi`` (N,) are filled.
    """
    gmin = math.inf
    disks = reducer.disks
    for d in range(disks.Rg.shape[0]):
        prof = disk_profile(reducer, d)
        phi_d = phi1 + disks.crank_offset[d]
        if use_tpdpm:
            a, b, _, _, c = tpdpm_angle(prof, reducer.ring, disks.ea[d], phi_d, work.tpdpm)
        else:
            a, b, _, _, c = exact_angle(prof, reducer.ring, disks.ea[d], phi_d, work.exact, False)
        work.disk_lag[d], work.disk_lead[d] = a, b
        gmin = min(gmin, c)
    lag, lead, st = combine_angle(reducer, phi1, work.disk_lag, work.disk_lead, work.hole_lo, work.hole_hi)
    return lag, lead, st, gmin


@njit
def grid_summary(lag, lead, state, disk_clearance, row):
    """Fill ``row`` (N_SUMMARY,) from one reducer's output curves on the grid.

    Max KE = max − min of the lag over free angles, max backlash = max of lead − lag there (NaN when
    no angle is free); interfering angles count pin-ring and hole interference; the binding overlap
    is the largest lag − lead over binding angles (NaN when none); the min clearance is the smallest
    of every disk's clearance at every angle (NaN if any is NaN, as numpy's min).
    """
    lag_hi, lag_lo, bl, overlap = -math.inf, math.inf, -math.inf, -math.inf
    n_free, n_bad, n_hole, n_bind = 0, 0, 0, 0
    for i in range(state.shape[0]):
        st = state[i]
        if st == FREE:
            n_free += 1
            lag_hi = max(lag_hi, lag[i])
            lag_lo = min(lag_lo, lag[i])
            bl = max(bl, lead[i] - lag[i])
        elif st == BINDING:
            n_bind += 1
            overlap = max(overlap, lag[i] - lead[i])
        elif st == INTERFERING or st == HOLE_INTERFERING:
            n_bad += 1
            if st == HOLE_INTERFERING:
                n_hole += 1
    clearance = math.inf
    for d in range(disk_clearance.shape[0]):
        for i in range(disk_clearance.shape[1]):
            c = disk_clearance[d, i]
            if math.isnan(c):
                clearance = math.nan
                break
            clearance = min(clearance, c)
        if math.isnan(clearance):
            break
    row[0] = (lag_hi - lag_lo) * RAD_TO_ARCSEC if n_free else math.nan
    row[1] = bl * RAD_TO_ARCSEC if n_free else math.nan
    row[2] = n_bad
    row[3] = n_hole
    row[4] = n_bind
    row[5] = overlap * RAD_TO_ARCSEC if n_bind else math.nan
    row[6] = clearance
