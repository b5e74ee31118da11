"""Measured disk profiles: point traces per tooth as smooth curves the kernels can contact.

A trace is nc lists of (x, y) points in the disk frame (DESIGN.md §8: origin on the bore centre,
tooth 1 from the valley on +x, teeth along increasing φ, each tooth's points in order). Every point
is given its trochoid parameter φ — the foot of its perpendicular on the *nominal* pin-centre
trochoid (design + modification, Eq. 2.13–2.18), local to its tooth, u = φ − 2πk — and each tooth
becomes a cubic spline (not-a-knot) of x(u) and y(u). The kernels (engine/measured_numba.py) contact
that curve directly, so a measured form, pitch or equidistant deviation needs no model: it is in the
points. The nominal profile is used only to parameterise and to check the points.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import Design, Modification, tooth_angles
from .profile_foot import _nominal, foot_parameters  # noqa: F401 (foot_parameters re-exported)

#: fewest points per tooth a trace may have
MIN_POINTS_PER_TOOTH = 30
#: a point farther than this from the nominal profile (normal distance) is refused, mm
MAX_DEVIATION_MM = 0.2
#: largest stretch of a tooth's local parameter u (0..2π, valley to valley) without points, outside
#: the tip window: beyond its measured ends a spline would be extrapolated where pins touch
MAX_GAP_RAD = 2.0 * math.pi / 10.0
#: half-width of the window around the tip (u = π) where a gap is allowed: no pin touches there
TIP_WINDOW_RAD = math.pi / 4.0


class ProfileError(ValueError):
    """Bad measured profile; ``field`` names the tooth/point (``profile.teeth[k][i]``, 1-based)."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


@dataclass(frozen=True)
class MeasuredProfile:
    """Per-tooth cubic splines of a measured disk profile.

    Attributes (``nc`` teeth, ``m`` the most points of a tooth)
    ----------
    knots : (nc, m) local trochoid parameter u = φ − 2πk of each point, increasing (padded with the last).
    count : (nc,) points of each tooth.
    coef_x, coef_y : (nc, m − 1, 4) spline coefficients on each interval, highest power first,
        in powers of (u − knots[k, i]).
    deviation_mm : (nc, m) signed normal distance of each point from the nominal profile,
        positive outside the disk (more material), NaN padding.
    """

    knots: np.ndarray
    count: np.ndarray
    coef_x: np.ndarray
    coef_y: np.ndarray
    deviation_mm: np.ndarray

    @property
    def nc(self) -> int:
        return self.knots.shape[0]

    def kernel_args(self) -> tuple:
        """``(knots, count, coef_x, coef_y)``, the profile arguments of the measured kernels."""
        return self.knots, self.count, self.coef_x, self.coef_y


def _uncovered_rad(u: np.ndarray) -> tuple[float, float, float]:
    """The largest stretch (length, start, end) of u in [0, 2π] without points, not counting the part of
    it inside the tip window [π − w, π + w]."""
    edges = np.concatenate([[0.0], np.sort(np.clip(u, 0.0, 2.0 * np.pi)), [2.0 * np.pi]])
    lo, hi = edges[:-1], edges[1:]
    inside = np.clip(np.minimum(hi, math.pi + TIP_WINDOW_RAD) - np.maximum(lo, math.pi - TIP_WINDOW_RAD), 0.0, None)
    outside = (hi - lo) - inside
    i = int(np.argmax(outside))
    return float(outside[i]), float(lo[i]), float(hi[i])


