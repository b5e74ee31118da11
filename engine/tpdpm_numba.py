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
  nearest that pin, found by a discrete descent that starts at the paired point. A pin whose distance
  margin D exceeds what |c|·h_out per step can consume is provably clear for the next D/(|c|·h_out)
  candidates (the pin centre moves |c|·h_out per step) and is not re-measured until then.
- *Teeth with pitch error.* Each discrete point belongs to the tooth holding its parameter and is
  turned with it.
- *Result.* The last non-interfering candidate (biased towards δ = 0 by at most 0.1″), its contact pin
  the one that interferes at the next candidate. Interfering positions (δ = 0 interferes) give NaN.
"""
import math

import numpy as np

from .accelerate import njit
from .profile_numba import nominal_contact_parameter, pin_in_disk_frame, profile_point, tooth_of

ARCSEC = math.pi / 180.0 / 3600.0
STAGE1_STEP_RAD = 0.2 * math.pi / 180.0 / 72.0  # 10″
STAGE1_STEPS = 72
STAGE1_MAX_WIDENINGS = 8
STAGE2_STEP_RAD = STAGE1_STEP_RAD / 100.0  # 0.1″
STAGE2_STEPS = 100
INTERFERENCE_TOL_MM = 1e-12


@njit
def _point_distance(px, py, r, ocx, ocy, out_angle, phi, Rg, rg, eg, nc, teeth):
    """Distance (mm) from the pin to the discrete profile point at parameter φ, minus the pin radius."""
    k = tooth_of(phi, nc)
    cx, cy = pin_in_disk_frame(px, py, ocx, ocy, out_angle - teeth[k])
    qx, qy = profile_point(phi, Rg, rg, eg, nc)
    return math.hypot(cx - qx, cy - qy) - r


@njit
def _nearest_point(px, py, r, ocx, ocy, out_angle, base, h, m, Rg, rg, eg, nc, teeth):
    """Discrete descent from point index m to the locally nearest point (galloping, then halving).

    Returns (index, distance − r).
    """
    f0 = _point_distance(px, py, r, ocx, ocy, out_angle, base + m * h, Rg, rg, eg, nc, teeth)
    fp = _point_distance(px, py, r, ocx, ocy, out_angle, base + (m + 1) * h, Rg, rg, eg, nc, teeth)
    if fp < f0:
        direction = 1
        f1 = fp
    else:
        fm = _point_distance(px, py, r, ocx, ocy, out_angle, base + (m - 1) * h, Rg, rg, eg, nc, teeth)
        if fm >= f0:
            return m, f0
        direction = -1
        f1 = fm
    # gallop: m, m+d, m+3d, m+7d, ... while the distance keeps falling
    best, fbest = m + direction, f1
    step = 2
    while True:
        cand = best + direction * step
        fc = _point_distance(px, py, r, ocx, ocy, out_angle, base + cand * h, Rg, rg, eg, nc, teeth)
        if fc >= fbest:
            break
        best, fbest = cand, fc
        step *= 2
    # the minimum lies within (best − step, best + step) along direction; halve the step
    step //= 2
    while step >= 1:
        for cand in (best - step, best + step):
            fc = _point_distance(px, py, r, ocx, ocy, out_angle, base + cand * h, Rg, rg, eg, nc, teeth)
            if fc < fbest:
                best, fbest = cand, fc
        step //= 2
    return best, fbest


@njit
def _scan(pin_x, pin_y, pin_r, ocx, ocy, out_start, side, h_out, steps, base, best_m, last, radius,
          Rg, rg, eg, nc, teeth):
    """Scan candidates out_start + side·i·h_out for i = 0..steps−1, stopping at the first interfering.

    Pin j's discrete points are φ = base[j] + m·h_p with h_p = nc·h_out; ``best_m[j]`` is its nearest
    point at candidate ``last[j]`` (both updated in place; the facing point moves one index per step,
    the approach line). Returns (first interfering candidate or −1, its pin index or −1).
    """
    npins = pin_x.shape[0]
    h_p = nc * h_out
    step = -int(side)  # index shift of the facing point per output step
    next_check = np.zeros(npins, np.int64)
    for i in range(steps):
        out_angle = out_start + side * i * h_out
        for j in range(npins):
            if i < next_check[j]:
                continue
            start = best_m[j] + step * (i - last[j])
            m, d = _nearest_point(pin_x[j], pin_y[j], pin_r[j], ocx, ocy, out_angle, base[j], h_p, start,
                                  Rg, rg, eg, nc, teeth)
            best_m[j] = m
            last[j] = i
            if d < -INTERFERENCE_TOL_MM:
                return i, j
            # the pin centre moves radius·h_out per step: clear for the next d/(radius·h_out) steps
            next_check[j] = i + 1 + int(d / (radius[j] * h_out))
    return -1, -1


@njit
def _side(pin_x, pin_y, pin_r, ocx, ocy, out0, side, base1, radius, Rg, rg, eg, nc, teeth):
    """Two-stage TPDPM search on one side; returns (δ in rad or NaN, contact pin 1-based or 0)."""
    npins = pin_x.shape[0]
    best = np.zeros(npins, np.int64)
    last = np.zeros(npins, np.int64)
    h1, h2 = STAGE1_STEP_RAD, STAGE2_STEP_RAD
    i1, j1 = _scan(pin_x, pin_y, pin_r, ocx, ocy, out0, side, h1, STAGE1_STEPS * STAGE1_MAX_WIDENINGS + 1,
                   base1, best, last, radius, Rg, rg, eg, nc, teeth)
    if i1 < 0:
        return math.nan, 0
    if i1 == 0:
        return 0.0, j1 + 1
    # stage 2 starts one coarse step before the last free stage-1 candidate (when there is one),
    # its points anchored at each pin's stage-1 nearest point
    back = 2 if i1 >= 2 else 1
    i_start = i1 - back
    base2 = np.empty(npins)
    step1 = -int(side)
    for j in range(npins):
        base2[j] = base1[j] + (best[j] + step1 * (i_start - last[j])) * nc * h1
        best[j] = 0
        last[j] = 0
    start = out0 + side * i_start * h1
    i2, j2 = _scan(pin_x, pin_y, pin_r, ocx, ocy, start, side, h2, STAGE2_STEPS * back + 1,
                   base2, best, last, radius, Rg, rg, eg, nc, teeth)
    if i2 < 0:
        return side * (i_start * h1 + STAGE2_STEPS * back * h2), j1 + 1
    if i2 == 0:
        return side * i_start * h1, j2 + 1
    return side * (i_start * h1 + (i2 - 1) * h2), j2 + 1


@njit
def tpdpm_angle(pin_x, pin_y, pin_r, Rg, rg, eg, ea, teeth, nc, phi1, base, radius):
    """Lag, lead (rad), contact pins (1-based) and the discrete min clearance (mm) at one input angle."""
    npins = pin_x.shape[0]
    ocx, ocy = ea * math.cos(phi1), ea * math.sin(phi1)
    out0 = phi1 / nc
    gmin = math.inf
    for j in range(npins):
        base[j] = nominal_contact_parameter(pin_x[j], pin_y[j], phi1, nc)
        radius[j] = math.hypot(pin_x[j] - ocx, pin_y[j] - ocy)
        # assembly check at δ = 0 with the stage-1 points
        m, d = _nearest_point(pin_x[j], pin_y[j], pin_r[j], ocx, ocy, out0, base[j], nc * STAGE1_STEP_RAD, 0,
                              Rg, rg, eg, nc, teeth)
        base[j] += m * nc * STAGE1_STEP_RAD
        gmin = min(gmin, d)
    if gmin < -INTERFERENCE_TOL_MM:
        return math.nan, math.nan, 0, 0, gmin
    lag, pin_lag = _side(pin_x, pin_y, pin_r, ocx, ocy, out0, -1.0, base, radius, Rg, rg, eg, nc, teeth)
    lead, pin_lead = _side(pin_x, pin_y, pin_r, ocx, ocy, out0, 1.0, base, radius, Rg, rg, eg, nc, teeth)
    return lag, lead, pin_lag, pin_lead, gmin


@njit
def tpdpm_curves(pin_x, pin_y, pin_r, Rg, rg, eg, ea, teeth, nc, input_rad, lag, lead, pin_lag, pin_lead, clearance):
    """Fill lag/lead (rad), contact pins and min clearance (mm) for every input angle (TPDPM)."""
    npins = pin_x.shape[0]
    base = np.empty(npins)
    radius = np.empty(npins)
    for i in range(input_rad.shape[0]):
        a, b, pa, pb, c = tpdpm_angle(pin_x, pin_y, pin_r, Rg, rg, eg, ea, teeth, nc, input_rad[i], base, radius)
        lag[i], lead[i], pin_lag[i], pin_lead[i], clearance[i] = a, b, pa, pb, c
