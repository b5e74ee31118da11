"""Kernels of an assembly: N phased disks on one pin ring, an ideal or an output-pin output.

Conventions (docs/assemblies.md, DESIGN.md §8). Disk d = 0..N−1 (disk d + 1 in case files) is analysed
exactly like the single disk (``exact_curves`` / ``tpdpm_curves``, unchanged) at crank angle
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

import numpy as np

from .accelerate import njit
from .errors import INTERFERENCE_TOL_MM
from .exact_numba import exact_angle, exact_curves, max_trochoid_curvature
from .tpdpm_numba import tpdpm_angle, tpdpm_curves

FREE, INTERFERING, HOLE_INTERFERING, BINDING = 0, 1, 2, 3
#: the output binds when its lag exceeds its lead by more than this (rad, ~2e-8″)
BINDING_TOL_RAD = 1e-13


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
def combine_curves(disk_lag, disk_lead, input_rad, nc, ea, crank_offset, output_shift, has_output, wx, wy, w_len,
                   w_arg, wr, hx, hy, hr, hole_lo, hole_hi, lag, lead, disk_at_lag, disk_at_lead, state):
    """The output's interval at every input angle from the disks' intervals (module docstring).

    ``disk_lag, disk_lead`` (N, m): each disk's lag and lead in its own coordinates (rad, NaN where it
    interferes); ``w_len, w_arg``: the output pins' centres in polar form. Fills ``hole_lo, hole_hi``
    (N, m) with each disk's hole interval at its theoretical position (NaN without output mechanism)
    and, per angle, the output's lag and lead (rad, output coordinates; NaN unless free or binding),
    the disks that set them (1-based, 0 if none) and the state (FREE, INTERFERING, HOLE_INTERFERING,
    BINDING: lag > lead + BINDING_TOL_RAD).

    A disk's hole interval is :func:`hole_interval`'s, bit for bit: per position (theoretical, lag
    end, lead end) every pin's :func:`_edge_tangents` in one loop without calls or branches (it is
    vectorised), intersected by :func:`_tangent_interval`, one arctangent per end used (both at the
    theoretical position, u− at the lag end, u+ at the lead end); what that leaves undecided goes to
    :func:`hole_interval_arcs` as in :func:`hole_interval`.
    """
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
def assembly_curves(pin_x, pin_y, pin_r, Rg, rg, eg, ea, teeth, nc, crank_offset, output_shift,
                    has_output, wx, wy, wr, hx, hy, hr, input_rad, use_tpdpm,
                    disk_lag, disk_lead, disk_pin_lag, disk_pin_lead, disk_clearance, hole_lo, hole_hi,
                    lag, lead, disk_at_lag, disk_at_lead, state):
    """Fill the disks' and the output's curves of one assembly at every input angle.

    Disk arrays (``Rg, rg, eg, ea, crank_offset, output_shift``: (N,); ``teeth``: (N, nc)); output
    mechanism ``wx, wy, wr`` (nw,) and ``hx, hy, hr`` (N, nw), ignored unless ``has_output``. Filled:
    per disk (N, m) lag/lead in its own coordinates (rad, NaN interfering), contact pins, min clearance
    (mm), the hole interval at its theoretical position (rad, NaN without output mechanism); per angle
    the output's lag/lead (rad, output coordinates; NaN when interfering, lag > lead when binding), the
    disks (1-based, 0 if none) that set them and the state (module docstring).
    """
    n_disks = Rg.shape[0]
    m = input_rad.shape[0]
    phi = np.empty(m)
    w_len, w_arg = np.empty(wx.shape[0]), np.empty(wx.shape[0])
    for k in range(wx.shape[0]):
        w_len[k], w_arg[k] = math.hypot(wx[k], wy[k]), math.atan2(wy[k], wx[k])
    for d in range(n_disks):
        for i in range(m):
            phi[i] = input_rad[i] + crank_offset[d]
        if use_tpdpm:
            tpdpm_curves(pin_x, pin_y, pin_r, Rg[d], rg[d], eg[d], ea[d], teeth[d], nc, phi,
                         disk_lag[d], disk_lead[d], disk_pin_lag[d], disk_pin_lead[d], disk_clearance[d])
        else:
            exact_curves(pin_x, pin_y, pin_r, Rg[d], rg[d], eg[d], ea[d], teeth[d], nc, phi,
                         disk_lag[d], disk_lead[d], disk_pin_lag[d], disk_pin_lead[d], disk_clearance[d])
    combine_curves(disk_lag, disk_lead, input_rad, nc, ea, crank_offset, output_shift, has_output, wx, wy, w_len, w_arg,
                   wr, hx, hy, hr, hole_lo, hole_hi, lag, lead, disk_at_lag, disk_at_lead, state)


#: rows of the scratch array of :func:`assembly_angle` (one per pin each): exact g, dg/dδ, foot;
#: TPDPM base, radius, ux, uy, dist0
WORK_ROWS = 8


@njit
def disk_constants(Rg, eg, teeth, nc, kappa, has_pitch):
    """Fill each disk's trochoid curvature bound and pitch-error flag (the exact kernel's per-disk constants)."""
    for d in range(Rg.shape[0]):
        kappa[d] = max_trochoid_curvature(Rg[d], eg[d], nc)
        has_pitch[d] = False
        for k in range(teeth.shape[1]):
            if teeth[d, k] != teeth[d, 0]:
                has_pitch[d] = True


@njit
def assembly_angle(pin_x, pin_y, pin_r, Rg, rg, eg, ea, teeth, nc, crank_offset, output_shift,
                   has_output, wx, wy, w_len, w_arg, wr, hx, hy, hr, phi1, use_tpdpm, kappa, has_pitch,
                   work, tpdpm_state, disk_lag, disk_lead, hole_lo, hole_hi):
    """The output at one input angle φ1 (rad): (lag, lead, state, min clearance mm over the disks).

    The same model as one column of :func:`assembly_curves` (each disk's single-angle kernel, no warm
    start; then :func:`combine_curves` on one column); state FREE, INTERFERING, HOLE_INTERFERING or BINDING, lag and
    lead NaN unless FREE or BINDING. ``kappa, has_pitch`` from :func:`disk_constants`; ``work``
    (WORK_ROWS, np) and ``tpdpm_state`` (3,) are scratch; ``disk_lag, disk_lead, hole_lo, hole_hi``
    (N,) are filled.
    """
    gmin = math.inf
    for d in range(Rg.shape[0]):
        phi_d = phi1 + crank_offset[d]
        if use_tpdpm:
            a, b, _, _, c = tpdpm_angle(pin_x, pin_y, pin_r, Rg[d], rg[d], eg[d], ea[d], teeth[d], nc, phi_d,
                                        work[3], work[4], work[5], work[6], work[7], tpdpm_state)
        else:
            a, b, _, _, c = exact_angle(pin_x, pin_y, pin_r, Rg[d], rg[d], eg[d], ea[d], teeth[d], has_pitch[d], nc,
                                        phi_d, kappa[d], work[0], work[1], work[2], False)
        disk_lag[d], disk_lead[d] = a, b
        gmin = min(gmin, c)
    lag, lead, st = combine_angle(disk_lag, disk_lead, phi1, nc, ea, crank_offset, output_shift, has_output, wx, wy,
                                  w_len, w_arg, wr, hx, hy, hr, hole_lo, hole_hi)
    return lag, lead, st, gmin


@njit
def combine_angle(disk_lag, disk_lead, phi1, nc, ea, crank_offset, output_shift, has_output, wx, wy, w_len, w_arg,
                  wr, hx, hy, hr, hole_lo, hole_hi):
    """:func:`combine_curves` at one input angle φ1 (rad): the output's (lag, lead, state) from the disks'
    ``disk_lag, disk_lead`` (N,); fills ``hole_lo, hole_hi`` (N,)."""
    n = disk_lag.shape[0]
    out, at = np.empty((3, 1)), np.empty((3, 1), np.int64)
    out[2, 0] = phi1
    combine_curves(disk_lag.reshape((n, 1)), disk_lead.reshape((n, 1)), out[2], nc, ea, crank_offset, output_shift,
                   has_output, wx, wy, w_len, w_arg, wr, hx, hy, hr, hole_lo.reshape((n, 1)), hole_hi.reshape((n, 1)),
                   out[0], out[1], at[0], at[1], at[2])
    return out[0, 0], out[1, 0], at[2, 0]