def check_tooth_position(points_mm: np.ndarray, tooth: int, nc: int, field: str) -> None:
    """Refuse a tooth (0-based ``tooth``) whose points lie on another tooth: a numbering offset or two teeth
    swapped. Told from the points' polar angles (−nc·ψ runs with φ), not from their feet, so that it holds
    however far the tooth they lie on is."""
    g = np.unwrap(-nc * np.arctan2(points_mm[:, 1], points_mm[:, 0]), period=2.0 * np.pi)
    offset = int(np.round((float(np.median(g)) - (2.0 * np.pi * tooth + np.pi)) / (2.0 * np.pi))) % nc
    if offset:
        shown = offset if offset <= nc // 2 else offset - nc
        raise ProfileError(field, f"its points lie on tooth {(tooth + offset) % nc + 1}, not on tooth {tooth + 1}: "
                           f"tooth numbering offset by {shown:+d} or teeth swapped? (tooth 1 runs from the valley "
                           "on +x along increasing φ; DESIGN.md §8)")


def check_tooth_coverage(u: np.ndarray, field: str) -> None:
    """Refuse a tooth whose points (local parameters ``u``) do not cover both flanks and valleys."""
    gap, a, b = _uncovered_rad(u)
    if gap > MAX_GAP_RAD:
        where = ("the valley before the tooth" if a == 0.0 else "the valley after the tooth" if b == 2.0 * np.pi
                 else "a flank")
        raise ProfileError(field, f"the points leave {gap / (2.0 * np.pi):.0%} of the tooth uncovered at {where} "
                           f"(u {a:.2f}..{b:.2f} rad of 0..2π; at most {MAX_GAP_RAD / (2.0 * np.pi):.0%} outside the tip): "
                           "measure both flanks from valley to valley")


def registered_frame(teeth, design: Design, modification: Modification | None = None) -> tuple[list, float]:
    """The trace turned by −ρ, ρ its registered rotation (engine.registration): tooth 1 on the nominal
    angular datum. For a single disk with an ideal output the measuring frame's angle is arbitrary,
    so a trace is evaluated in this frame (a 0.06° turn of the whole trace would otherwise read as
    a 27 µm pitch error against every pin). Returns (teeth, ρ in rad)."""
    from .registration import register

    rho = register(teeth, design, modification).rotation_rad
    c, s = math.cos(-rho), math.sin(-rho)
    rot = np.array([[c, s], [-s, c]])
    return [np.asarray(t, dtype=float) @ rot for t in teeth], rho


