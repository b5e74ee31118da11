"""Reducer geometry: nominal design, profile modification, the six error models, physical parts.

Conventions are those of DESIGN.md §2–3 (thesis Ch. 2, §3.2). All lengths in mm, angles in rad.
A :class:`ReducerGeometry` holds one *or many* reducers (a leading reducer axis on every array),
so the same value feeds ``cyclo analyze`` (one reducer) and the batch pipelines (millions).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


class GeometryError(ValueError):
    """Bad reducer input; ``field`` names the offending field (as in the case file)."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


@dataclass(frozen=True)
class Design:
    """Nominal design (thesis Table 2-1): ``nc`` disk teeth, ``nc + 1`` pins, mm."""

    nc: int
    Rp: float
    Rrp: float
    e: float

    @property
    def np(self) -> int:
        return self.nc + 1

    def __post_init__(self):
        if int(self.nc) != self.nc or self.nc < 2:
            raise GeometryError("design.nc", f"must be an integer >= 2, got {self.nc!r}")
        for name in ("Rp", "Rrp", "e"):
            _check_positive(f"design.{name}", getattr(self, name))
        if self.Rrp >= self.Rp or self.e >= self.Rp:
            raise GeometryError("design", "Rrp and e must be smaller than Rp")


@dataclass(frozen=True)
class Modification:
    """Profile modification (thesis §2.3): pin-circle dRp and equidistant dRrp, mm."""

    dRp: float = 0.0
    dRrp: float = 0.0

    def __post_init__(self):
        for name in ("dRp", "dRrp"):
            _check_finite(f"modification.{name}", getattr(self, name))


PER_PIN_ERRORS = ("A_Rrp", "A_Rp", "Re", "Re_theta")
SCALAR_ERRORS = ("D_A", "Fp", "A_A")


@dataclass(frozen=True)
class ReducerGeometry:
    """Physical part dimensions of ``n`` reducers, the input of every kernel.

    Attributes (shapes with ``n`` reducers, ``np`` pins, ``nc`` teeth)
    ----------
    nc : number of disk teeth.
    pin_x_mm, pin_y_mm : (n, np) pin centres in the fixed frame, pin 1 first.
    pin_radius_mm : (n, np) pin radii.
    profile_Rg_mm : (n,) generating pin-circle radius of the disk profile, Rp + dRp.
    profile_rg_mm : (n,) generating pin radius of the profile, Rrp + dRrp.
    profile_eg_mm : (n,) generating eccentricity of the profile, e + D_A.
    crank_eccentricity_mm : (n,) assembly eccentricity ea = e + A_A.
    tooth_angle_rad : (n, nc) rigid rotation of each tooth about the disk centre,
        counter-clockwise in the disk frame (cumulative pitch error, Eq. 3.2).
    """

    nc: int
    pin_x_mm: np.ndarray
    pin_y_mm: np.ndarray
    pin_radius_mm: np.ndarray
    profile_Rg_mm: np.ndarray
    profile_rg_mm: np.ndarray
    profile_eg_mm: np.ndarray
    crank_eccentricity_mm: np.ndarray
    tooth_angle_rad: np.ndarray
    labels: tuple = field(default=(), compare=False)

    @property
    def n(self) -> int:
        return self.pin_x_mm.shape[0]

    @property
    def np(self) -> int:
        return self.nc + 1

    def __getitem__(self, idx) -> "ReducerGeometry":
        """Reducers ``idx`` (an int, a slice or an index array) as a new geometry."""
        if isinstance(idx, (int, np.integer)):
            idx = slice(int(idx), int(idx) + 1)
        return ReducerGeometry(
            self.nc,
            *(np.ascontiguousarray(getattr(self, f)[idx]) for f in ARRAY_FIELDS),
        )

    def validate(self) -> "ReducerGeometry":
        """Raise :class:`GeometryError` naming the field for impossible or undercut geometry."""
        validate_geometry(self)
        return self


ARRAY_FIELDS = (
    "pin_x_mm",
    "pin_y_mm",
    "pin_radius_mm",
    "profile_Rg_mm",
    "profile_rg_mm",
    "profile_eg_mm",
    "crank_eccentricity_mm",
    "tooth_angle_rad",
)


def _check_finite(name: str, value) -> None:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr.ravel()))
        where = f" (entry {bad[0] + 1})" if arr.ndim else ""
        raise GeometryError(name, f"must be finite, got NaN or infinity{where}")


