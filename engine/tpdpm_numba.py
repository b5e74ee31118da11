"""TPDPM, the thesis's Tooth Profile Discrete Point Method (§2.6–2.7), as a numba kernel.

The profile near each pin is replaced by discrete points and the output by discrete candidate
angles; a candidate output is *interfering* when any discrete point lies inside any pin, and the
result is the last non-interfering candidate met when turning the disk away from its theoretical
position. Two stages: candidates every 10″ over ±0.2° (0.2° in 72 intervals, widened 0.2° at a
time up to 1.6° when no candidate interferes), then every 0.1″ over the 10″ after the stage-1
output (10″ in 100 intervals).

Points the thesis leaves open, and how they are resolved here:
- *Which discrete points.* For pin j the points sit on the modified profile at trochoid parameters
  φ_j + m·h_p, m ∈ ℤ, anchored at the pin's theoretical contact point φ_j = −nc·ψ_j − φ1 (Eq. 2.18a
  with the unmodified parameter, as §2.6.1 says). The spacing h_p = nc·h_out makes the m-th point the
  one facing the pin after m output steps: that is the thesis's approach line (Fig. 2-18, the i-th
  point paired with the i-th output). Stage-2 points are anchored at the stage-1 nearest point.
- *Interference on every candidate.* The thesis tests only the paired point, which is why its error
  grows beyond 1″ with large KE (§3.4). Here each candidate tests, for every pin, the discrete point
  nearest that pin, found by a discrete descent that starts at the paired point; near a valley a
  second descent searches the tooth across it (the two flanks are turned by different pitch angles,
  so a pin in the valley may see one local minimum on each). A pin whose distance
  margin D exceeds what |c|·h_out per step can consume is provably clear for the next D/(|c|·h_out)
  candidates (the pin centre moves |c|·h_out per step) and is not re-measured until then.
- *Teeth with pitch error.* Each discrete point belongs to the tooth holding its parameter and is
  turned with it.
- *Result.* The last non-interfering candidate (biased towards δ = 0 by at most 0.1″), its contact pin
  the one that interferes at the next candidate. Interfering positions (δ = 0 interferes) give NaN.
- *Traced profiles.* The same method with the discrete points taken on the splines (the measured
  points refined to the method's resolution: 0.1″ of output is 1″·nc of φ); no tooth is turned and
  the descent does not search across valleys (engine/contact_numba.py).
"""
import math
from collections import namedtuple

import numpy as np

from .accelerate import njit
from .contact_numba import facing_point, searches_across_valleys, tooth_turn
from .errors import INTERFERENCE_TOL_MM
from .profile_numba import TWO_PI, nominal_contact_parameter

STAGE1_STEP_RAD = 0.2 * math.pi / 180.0 / 72.0  # 10″
STAGE1_STEPS = 72
STAGE1_MAX_WIDENINGS = 8
STAGE2_STEP_RAD = STAGE1_STEP_RAD / 100.0  # 0.1″
STAGE2_STEPS = 100
#: a descent ending this close (rad of φ) to a valley also searches the tooth across it
VALLEY_SEARCH_RAD = 0.1

#: per-pin scratch at one input angle: nearest stage-1 point ``base``, pin-centre radius, u = P − O_c,
#: margin at δ = 0; ``state`` (3,) caches the pin centre in the disk frame for the last tooth seen
TpdpmWork = namedtuple("TpdpmWork", ["base", "radius", "ux", "uy", "dist0", "state"])
#: one scan's per-pin state: anchor, nearest index and the candidate it was measured at, margin there,
#: the candidate until which the pin is provably clear
Scan = namedtuple("Scan", ["base", "best_m", "last", "dist", "next_check"])


def tpdpm_work(npins: int) -> TpdpmWork:
    return TpdpmWork(np.empty(npins), np.empty(npins), np.empty(npins), np.empty(npins), np.empty(npins), np.empty(3))


@njit
def _distance(prof, ux, uy, r, out_angle, phi, state):
    """Distance (mm) from the pin to the discrete profile point at parameter φ, minus the pin radius.

    ``u = P − O_c``; the point belongs to (and turns with) the tooth holding φ. ``state`` caches the
    pin centre in the disk frame for the last tooth seen: [tooth, cx, cy].
    """
    k, theta = tooth_turn(prof, phi)
    if k != int(state[0]):
        a = out_angle - theta
        ca, sa = math.cos(a), math.sin(a)
        state[0], state[1], state[2] = k, ca * ux - sa * uy, sa * ux + ca * uy
    qx, qy = facing_point(prof, phi)
    return math.hypot(state[1] - qx, state[2] - qy) - r