def measured_profile(teeth, design: Design, modification: Modification | None = None,
                     max_deviation_mm: float = MAX_DEVIATION_MM, registered: bool = False) -> MeasuredProfile:
    """Splines of a measured trace, checked against the nominal profile.

    Parameters
    ----------
    teeth : sequence of nc arrays (m_k, 2)
        Points of each tooth in the disk frame, mm, tooth 1 first, each in order of increasing φ.
    design, modification : the nominal profile the points are checked against and parameterised on.
    max_deviation_mm : float
        Largest normal distance of a point from the nominal profile.
    registered : bool
        Build the splines in the trace's registered frame (:func:`registered_frame`): for a single
        disk with an ideal output, whose angular datum is arbitrary.

    Raises
    ------
    ProfileError
        Wrong number of teeth, too few points, NaN, points out of order or too far from the profile.
    """
    nc = design.nc
    if len(teeth) != nc:
        raise ProfileError("profile.teeth", f"needs {nc} teeth (design.nc), got {len(teeth)}")
    arrays = []
    for k, pts in enumerate(teeth):
        field = f"profile.teeth[{k + 1}]"
        a = np.asarray(pts, dtype=float)
        if a.ndim != 2 or a.shape[1] != 2:
            raise ProfileError(field, "must be a list of [x_mm, y_mm] points")
        if a.shape[0] < MIN_POINTS_PER_TOOTH:
            raise ProfileError(field, f"needs at least {MIN_POINTS_PER_TOOTH} points, got {a.shape[0]}")
        bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
        if bad.size:
            raise ProfileError(f"{field}[{bad[0] + 1}]", "must be finite, got NaN or infinity")
        big = np.flatnonzero(np.abs(a).max(axis=1) > 10.0 * (design.Rp + design.Rrp))
        if big.size:
            raise ProfileError(f"{field}[{big[0] + 1}]", f"{float(np.hypot(*a[big[0]])):.3g} mm from the disk centre, far "
                               f"from the nominal profile (the disk is about {design.Rp:g} mm in radius: wrong unit?)")
        arrays.append(a)
    checked = []
    m = max(a.shape[0] for a in arrays)
    knots = np.empty((nc, m))
    count = np.empty(nc, np.int64)
    coef_x = np.zeros((nc, m - 1, 4))
    coef_y = np.zeros((nc, m - 1, 4))
    deviation = np.full((nc, m), np.nan)
    from scipy.interpolate import CubicSpline

    for k, a in enumerate(arrays):
        field = f"profile.teeth[{k + 1}]"
        check_tooth_position(a, k, nc, field)
        u, dev = foot_parameters(a, k, design, modification)
        far = np.flatnonzero(~(np.abs(dev) <= max_deviation_mm))  # NaN (no foot found) counts as far
        if far.size:
            i = far[0]
            raise ProfileError(f"{field}[{i + 1}]", f"{dev[i] * 1e3:.1f} µm from the nominal profile "
                               f"(more than {max_deviation_mm * 1e3:.0f} µm: wrong tooth, frame or unit?)")
        back = np.flatnonzero(np.diff(u) <= 0.0)
        if back.size:
            raise ProfileError(f"{field}[{back[0] + 2}]", "points out of order (each tooth's points must run "
                               "along increasing φ, from the valley before the tooth to the one after)")
        check_tooth_coverage(u, field)
        checked.append((u, dev))
    if registered:
        arrays, _ = registered_frame(arrays, design, modification)
        checked = [foot_parameters(a, k, design, modification) for k, a in enumerate(arrays)]
    for k, (a, (u, dev)) in enumerate(zip(arrays, checked)):
        if registered and np.any(np.diff(u) <= 0.0):
            raise ProfileError(f"profile.teeth[{k + 1}]", "points out of order in the registered frame")
        n = a.shape[0]
        spline = CubicSpline(u, a, axis=0)
        knots[k, :n], knots[k, n:] = u, u[-1]
        count[k] = n
        coef_x[k, : n - 1] = spline.c[:, :, 0].T
        coef_y[k, : n - 1] = spline.c[:, :, 1].T
        deviation[k, :n] = dev
    return MeasuredProfile(knots, count, np.ascontiguousarray(coef_x), np.ascontiguousarray(coef_y), deviation)


def synthetic_trace(design: Design, modification: Modification | None = None, *, D_A: float = 0.0,
                    Fp: float = 0.0, tooth_angle_rad=None, points_per_tooth: int = 400,
                    centre_mm=(0.0, 0.0), rotation_rad: float = 0.0) -> list[np.ndarray]:
    """Points of a parametric disk profile (eg = e + D_A, teeth turned by Fp's Eq. 3.2 angles or by
    ``tooth_angle_rad``), ``points_per_tooth`` per tooth equally spaced in φ over the whole tooth arc,
    the disk then turned by ``rotation_rad`` and shifted by ``centre_mm``: a trace with known errors."""
    from .profile_numba import profile_point

    Rg, rg, _ = _nominal(design, modification)
    eg = design.e + D_A
    nc = design.nc
    theta = (tooth_angles(nc, Fp, design.Rp, design.Rrp)[0] if tooth_angle_rad is None
             else np.asarray(tooth_angle_rad, dtype=float))
    teeth = []
    for k in range(nc):
        phi = 2.0 * np.pi * k + np.linspace(0.0, 2.0 * np.pi, points_per_tooth)
        pts = np.array([profile_point(float(p), Rg, rg, eg, nc) for p in phi])
        a = theta[k] + rotation_rad
        ca, sa = math.cos(a), math.sin(a)
        rot = np.column_stack([ca * pts[:, 0] - sa * pts[:, 1], sa * pts[:, 0] + ca * pts[:, 1]])
        teeth.append(rot + np.asarray(centre_mm, dtype=float))
    return teeth