def _check_positive(name: str, value) -> None:
    _check_finite(name, value)
    arr = np.asarray(value, dtype=float)
    if np.any(arr <= 0):
        bad = np.flatnonzero(arr.ravel() <= 0)
        where = f" (entry {bad[0] + 1})" if arr.ndim else ""
        raise GeometryError(name, f"must be positive{where}, got {arr.ravel()[bad[0]]!r}")


def nominal_pin_angles(np_: int) -> np.ndarray:
    """ψ_i = 2π·i/np for pins i = 1..np (pin np at angle 0), DESIGN.md §2."""
    return 2.0 * np.pi * np.arange(1, np_ + 1) / np_


def tooth_angles(nc: int, Fp, Rp: float, Rrp: float) -> np.ndarray:
    """Per-tooth rotation (rad) from the max cumulative pitch error Fp (mm), Eq. 3.2.

    Et = Fp/(nc/2), θp = Et/(Rp − Rrp); tooth k turns by k·θp for k ≤ nc/2, else (nc − k)·θp.
    ``Fp`` may be an array of n reducers; the result is (n, nc).
    """
    Fp = np.atleast_1d(np.asarray(Fp, dtype=float))
    k = np.arange(nc, dtype=float)
    multiple = np.where(k <= nc / 2.0, k, nc - k)
    theta_p = Fp / (nc / 2.0) / (Rp - Rrp)
    return theta_p[:, None] * multiple[None, :]


def geometry_from_errors(
    design: Design,
    modification: Modification | None = None,
    *,
    dRp=None,
    dRrp=None,
    A_Rrp=None,
    A_Rp=None,
    Re=None,
    Re_theta=None,
    D_A=0.0,
    Fp=0.0,
    A_A=0.0,
    n: int | None = None,
) -> ReducerGeometry:
    """Map nominal design + modification + the six error models to physical geometry.

    Every error may be given for one reducer (per-pin: shape (np,), scalar: float) or for
    ``n`` reducers (per-pin: (n, np), scalar: (n,)); ``None`` is zero. ``dRp``/``dRrp`` (arrays
    of n) override ``modification`` for per-reducer modifications (class-2 optimisation, sweeps).
    Pins: centre radius Rp + A_Rp, shifted by Re towards ψ + π/2 + Re_theta; radius Rrp + A_Rrp.
    """
    np_ = design.np
    modification = modification or Modification()
    scalars = {
        "dRp": modification.dRp if dRp is None else dRp,
        "dRrp": modification.dRrp if dRrp is None else dRrp,
        "D_A": D_A,
        "Fp": Fp,
        "A_A": A_A,
    }
    per_pin = {"A_Rrp": A_Rrp, "A_Rp": A_Rp, "Re": Re, "Re_theta": Re_theta}
    if n is None:
        n = 1
        for name, v in per_pin.items():
            if v is not None and np.ndim(v) == 2:
                n = np.shape(v)[0]
        for v in scalars.values():
            if np.ndim(v) == 1:
                n = np.shape(v)[0]
    arrays = {}
    for name, v in per_pin.items():
        prefix = "errors."
        if v is None:
            arrays[name] = np.zeros((n, np_))
            continue
        a = np.asarray(v, dtype=float)
        if a.shape[-1] != np_:
            raise GeometryError(prefix + name, f"needs {np_} entries (one per pin, np = nc + 1), got {a.shape[-1]}")
        arrays[name] = np.broadcast_to(a, (n, np_))
        _check_finite(prefix + name, a)
    for name, v in scalars.items():
        prefix = "modification." if name in ("dRp", "dRrp") else "errors."
        a = np.asarray(v, dtype=float)
        _check_finite(prefix + name, a)
        arrays[name] = np.broadcast_to(a, (n,))
    if np.any(arrays["Re"] < 0):
        raise GeometryError("errors.Re", "pin-hole position degree must be >= 0")

    psi = nominal_pin_angles(np_)[None, :]
    centre_radius = design.Rp + arrays["A_Rp"]
    shift_dir = psi + np.pi / 2 + arrays["Re_theta"]
    pin_x = centre_radius * np.cos(psi) + arrays["Re"] * np.cos(shift_dir)
    pin_y = centre_radius * np.sin(psi) + arrays["Re"] * np.sin(shift_dir)
    geometry = ReducerGeometry(
        nc=design.nc,
        pin_x_mm=np.ascontiguousarray(pin_x),
        pin_y_mm=np.ascontiguousarray(pin_y),
        pin_radius_mm=np.ascontiguousarray(design.Rrp + arrays["A_Rrp"]),
        profile_Rg_mm=np.ascontiguousarray(design.Rp + arrays["dRp"]),
        profile_rg_mm=np.ascontiguousarray(design.Rrp + arrays["dRrp"]),
        profile_eg_mm=np.ascontiguousarray(design.e + arrays["D_A"]),
        crank_eccentricity_mm=np.ascontiguousarray(design.e + arrays["A_A"]),
        tooth_angle_rad=np.ascontiguousarray(tooth_angles(design.nc, arrays["Fp"], design.Rp, design.Rrp)),
    )
    return geometry


