"""Slow, obviously-correct numpy twins of the kernels (the stumpy habit).

The disk is a dense polygon of profile points (Eq. 2.12–2.13 with atan2), each tooth turned by its
pitch angle; a pin's clearance is the distance from its centre to the nearest polygon point minus its
radius, negative when the centre lies inside the disk (a point-in-polygon test, not the side of the
nearest edge: on a profile whose parallel curve loops, near the tips of a strongly curved trochoid, the
nearest point may lie on a reversed stretch). Lag and lead come from scanning the disk rotation, then
bisection.
"""
import numpy as np
from matplotlib.path import Path
from scipy.spatial import cKDTree

from engine.geometry import ReducerGeometry


def profile_polygon(g: ReducerGeometry, i: int = 0, points_per_tooth: int = 20000) -> np.ndarray:
    """(M, 2) profile points in the disk frame, tooth by tooth along increasing φ."""
    nc = g.nc
    Rg, rg, eg = g.profile_Rg_mm[i], g.profile_rg_mm[i], g.profile_eg_mm[i]
    out = []
    for k in range(nc):
        phi = np.linspace(2 * np.pi * k, 2 * np.pi * (k + 1), points_per_tooth, endpoint=False)
        a, b = phi / nc, phi * (nc + 1) / nc
        alpha = np.arctan2(-np.sin(phi), np.cos(phi) - Rg / ((nc + 1) * eg))  # Eq. 2.12
        x = Rg * np.cos(a) + rg * np.cos(alpha - a) - eg * np.cos(b)
        y = -Rg * np.sin(a) + rg * np.sin(alpha - a) + eg * np.sin(b)
        t = g.tooth_angle_rad[i, k]
        out.append(np.column_stack([np.cos(t) * x - np.sin(t) * y, np.sin(t) * x + np.cos(t) * y]))
    return np.concatenate(out)


class Disk:
    """The profile polygon with a k-d tree for nearest-point queries."""

    def __init__(self, g: ReducerGeometry, i: int = 0):
        self.points = profile_polygon(g, i)
        self.tree = cKDTree(self.points)
        self.outline = Path(self.points)

    def signed_distance(self, centres: np.ndarray) -> np.ndarray:
        dist, _ = self.tree.query(centres)
        return np.where(self.outline.contains_points(centres), -dist, dist)


def pin_clearances(g: ReducerGeometry, phi1: float, delta: float = 0.0, i: int = 0, disk=None) -> np.ndarray:
    """Signed clearance (mm) of every pin with the disk turned to φ1/nc + δ (clockwise)."""
    disk = Disk(g, i) if disk is None else disk
    ea = g.crank_eccentricity_mm[i]
    oc = ea * np.array([np.cos(phi1), np.sin(phi1)])
    ang = phi1 / g.nc + delta
    rot = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
    centres = (np.column_stack([g.pin_x_mm[i], g.pin_y_mm[i]]) - oc) @ rot.T
    return disk.signed_distance(centres) - g.pin_radius_mm[i]


def lag_lead(g: ReducerGeometry, phi1: float, i: int = 0, step: float = 1e-5, limit: float = 0.01):
    """(lag, lead) in rad by scanning δ outwards until a pin's clearance turns negative."""
    poly = Disk(g, i)
    if pin_clearances(g, phi1, 0.0, i, poly).min() < 0:
        return np.nan, np.nan
    result = []
    for side in (-1.0, 1.0):
        lo, t = 0.0, step
        while t < limit and pin_clearances(g, phi1, side * t, i, poly).min() >= 0:
            lo, t = t, t + step
        hi = t
        for _ in range(30):  # bisection between the last free and first touching rotation
            mid = 0.5 * (lo + hi)
            if pin_clearances(g, phi1, side * mid, i, poly).min() >= 0:
                lo = mid
            else:
                hi = mid
        result.append(side * 0.5 * (lo + hi))
    return tuple(result)


def hole_free_range(a, phi1: float, d: int, x: float, i: int = 0, span: float = 0.02, points: int = 8001):
    """(u−, u+) of disk ``d``'s holes with the disk at output coordinate ``x`` (rad): a dense scan of the
    output's rotation y = x + u in the fixed frame, then bisection of both edges; None when no u fits.

    Output pin m at Rot(−(φ1/nc + y))·A_m, hole m at O_c + Rot(−(φ1/nc + x))·H_m, O_c the disk centre;
    a pin fits when its centre distance to the hole's is at most rh − rw (+1e-12 mm).
    """
    A = np.column_stack([a.output_pin_x_mm[i], a.output_pin_y_mm[i]])
    H = np.column_stack([a.hole_x_mm[i, d], a.hole_y_mm[i, d]])
    c = a.hole_radius_mm[i, d] - a.output_pin_radius_mm[i]
    phi_d = phi1 + a.crank_offset_rad[i, d]
    oc = a.crank_eccentricity_mm[i, d] * np.array([np.cos(phi_d), np.sin(phi_d)])
    theta = phi1 / a.nc

    def rot(t):
        return np.array([[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]])  # clockwise by t

    Q = oc + H @ rot(theta + x).T

    def fits(u):
        P = A @ rot(theta + x + u).T
        return bool((np.hypot(*(P - Q).T) - c <= 1e-12).all())

    us = np.linspace(-span, span, points)
    ok = np.array([fits(u) for u in us])
    if not ok.any():
        return None
    k_lo, k_hi = np.flatnonzero(ok)[[0, -1]]
    edges = []
    for k_in, k_out in ((k_lo, k_lo - 1), (k_hi, k_hi + 1)):
        inside, outside = us[k_in], us[max(0, min(points - 1, k_out))]
        for _ in range(50):
            mid = 0.5 * (inside + outside)
            inside, outside = (mid, outside) if fits(mid) else (inside, mid)
        edges.append(inside)
    return edges[0], edges[1]


def assembly_lag_lead(a, phi1: float, i: int = 0, x_points: int = 5):
    """(lag, lead) of an assembly's output (rad, output coordinates), NaN when a disk interferes or its
    holes cannot hold the pins; lag > lead when the disks bind.

    Disk d: the single-disk twin :func:`lag_lead` at φ1 + crank offset, shifted by ε_d/nc; with output
    pins, the output's reach for disk d is the extreme of x + u± over ``x_points`` disk positions x
    spread over the disk's interval (the kernel takes the interval's ends).
    """
    lo, hi = -np.inf, np.inf
    for d in range(a.disks):
        g = a.disk(d, i)
        lag, lead = lag_lead(g, phi1 + a.crank_offset_rad[i, d], step=4e-5, limit=0.05)
        if np.isnan(lag) or np.isnan(lead):
            return np.nan, np.nan
        lag, lead = lag + a.output_shift_rad[i, d], lead + a.output_shift_rad[i, d]
        if a.has_output:
            if hole_free_range(a, phi1, d, a.output_shift_rad[i, d], i) is None:
                return np.nan, np.nan
            xs = np.linspace(lag, lead, x_points)
            ranges = [hole_free_range(a, phi1, d, x, i) for x in xs]
            lag = min(x + r[0] for x, r in zip(xs, ranges) if r is not None)
            lead = max(x + r[1] for x, r in zip(xs, ranges) if r is not None)
        lo, hi = max(lo, lag), min(hi, lead)
    return lo, hi