@njit
def _nearest_point(prof, ux, uy, r, out_angle, base, h, m, state):
    """Discrete descent from point index m to the nearest point, on both sides of a near valley.

    The two flanks of a valley belong to two teeth, each turned by its own pitch angle: a pin in
    the valley may see one local minimum of the distance on each tooth. When the descent ends
    within VALLEY_SEARCH_RAD of a valley, a second descent starts at the first point across it,
    moving away from the valley, and the nearer of the two is kept. Returns (index, distance − r).
    """
    state[0] = -1.0
    best, fbest = _descend(prof, ux, uy, r, out_angle, base, h, m, state)
    if not searches_across_valleys(prof):
        return best, fbest
    phi = base + best * h
    valley = TWO_PI * math.floor(phi / TWO_PI + 0.5)
    if abs(phi - valley) < VALLEY_SEARCH_RAD:
        across = int(math.ceil((valley - base) / h))  # first point on the upper tooth
        if phi >= valley:
            across -= 1  # last point on the lower tooth
        away = 1 if phi < valley else -1
        m2 = across
        f2 = _distance(prof, ux, uy, r, out_angle, base + m2 * h, state)
        fa = _distance(prof, ux, uy, r, out_angle, base + (m2 + away) * h, state)
        if fa < f2:  # descend on the tooth across, leaving the valley
            m2, f2 = _descend(prof, ux, uy, r, out_angle, base, h, m2 + away, state)
        if f2 < fbest:
            return m2, f2
    return best, fbest


@njit
def _descend(prof, ux, uy, r, out_angle, base, h, m, state):
    """Discrete descent from point index m to the locally nearest point (galloping, then halving).

    Returns (index, distance − r).
    """
    f0 = _distance(prof, ux, uy, r, out_angle, base + m * h, state)
    fp = _distance(prof, ux, uy, r, out_angle, base + (m + 1) * h, state)
    if fp < f0:
        direction = 1
        f1 = fp
    else:
        fm = _distance(prof, ux, uy, r, out_angle, base + (m - 1) * h, state)
        if fm >= f0:
            return m, f0
        direction = -1
        f1 = fm
    # gallop: m, m+d, m+3d, m+7d, ... while the distance keeps falling
    best, fbest = m + direction, f1
    step = 2
    while True:
        cand = best + direction * step
        fc = _distance(prof, ux, uy, r, out_angle, base + cand * h, state)
        if fc >= fbest:
            break
        best, fbest = cand, fc
        step *= 2
    # the minimum lies within (best − step, best + step); halve the step
    step //= 2
    while step >= 1:
        for cand in (best - step, best + step):
            fc = _distance(prof, ux, uy, r, out_angle, base + cand * h, state)
            if fc < fbest:
                best, fbest = cand, fc
        step //= 2
    return best, fbest


@njit
def _scan(prof, work, pin_r, out_start, side, h_out, steps, scan):
    """Scan candidates out_start + side·i·h_out for i = 0..steps−1, stopping at the first interfering.

    Pin j's discrete points are φ = scan.base[j] + m·h_p with h_p = nc·h_out; ``scan.best_m[j]`` and
    ``scan.dist[j]`` are its nearest point and margin at candidate ``scan.last[j]`` (updated in place;
    the facing point moves one index per step, the approach line). Pin j is provably clear until
    candidate ``scan.next_check[j]``. Returns (first interfering candidate or −1, its pin or −1).
    """
    ux, uy, radius, state = work.ux, work.uy, work.radius, work.state
    base, best_m, last, dist, next_check = scan.base, scan.best_m, scan.last, scan.dist, scan.next_check
    npins = ux.shape[0]
    h_p = prof.nc * h_out
    step = -int(side)  # index shift of the facing point per output step
    for i in range(steps):
        out_angle = out_start + side * i * h_out
        for j in range(npins):
            if i < next_check[j]:
                continue
            start = best_m[j] + step * (i - last[j])
            m, d = _nearest_point(prof, ux[j], uy[j], pin_r[j], out_angle, base[j], h_p, start, state)
            best_m[j], last[j], dist[j] = m, i, d
            if d < -INTERFERENCE_TOL_MM:
                return i, j
            # the pin centre moves radius·h_out per step: clear for the next d/(radius·h_out) steps
            next_check[j] = i + 1 + int(d / (radius[j] * h_out))
    return -1, -1