def geometry_from_measurements(
    nc: int,
    pin_x_mm,
    pin_y_mm,
    pin_radius_mm,
    profile_Rg_mm,
    profile_rg_mm,
    profile_eg_mm,
    crank_eccentricity_mm,
    tooth_angle_rad=None,
) -> ReducerGeometry:
    """Geometry straight from measured parts (CMM): pin centres and radii, profile, crank."""
    pin_x = np.atleast_2d(np.asarray(pin_x_mm, dtype=float))
    n = pin_x.shape[0]

    def per_reducer(v):
        return np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=float), (n,)))

    teeth = np.zeros((n, nc)) if tooth_angle_rad is None else np.broadcast_to(
        np.asarray(tooth_angle_rad, dtype=float), (n, nc)
    )
    return ReducerGeometry(
        nc=int(nc),
        pin_x_mm=np.ascontiguousarray(pin_x),
        pin_y_mm=np.ascontiguousarray(np.atleast_2d(np.asarray(pin_y_mm, dtype=float))),
        pin_radius_mm=np.ascontiguousarray(np.atleast_2d(np.asarray(pin_radius_mm, dtype=float))),
        profile_Rg_mm=per_reducer(profile_Rg_mm),
        profile_rg_mm=per_reducer(profile_rg_mm),
        profile_eg_mm=per_reducer(profile_eg_mm),
        crank_eccentricity_mm=per_reducer(crank_eccentricity_mm),
        tooth_angle_rad=np.ascontiguousarray(teeth),
    ).validate()


def min_convex_curvature_radius(Rg, eg, nc: int) -> np.ndarray:
    """Smallest radius of curvature of the convex (tip) part of the pin-centre trochoid, mm.

    The inward parallel curve at distance rg (the disk profile) is undercut where this radius
    is below rg (thesis §2.3). Vectorised over reducers (a numba scan plus golden-section refinement).
    """
    from .profile_numba import min_convex_curvature_radii

    Rg = np.ascontiguousarray(np.atleast_1d(np.asarray(Rg, dtype=float)))
    eg = np.ascontiguousarray(np.broadcast_to(np.atleast_1d(np.asarray(eg, dtype=float)), Rg.shape))
    out = np.empty(Rg.shape[0])
    min_convex_curvature_radii(Rg, eg, int(nc), out)
    return out


def validate_geometry(g: ReducerGeometry) -> None:
    """Shapes, finiteness, positivity and the undercut condition; errors name the field."""
    np_ = g.nc + 1
    n = g.pin_x_mm.shape[0]
    shapes = {
        "pin_x_mm": (n, np_),
        "pin_y_mm": (n, np_),
        "pin_radius_mm": (n, np_),
        "profile_Rg_mm": (n,),
        "profile_rg_mm": (n,),
        "profile_eg_mm": (n,),
        "crank_eccentricity_mm": (n,),
        "tooth_angle_rad": (n, g.nc),
    }
    for name, shape in shapes.items():
        arr = getattr(g, name)
        if arr.shape != shape:
            what = "one per pin, np = nc + 1" if shape[-1] == np_ and len(shape) == 2 else "shape"
            raise GeometryError(name, f"expected shape {shape} ({what}), got {arr.shape}")
        _check_finite(name, arr)
    for name in ("pin_radius_mm", "profile_Rg_mm", "profile_rg_mm", "profile_eg_mm", "crank_eccentricity_mm"):
        _check_positive(name, getattr(g, name))
    rho = min_convex_curvature_radius(g.profile_Rg_mm, g.profile_eg_mm, g.nc)
    bad = np.flatnonzero(rho < g.profile_rg_mm)
    if bad.size:
        i = bad[0]
        raise GeometryError(
            "modification",
            f"the profile is undercut: pin-centre trochoid curvature radius {rho[i]:.4f} mm "
            f"< rg = Rrp + dRrp = {g.profile_rg_mm[i]:.4f} mm (reducer {i + 1})",
        )
