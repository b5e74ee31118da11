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