@njit
def _side(prof, work, pin_r, out0, side):
    """Two-stage TPDPM search on one side; returns (δ in rad or NaN, contact pin 1-based or 0).

    ``work.base``/``work.dist0``: each pin's nearest stage-1 point and its margin at δ = 0.
    """
    base1, dist0, radius = work.base, work.dist0, work.radius
    nc = prof.nc
    npins = base1.shape[0]
    h1, h2 = STAGE1_STEP_RAD, STAGE2_STEP_RAD
    s1 = Scan(base1, np.zeros(npins, np.int64), np.zeros(npins, np.int64), dist0.copy(), np.empty(npins, np.int64))
    best, last, dist = s1.best_m, s1.last, s1.dist
    for j in range(npins):
        s1.next_check[j] = int(dist0[j] / (radius[j] * h1))
    i1, j1 = _scan(prof, work, pin_r, out0, side, h1, STAGE1_STEPS * STAGE1_MAX_WIDENINGS + 1, s1)
    if i1 < 0:
        return math.nan, 0
    if i1 == 0:
        return 0.0, j1 + 1
    # stage 2: from the last free stage-1 candidate, 100 intervals up to the first interfering one,
    # each pin's points anchored at its stage-1 nearest point. Should the finer points already
    # interfere there, stage 2 restarts one coarse step earlier.
    s2 = Scan(np.empty(npins), np.zeros(npins, np.int64), np.zeros(npins, np.int64), np.empty(npins),
              np.empty(npins, np.int64))
    i_start = i1 - 1
    while True:
        for j in range(npins):
            s2.base[j] = base1[j] + (best[j] - int(side) * (i_start - last[j])) * nc * h1
            # margin known at stage-1 candidate last[j], less what the steps since can consume
            # (and less the finer grid's possible gain, < 1e-8 mm)
            lower = dist[j] - radius[j] * h1 * abs(i_start - last[j]) - 1e-8
            s2.next_check[j] = 0 if (j == j1 or lower <= 0.0) else int(lower / (radius[j] * h2))
            s2.best_m[j] = 0
            s2.last[j] = 0
        start = out0 + side * i_start * h1
        i2, j2 = _scan(prof, work, pin_r, start, side, h2, STAGE2_STEPS + 1, s2)
        if i2 != 0 or i_start == 0:
            break
        i_start -= 1
    if i2 < 0:
        return side * (i_start * h1 + STAGE2_STEPS * h2), j1 + 1
    if i2 == 0:
        return 0.0, j2 + 1
    return side * (i_start * h1 + (i2 - 1) * h2), j2 + 1


@njit
def tpdpm_angle(prof, ring, ea, phi1, work):
    """Lag, lead (rad), contact pins (1-based) and the discrete min clearance (mm) at one input angle.

    ``work``: a :data:`TpdpmWork` of the ring's size (scratch).
    """
    pin_x, pin_y, pin_r, nc = ring.x, ring.y, ring.r, ring.nc
    base, radius, ux, uy, dist0, state = work.base, work.radius, work.ux, work.uy, work.dist0, work.state
    npins = pin_x.shape[0]
    ocx, ocy = ea * math.cos(phi1), ea * math.sin(phi1)
    out0 = phi1 / nc
    gmin = math.inf
    h_p = nc * STAGE1_STEP_RAD
    for j in range(npins):
        ux[j], uy[j] = pin_x[j] - ocx, pin_y[j] - ocy
        radius[j] = math.hypot(ux[j], uy[j])
        # theoretical contact point, then the nearest stage-1 point: the assembly check at δ = 0
        base[j] = nominal_contact_parameter(pin_x[j], pin_y[j], phi1, nc)
        m, d = _nearest_point(prof, ux[j], uy[j], pin_r[j], out0, base[j], h_p, 0, state)
        base[j] += m * h_p
        dist0[j] = d
        gmin = min(gmin, d)
    if gmin < -INTERFERENCE_TOL_MM:
        return math.nan, math.nan, 0, 0, gmin
    lag, pin_lag = _side(prof, work, pin_r, out0, -1.0)
    lead, pin_lead = _side(prof, work, pin_r, out0, 1.0)
    return lag, lead, pin_lag, pin_lead, gmin


@njit
def tpdpm_curves(prof, ring, ea, input_rad, out):
    """Fill ``out`` (a :data:`engine.records.DiskCurves` of (m,) arrays): lag/lead (rad), contact pins
    and min clearance (mm) at every input angle (TPDPM)."""
    npins = ring.x.shape[0]
    work = TpdpmWork(np.empty(npins), np.empty(npins), np.empty(npins), np.empty(npins), np.empty(npins), np.empty(3))
    for i in range(input_rad.shape[0]):
        a, b, pa, pb, c = tpdpm_angle(prof, ring, ea, input_rad[i], work)
        out.lag[i], out.lead[i], out.pin_lag[i], out.pin_lead[i], out.clearance[i] = a, b, pa, pb, c
