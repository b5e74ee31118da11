"""Brute-force pin clearance: dense sampling of each tooth's pin-centre trochoid arc (DESIGN.md §2, §4).

Independent of the kernels' foot iterations. For a pin centre c seen from the disk, each of the three
teeth around c's polar angle is turned by its pitch angle and its arc φ ∈ [2πk, 2π(k+1)] sampled
densely (4001 points, then six 201-point refinements around the nearest sample). An interior nearest
point is a foot: the clearance is the signed distance (outward normal) + rg − r. A nearest point at the
arc's end means the pin faces the valley past this tooth: the clearance is the distance to the profile's
end there − r. The pin's clearance is the smallest over the three teeth.
"""
import math

import numpy as np

from engine.geometry import ReducerGeometry


def _trochoid(phi, Rg, eg, nc):
    a, b, k = phi / nc, phi * (nc + 1) / nc, (nc + 1) / nc
    return (Rg * np.cos(a) - eg * np.cos(b), -Rg * np.sin(a) + eg * np.sin(b),
            -Rg / nc * np.sin(a) + eg * k * np.sin(b), -Rg / nc * np.cos(a) + eg * k * np.cos(b))


def _nearest_on_arc(cx, cy, lo, hi, Rg, eg, nc):
    """(φ, distance) of the sample of T on [lo, hi] nearest c, refined to rounding."""
    phi = np.linspace(lo, hi, 4001)
    for _ in range(7):
        tx, ty, _, _ = _trochoid(phi, Rg, eg, nc)
        dist = np.hypot(cx - tx, cy - ty)
        m = int(dist.argmin())
        best = phi[m], dist[m]
        phi = np.linspace(phi[max(m - 1, 0)], phi[min(m + 1, len(phi) - 1)], 201)
    return best


def pin_clearance(cx, cy, r, Rg, rg, eg, nc, teeth) -> float:
    """Clearance (mm) of a pin of radius r centred at c (disk frame, before the pitch turns)."""
    k0 = math.floor(-nc * math.atan2(cy, cx) / (2 * math.pi))
    best = math.inf
    for kk in (k0 - 1, k0, k0 + 1):
        t = teeth[kk % nc]
        qx, qy = math.cos(t) * cx + math.sin(t) * cy, -math.sin(t) * cx + math.cos(t) * cy  # Rot(−θ_k)·c
        lo, hi = 2 * math.pi * kk, 2 * math.pi * (kk + 1)
        phi, dist = _nearest_on_arc(qx, qy, lo, hi, Rg, eg, nc)
        tx, ty, dx, dy = _trochoid(np.array(phi), Rg, eg, nc)
        length = math.hypot(dx, dy)
        if lo + 1e-9 < phi < hi - 1e-9:  # a foot (at the very end both formulas agree)
            side = ((qx - tx) * -dy + (qy - ty) * dx) / length
            value = math.copysign(dist, side) + rg - r
        else:
            ex, ey = tx + rg * dy / length, ty - rg * dx / length  # the profile's end (Eq. 2.18a)
            value = math.hypot(qx - ex, qy - ey) - r
        best = min(best, value)
    return best


def pin_clearances(g: ReducerGeometry, phi1: float, delta: float = 0.0, i: int = 0) -> np.ndarray:
    """Brute-force clearance (mm) of every pin with the disk turned to φ1/nc + δ (clockwise)."""
    nc = g.nc
    ea = g.crank_eccentricity_mm[i]
    ux, uy = g.pin_x_mm[i] - ea * math.cos(phi1), g.pin_y_mm[i] - ea * math.sin(phi1)
    ang = phi1 / nc + delta
    cx, cy = math.cos(ang) * ux - math.sin(ang) * uy, math.sin(ang) * ux + math.cos(ang) * uy
    return np.array([pin_clearance(cx[j], cy[j], g.pin_radius_mm[i, j], g.profile_Rg_mm[i], g.profile_rg_mm[i],
                                   g.profile_eg_mm[i], nc, g.tooth_angle_rad[i]) for j in range(len(cx))])
