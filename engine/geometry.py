"""Reducer geometry: nominal design, profile modification, the error models, physical parts.

Conventions are those of DESIGN.md §2–3 (thesis Ch. 2, §3.2). All lengths in mm, angles in rad.

The one geometry (issue 19) is :class:`AssemblyGeometry`: a pin ring, N >= 1 disks (each its own
profile, eccentric, pitch and crank phase) and an output (ideal, or output pins in holes), for one *or
many* reducers (a leading reducer axis on every array), so the same value feeds ``cyclo analyze`` (one
reducer) and the batch pipelines (millions). :class:`ReducerGeometry` is its thesis view: one disk on
the pin ring with the ideal output (``AssemblyGeometry.disk(d)`` gives disk d as one;
``ReducerGeometry.as_assembly()`` the N = 1 geometry back; both are views of the same arrays), the
type of the single-disk API (``engine.analyze``, ``engine.batch.evaluate``, ``geometry_from_errors``),
whose kernels are the assembly's (engine/records.py builds one record from either).
"""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from .errors import ERRORS, Registry


class GeometryError(ValueError):
    """Bad reducer input; ``field`` names the offending field (as in the case file)."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


#: most disk teeth accepted (the thesis example has 10; arrays are allocated per tooth and pin)
MAX_TEETH = 1000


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
        try:
            ok = not isinstance(self.nc, bool) and int(self.nc) == self.nc and 2 <= self.nc <= MAX_TEETH
        except (TypeError, ValueError, OverflowError):
            ok = False
        if not ok:
            raise GeometryError("design.nc", f"must be an integer >= 2 (and at most {MAX_TEETH}), got {self.nc!r}")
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

    def kernel_args(self, i: int = 0) -> tuple:
        """The geometry arguments of the per-reducer kernels (``exact_curves``, ``tpdpm_curves``)
        for reducer ``i``: ``(pin_x, pin_y, pin_r, Rg, rg, eg, ea, teeth, nc)``."""
        return (self.pin_x_mm[i], self.pin_y_mm[i], self.pin_radius_mm[i], float(self.profile_Rg_mm[i]),
                float(self.profile_rg_mm[i]), float(self.profile_eg_mm[i]), float(self.crank_eccentricity_mm[i]),
                self.tooth_angle_rad[i], int(self.nc))

    def validate(self) -> "ReducerGeometry":
        """Raise :class:`GeometryError` naming the field for impossible or undercut geometry."""
        validate_geometry(self)
        return self

    def as_assembly(self) -> "AssemblyGeometry":
        """These reducers as what the engine holds: N = 1 reducers with the ideal output
        (:meth:`AssemblyGeometry.of_single_disk`, views of these arrays; ``.disk(0, i)`` gives reducer
        ``i`` back). Every kernel takes that geometry (engine/records.py)."""
        return AssemblyGeometry.of_single_disk(self)


@dataclass(frozen=True)
class AssemblyGeometry:
    """THE reducer geometry: ``n`` reducers of ``disks`` disks each (leading reducer axis on every array);
    the single disk of the thesis is ``disks = 1`` with the ideal output (:meth:`of_single_disk`).

    Attributes
    ----------
    nc, disks : int
    pin_x_mm, pin_y_mm, pin_radius_mm : (n, np) the shared pin ring.
    profile_Rg_mm, profile_rg_mm, profile_eg_mm, crank_eccentricity_mm : (n, N) each disk's profile
        and eccentric (as in :class:`engine.geometry.ReducerGeometry`).
    tooth_angle_rad : (n, N, nc) each disk's tooth rotations (pitch error).
    crank_offset_rad : (n, N) 2π(d−1)/N + ε_d, the eccentric of disk d ahead of the input crank.
    output_shift_rad : (n, N) ε_d/nc, disk d's free interval in the output's coordinates.
    output_pin_x_mm, output_pin_y_mm, output_pin_radius_mm : (n, nw) output pins (flange frame), or
        None for the ideal output.
    hole_x_mm, hole_y_mm, hole_radius_mm : (n, N, nw) each disk's holes (disk frame aligned with the
        flange when the disk is at output coordinate 0), or None.
    """

    nc: int
    disks: int
    pin_x_mm: np.ndarray
    pin_y_mm: np.ndarray
    pin_radius_mm: np.ndarray
    profile_Rg_mm: np.ndarray
    profile_rg_mm: np.ndarray
    profile_eg_mm: np.ndarray
    crank_eccentricity_mm: np.ndarray
    tooth_angle_rad: np.ndarray
    crank_offset_rad: np.ndarray
    output_shift_rad: np.ndarray
    output_pin_x_mm: np.ndarray | None = None
    output_pin_y_mm: np.ndarray | None = None
    output_pin_radius_mm: np.ndarray | None = None
    hole_x_mm: np.ndarray | None = None
    hole_y_mm: np.ndarray | None = None
    hole_radius_mm: np.ndarray | None = None

    @property
    def n(self) -> int:
        return self.pin_x_mm.shape[0]

    @property
    def has_output(self) -> bool:
        return self.output_pin_x_mm is not None

    @property
    def nw(self) -> int:
        return 0 if self.output_pin_x_mm is None else self.output_pin_x_mm.shape[1]

    def __getitem__(self, rows: slice) -> "AssemblyGeometry":
        """Assemblies ``rows`` (a slice) of this batch, every array cut along its reducer axis."""
        if not isinstance(rows, slice):
            raise TypeError(f"AssemblyGeometry takes a slice of assemblies, got {type(rows).__name__}")
        cut = {f.name: (v[rows] if isinstance(v := getattr(self, f.name), np.ndarray) else v)
               for f in dataclasses.fields(self)}
        return AssemblyGeometry(**cut)

    @classmethod
    def of_single_disk(cls, g: ReducerGeometry) -> "AssemblyGeometry":
        """The single-disk reducers ``g`` as what they are: N = 1 assemblies with the ideal output (views
        of ``g``'s arrays with a disk axis; no crank offset, no output shift). ``.disk(0, i)`` gives
        reducer i of ``g`` back, and every kernel gives both the same results bit for bit."""
        zero = np.zeros((g.n, 1))
        return cls(g.nc, 1, g.pin_x_mm, g.pin_y_mm, g.pin_radius_mm, g.profile_Rg_mm[:, None], g.profile_rg_mm[:, None],
                   g.profile_eg_mm[:, None], g.crank_eccentricity_mm[:, None], g.tooth_angle_rad[:, None, :], zero,
                   zero)

    def disk(self, d: int, i: int = 0) -> ReducerGeometry:
        """Disk ``d`` (0-based) of assembly ``i`` as a single-disk reducer on the shared pin ring."""
        return ReducerGeometry(
            self.nc, self.pin_x_mm[i:i + 1], self.pin_y_mm[i:i + 1], self.pin_radius_mm[i:i + 1],
            self.profile_Rg_mm[i:i + 1, d], self.profile_rg_mm[i:i + 1, d], self.profile_eg_mm[i:i + 1, d],
            self.crank_eccentricity_mm[i:i + 1, d], np.ascontiguousarray(self.tooth_angle_rad[i:i + 1, d]),
        )

    def kernel_args(self, i: int = 0) -> tuple:
        """Geometry arguments of :func:`engine.assembly_numba.assembly_curves` for assembly ``i``."""
        c = np.ascontiguousarray
        if self.has_output:
            out = (True, c(self.output_pin_x_mm[i]), c(self.output_pin_y_mm[i]), c(self.output_pin_radius_mm[i]),
                   c(self.hole_x_mm[i]), c(self.hole_y_mm[i]), c(self.hole_radius_mm[i]))
        else:
            empty = np.zeros(1)
            out = (False, empty, empty, empty, np.zeros((self.disks, 1)), np.zeros((self.disks, 1)),
                   np.zeros((self.disks, 1)))
        return (c(self.pin_x_mm[i]), c(self.pin_y_mm[i]), c(self.pin_radius_mm[i]), c(self.profile_Rg_mm[i]),
                c(self.profile_rg_mm[i]), c(self.profile_eg_mm[i]), c(self.crank_eccentricity_mm[i]),
                c(self.tooth_angle_rad[i]), int(self.nc), c(self.crank_offset_rad[i]), c(self.output_shift_rad[i]),
                *out)

    def validate(self) -> "AssemblyGeometry":
        """Each disk's geometry (shapes, positivity, undercut) and the output's radii; errors name the field."""
        for d in range(self.disks):
            for i in range(self.n):
                try:
                    self.disk(d, i).validate()
                except GeometryError as exc:
                    raise GeometryError(exc.field, f"{exc.message} (disk {d + 1})") from None
        if self.has_output:
            _check_positive("output.rw", self.output_pin_radius_mm)
            _check_positive("output.rh", self.hole_radius_mm)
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
    if not np.isfinite(arr).all():
        bad = np.flatnonzero(~np.isfinite(arr.ravel()))
        where = f" (entry {bad[0] + 1})" if arr.ndim else ""
        raise GeometryError(name, f"must be finite, got NaN or infinity{where}")


def _check_positive(name: str, value) -> None:
    _check_finite(name, value)
    arr = np.asarray(value, dtype=float)
    if (arr <= 0).any():
        bad = np.flatnonzero(arr.ravel() <= 0)
        where = f" (entry {bad[0] + 1})" if arr.ndim else ""
        raise GeometryError(name, f"must be positive{where}, got {float(arr.ravel()[bad[0]])!r}")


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


def _count(errors: dict, registry: Registry) -> int:
    """Number of reducers given by the error arrays (1 when every error is one reducer's)."""
    n = 1
    for name, v in errors.items():
        if v is not None and name in registry and np.ndim(v) == (2 if registry[name].per_pin else 1):
            n = np.shape(v)[0]
    return n


def _error_arrays(np_: int, n: int, errors: dict, registry: Registry) -> dict:
    """Every registry error as an (n, np) or (n,) float array (None: zero); unknown names raise TypeError."""
    unknown = set(errors) - set(registry)
    if unknown:
        raise TypeError(f"unknown error {sorted(unknown)[0]!r} (known: {', '.join(registry)})")
    arrays = {}
    for name, spec in registry.items():
        v = errors.get(name)
        field_name = "errors." + name
        if spec.per_pin:
            if v is None:
                arrays[name] = np.zeros((n, np_))
                continue
            a = np.asarray(v, dtype=float)
            if a.shape[-1] != np_:
                raise GeometryError(field_name, f"needs {np_} entries (one per pin, np = nc + 1), got {a.shape[-1]}")
            arrays[name] = np.broadcast_to(a, (n, np_))
            _check_finite(field_name, a)
        else:
            a = np.asarray(0.0 if v is None else v, dtype=float)
            _check_finite(field_name, a)
            arrays[name] = np.broadcast_to(a, (n,))
    return arrays


@dataclass(frozen=True)
class PinBasis:
    """The x-independent trigonometry of the pin centres: cos/sin of the nominal pin angles ψ
    (1, np) and of the position-degree shift directions ψ + π/2 + Re_theta (n, np).

    Build it once for fixed draws of Re_theta and rescale the other errors many times
    (:func:`build_geometry`): the optimiser does this at every design vector.
    """

    cos_psi: np.ndarray
    sin_psi: np.ndarray
    cos_shift: np.ndarray
    sin_shift: np.ndarray

    @classmethod
    def of(cls, np_: int, Re_theta) -> "PinBasis":
        """Basis of shift directions ``Re_theta`` (rad, (n, np))."""
        psi = nominal_pin_angles(np_)[None, :]
        shift_dir = psi + np.pi / 2 + Re_theta
        return cls(np.cos(psi), np.sin(psi), np.cos(shift_dir), np.sin(shift_dir))

    def rows(self, idx) -> "PinBasis":
        """The basis of reducers ``idx`` (a slice or an index array)."""
        return PinBasis(self.cos_psi, self.sin_psi, self.cos_shift[idx], self.sin_shift[idx])


def build_geometry(design: Design, errors: dict, dRp, dRrp, basis: PinBasis) -> ReducerGeometry:
    """Physical geometry from full error arrays (DESIGN.md §3, thesis §3.2): each error's term.

    Parameters
    ----------
    design : Design
    errors : dict
        Every error of the registry as an (n, np) per-pin or (n,) array, mm (Re_theta enters
        through ``basis``).
    dRp, dRrp : float or array of n
        Profile modification, mm.
    basis : PinBasis
        Trigonometry of the pin angles and shift directions (:meth:`PinBasis.of`).
    """
    n = errors["D_A"].shape[0]
    centre_radius = design.Rp + errors["A_Rp"]
    return ReducerGeometry(
        nc=design.nc,
        pin_x_mm=np.ascontiguousarray(centre_radius * basis.cos_psi + errors["Re"] * basis.cos_shift),
        pin_y_mm=np.ascontiguousarray(centre_radius * basis.sin_psi + errors["Re"] * basis.sin_shift),
        pin_radius_mm=np.ascontiguousarray(design.Rrp + errors["A_Rrp"]),
        profile_Rg_mm=np.ascontiguousarray(np.broadcast_to(design.Rp + np.asarray(dRp, dtype=float), (n,))),
        profile_rg_mm=np.ascontiguousarray(np.broadcast_to(design.Rrp + np.asarray(dRrp, dtype=float), (n,))),
        profile_eg_mm=np.ascontiguousarray(design.e + errors["D_A"]),
        crank_eccentricity_mm=np.ascontiguousarray(design.e + errors["A_A"]),
        tooth_angle_rad=np.ascontiguousarray(tooth_angles(design.nc, errors["Fp"], design.Rp, design.Rrp)),
    )


def geometry_from_errors(
    design: Design,
    modification: Modification | None = None,
    *,
    dRp=None,
    dRrp=None,
    n: int | None = None,
    registry: Registry = ERRORS,
    **errors,
) -> ReducerGeometry:
    """Map nominal design + modification + the manufacturing errors to physical geometry.

    Parameters
    ----------
    design : Design
        Nominal design.
    modification : Modification, optional
        Profile modification (none by default).
    dRp, dRrp : array of n, optional
        Per-reducer modifications overriding ``modification`` (class-2 optimisation, sweeps).
    n : int, optional
        Number of reducers (inferred from the arrays by default).
    registry : Registry
        The errors accepted (:data:`engine.errors.ERRORS`).
    **errors
        Each error of the registry by name, for one reducer (per-pin: (np,), scalar: float) or
        ``n`` reducers (per-pin: (n, np), scalar: (n,)); absent or None is zero.

    Returns
    -------
    ReducerGeometry
        Pins: centre radius Rp + A_Rp, shifted by Re towards ψ + π/2 + Re_theta; radius Rrp + A_Rrp.

    Examples
    --------
    >>> g = geometry_from_errors(Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1), A_A=0.002)
    >>> g.n, g.pin_x_mm.shape, float(g.crank_eccentricity_mm[0])
    (1, (1, 11), 1.102)
    """
    modification = modification or Modification()
    dRp = modification.dRp if dRp is None else dRp
    dRrp = modification.dRrp if dRrp is None else dRrp
    for name, v in (("dRp", dRp), ("dRrp", dRrp)):
        _check_finite("modification." + name, v)
    if n is None:
        n = _count(errors, registry)
        for v in (dRp, dRrp):
            if np.ndim(v) == 1:
                n = np.shape(v)[0]
    arrays = _error_arrays(design.np, n, errors, registry)
    for name, spec in registry.items():
        if spec.nonnegative and np.any(arrays[name] < 0):
            raise GeometryError("errors." + name, f"{spec.label} must be >= 0")
    return build_geometry(design, arrays, dRp, dRrp, PinBasis.of(design.np, arrays["Re_theta"]))


def errors_from_geometry(g: ReducerGeometry, design: Design) -> dict[str, np.ndarray]:
    """The inverse map: error values read back from physical geometry (measured parts).

    A_Rrp = r − Rrp; the radial deviation of each pin centre stands for A_Rp (it holds the radial
    part of Re too), the tangential deviation ``Re_t`` for Re (``Re_r`` is zero); D_A = eg − e,
    A_A = ea − e, Fp from the tooth angles (Eq. 3.2).
    """
    psi = nominal_pin_angles(design.np)[None, :]
    radial = g.pin_x_mm * np.cos(psi) + g.pin_y_mm * np.sin(psi) - design.Rp
    tangential = -g.pin_x_mm * np.sin(psi) + g.pin_y_mm * np.cos(psi)
    theta1 = g.tooth_angle_rad[:, 1] if design.nc > 1 else np.zeros(g.n)
    return {
        "A_Rrp": g.pin_radius_mm - design.Rrp,
        "A_Rp": radial,
        "Re_t": tangential,
        "Re_r": np.zeros_like(radial),
        "D_A": g.profile_eg_mm - design.e,
        "Fp": theta1 * (design.nc / 2.0) * (design.Rp - design.Rrp),
        "A_A": g.crank_eccentricity_mm - design.e,
    }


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
    """Geometry straight from measured parts (CMM): pin centres and radii, profile, crank.

    Parameters
    ----------
    nc : int
        Disk teeth.
    pin_x_mm, pin_y_mm, pin_radius_mm : array_like, (np,) or (n, np)
        Pin centres in the fixed frame and pin radii, mm, pin 1 first.
    profile_Rg_mm, profile_rg_mm, profile_eg_mm : float or array of n
        Generating pin-circle radius, pin radius and eccentricity of the disk profile, mm.
    crank_eccentricity_mm : float or array of n
        Assembly eccentricity ea, mm.
    tooth_angle_rad : array_like, (nc,) or (n, nc), optional
        Rotation of each tooth (pitch error), rad; zero by default.

    Returns
    -------
    ReducerGeometry
        Validated (:meth:`ReducerGeometry.validate`): bad input raises :class:`GeometryError`.
    """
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


@functools.lru_cache(maxsize=1024)
def _profile_min_curvature_radius(Rg: float, eg: float, nc: int) -> float:
    """:func:`min_convex_curvature_radius` of one profile, remembered: every case of one design
    shares its profile, so a directory of cases checks the undercut once."""
    return float(min_convex_curvature_radius(Rg, eg, nc)[0])


@dataclass(frozen=True)
class ProfileViolation:
    """The first design-space condition a profile breaks (:func:`profile_violation`)."""

    index: int
    condition: str  # "curtate", "material" or "undercut"
    message: str
    curvature_radius_mm: float = float("nan")


def profile_violation(Rg, rg, eg, nc: int) -> ProfileViolation | None:
    """The first reducer whose disk profile is impossible, and why (None: every one is possible).

    A disk profile is the inward parallel curve at distance ``rg`` of the pin-centre epitrochoid of
    pin-circle radius ``Rg``, eccentricity ``eg`` and ``nc + 1`` pins (thesis §2.1–2.3). It is a
    real, single disk when, in this order:

    1. curtate: K1 = eg·np/Rg < 1 (the short-width coefficient of the undercut literature, thesis
       refs. [9]–[11]); at K1 >= 1 the trochoid has cusps or loops, the tooth crosses itself;
    2. material: Rg − eg − rg > 0, the profile's smallest radius about the disk centre;
    3. no undercut: rg <= ρ_min, the smallest radius of curvature of the trochoid where it is convex
       (:func:`min_convex_curvature_radius`).

    Each condition only gets harder as eg, rg or nc grows, so the valid set is monotone in them.
    """
    Rg, rg, eg = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (Rg, rg, eg))
    Rg, rg, eg = np.broadcast_arrays(Rg, rg, eg)
    np_ = int(nc) + 1
    k1 = eg * np_ / Rg
    bad = np.flatnonzero(~(k1 < 1.0))
    if bad.size:
        i = int(bad[0])
        return ProfileViolation(i, "curtate", (
            f"K1 = eg·np/Rg = {eg[i]:g}·{np_}/{Rg[i]:g} = {k1[i]:.4f} >= 1 (np = nc + 1 = {np_}): the pin-centre "
            f"trochoid loops "
            f"(a cycloid disk needs the curtate condition K1 < 1, e < Rg/np = {Rg[i] / np_:.4f} mm)"))
    root = Rg - eg - rg
    bad = np.flatnonzero(~(root > 0.0))
    if bad.size:
        i = int(bad[0])
        return ProfileViolation(i, "material", (
            f"no disk material: Rg − eg − rg = {Rg[i]:g} − {eg[i]:g} − {rg[i]:g} = {root[i]:.4f} mm <= 0"))
    if Rg.size == 1:
        rho = np.array([_profile_min_curvature_radius(float(Rg[0]), float(eg[0]), int(nc))])
    else:
        rho = min_convex_curvature_radius(Rg, eg, int(nc))
    bad = np.flatnonzero(rho < rg)
    if bad.size:
        i = int(bad[0])
        return ProfileViolation(i, "undercut", (
            f"the profile is undercut: pin-centre trochoid curvature radius {rho[i]:.4f} mm "
            f"< rg = Rrp + dRrp = {rg[i]:.4f} mm"), float(rho[i]))
    return None


def check_design_space(design: Design, modification: Modification | None = None) -> None:
    """Raise :class:`GeometryError` naming ``design.e``, ``design.Rrp`` or ``modification.dRrp`` when
    the nominal profile (Rg = Rp + dRp, rg = Rrp + dRrp, eg = e) is impossible (:func:`profile_violation`).

    The one design-space check of analyze, sample, evaluate, optimize and the config.
    """
    m = modification or Modification()
    rg = design.Rrp + m.dRrp
    v = profile_violation(design.Rp + m.dRp, rg, design.e, design.nc)
    if v is None:
        return
    if v.condition == "curtate":
        field = "design.e"
    elif v.condition == "material":
        field = "modification.dRrp" if design.Rp + m.dRp - design.e - design.Rrp > 0 else "design.Rrp"
    else:  # undercut: by the pin radius itself, or only once the modification is added
        field = "modification.dRrp" if v.curvature_radius_mm >= design.Rrp else "design.Rrp"
    raise GeometryError(field, v.message)


def validate_geometry(g: ReducerGeometry) -> None:
    """Shapes, finiteness, positivity and the design space (:func:`profile_violation`); errors name the field."""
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
    v = profile_violation(g.profile_Rg_mm, g.profile_rg_mm, g.profile_eg_mm, g.nc)
    if v is not None:
        field = "profile_eg_mm" if v.condition == "curtate" else "profile_rg_mm"
        raise GeometryError(field, f"{v.message} (reducer {v.index + 1})")
