"""Assemblies: N phased disks on one pin ring with an ideal or an output-pin output (docs/assemblies.md).

Disk d = 1..N sits on an eccentric at crank angle φ + 2π(d−1)/N + ε_d (ε_d = ``crank_phase_error_rad``)
and is the same part as disk 1, mounted so that with no error it meshes there; its profile-form,
pitch and eccentricity errors (D_A, Fp, A_A) are its own, in its own frame, as for the single disk
(DESIGN.md §2–3, §8). Every disk shares the pin ring. The output is either ideal (the disks rigid with
it: lag = largest disk lag, lead = smallest disk lead) or the output-pin mechanism: ``nw`` pins of radius
rw on radius Rw of the flange in holes of radius rh on radius Rw of each disk, output pin m = 1..nw at
angle 2π·m/nw (pin nw on the flange's +x axis at output angle 0), hole m of every disk nominally
centred on pin m's centre plus the disk's eccentricity vector.

The geometry type is :class:`engine.geometry.AssemblyGeometry` (re-exported here), the one geometry
of every reducer; the single-disk, ideal-output reducer is its N = 1 case (``ReducerGeometry.as_assembly()``),
``engine.analyze`` its thesis view, and :func:`analyze_assembly` gives the same curves bit for bit for it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .analysis import RAD_TO_ARCSEC, SOLVERS, Analysis
from .errors import ASSEMBLY_ERRORS, ERRORS
from .geometry import (AssemblyGeometry, Design, GeometryError, Modification, ReducerGeometry,  # noqa: F401
                       _check_finite, _check_positive, errors_from_geometry, geometry_from_errors)

PIN_ERROR_NAMES = tuple(n for n, s in ASSEMBLY_ERRORS.items() if s.per_pin)
DISK_ERROR_NAMES = tuple(n for n, s in ASSEMBLY_ERRORS.items() if s.per_disk)
OUTPUT_PIN_ERROR_NAMES = tuple(n for n, s in ASSEMBLY_ERRORS.items() if s.scope == "output_pin")
HOLE_ERROR_NAMES = tuple(n for n, s in ASSEMBLY_ERRORS.items() if s.scope == "hole")


@dataclass(frozen=True)
class OutputDesign:
    """Nominal output-pin mechanism: ``nw`` output pins of radius ``rw`` on radius ``Rw`` of the flange,
    holes of radius ``rh`` on radius ``Rw`` of each disk (mm); rh − rw ≥ e, the excess is the clearance."""

    nw: int
    Rw: float
    rw: float
    rh: float

    def check(self, design: Design, modification: Modification | None = None) -> "OutputDesign":
        """Raise :class:`GeometryError` naming ``output.<key>`` for impossible dimensions: each hole must
        lie inside the disk's tooth root (Rw + rh < Rg − rg − e, the root of the profile of ``design``
        and ``modification``) and clear the bore (Rw − rh > e: the eccentric bearing is at least e in
        radius), the holes must not overlap each other (2·Rw·sin(π/nw) > 2·rh), nor the pins (rw < rh)."""
        if isinstance(self.nw, bool) or int(self.nw) != self.nw or self.nw < 1:
            raise GeometryError("output.nw", f"must be an integer >= 1, got {self.nw!r}")
        for name in ("Rw", "rw", "rh"):
            _check_positive(f"output.{name}", getattr(self, name))
        if self.rh - self.rw < design.e - 1e-12:
            raise GeometryError("output.rh", f"rh − rw must be >= e = {design.e} (the eccentricity), got {self.rh - self.rw:.6g}")
        if self.rh >= self.Rw:
            raise GeometryError("output.Rw", f"must exceed the hole radius rh = {self.rh:g}, got {self.Rw:.6g}")
        modification = modification or Modification()
        root = (design.Rp + modification.dRp) - (design.Rrp + modification.dRrp) - design.e
        if self.Rw + self.rh >= root:
            raise GeometryError("output.Rw", f"the holes reach {self.Rw + self.rh:.6g} mm from the disk centre (Rw + rh), "
                                f"the tooth root is at {root:.6g} mm (Rp + dRp − Rrp − dRrp − e): use Rw < {root - self.rh:.4g}")
        if self.nw > 1 and 2.0 * self.Rw * np.sin(np.pi / self.nw) <= 2.0 * self.rh:
            raise GeometryError("output.nw", f"{int(self.nw)} holes of diameter {2 * self.rh:.6g} mm on radius Rw = "
                                f"{self.Rw:.6g} mm overlap (centres {2 * self.Rw * np.sin(np.pi / self.nw):.4g} mm apart): "
                                "use fewer holes, smaller ones or a larger Rw")
        if self.Rw - self.rh <= design.e:
            raise GeometryError("output.Rw", f"the holes come within {self.Rw - self.rh:.6g} mm of the disk centre "
                                f"(Rw − rh), into the bore of the eccentric (at least e = {design.e:g}): use a larger Rw")
        return self

    @property
    def angles_rad(self) -> np.ndarray:
        """Output pin angles 2π·m/nw, m = 1..nw."""
        return 2.0 * np.pi * np.arange(1, self.nw + 1) / self.nw


def _per(values, count: int, field: str) -> np.ndarray:
    """A list of ``count`` numbers (or None: zeros) as an array; a wrong length raises naming ``field``."""
    if values is None:
        return np.zeros(count)
    a = np.asarray(values, dtype=float)
    if a.shape != (count,):
        raise GeometryError(field, f"needs {count} entries, got {a.shape[0] if a.ndim else 'a scalar'}")
    _check_finite(field, a)
    return a


def assembly_from_errors(
    design: Design,
    modification: Modification | None = None,
    *,
    disks: int = 1,
    disk_errors=None,
    output: OutputDesign | None = None,
    output_errors: dict | None = None,
    **pin_errors,
) -> AssemblyGeometry:
    """One assembly's geometry from the nominal design and the errors of :data:`engine.errors.ASSEMBLY_ERRORS`.

    Parameters
    ----------
    design, modification : the shared nominal design and profile modification (every disk the same part).
    disks : int
        N, the number of disks.
    disk_errors : list of N dicts, optional
        Disk d's ``D_A``, ``Fp``, ``A_A`` (mm) and ``crank_phase_error_rad`` (rad); absent keys are zero.
    output : OutputDesign, optional
        The output-pin mechanism; None is the ideal output.
    output_errors : dict, optional
        ``A_Rw``, ``A_Tw``, ``A_rw``: lists of nw (output pin m radial / counter-clockwise tangential
        position and radius errors); ``A_Rh``, ``A_Th``, ``A_rh``: N lists of nw (hole m of disk d).
    **pin_errors
        The pin ring's errors (``A_Rrp``, ``A_Rp``, ``Re``, ``Re_theta``), as for
        :func:`engine.geometry.geometry_from_errors`.
    """
    if isinstance(disks, bool) or int(disks) != disks or disks < 1:
        raise GeometryError("design.disks", f"must be an integer >= 1, got {disks!r}")
    disks = int(disks)
    disk_errors = [{} for _ in range(disks)] if disk_errors is None else list(disk_errors)
    if len(disk_errors) != disks:
        raise GeometryError("errors.disk", f"needs {disks} entries (design.disks), got {len(disk_errors)}")
    # the values are checked here (naming errors.disk[d].<name> and output.errors.<name>[d]); the mapping
    # is the one builder's, by each error's dimensions (build_assemblies, n = 1)
    unknown = set(pin_errors) - set(PIN_ERROR_NAMES)
    if unknown:
        raise TypeError(f"unknown pin-ring error {sorted(unknown)[0]!r} (known: {', '.join(PIN_ERROR_NAMES)})")
    errors = dict(pin_errors)
    per_disk = {k: np.zeros(disks) for k in DISK_ERROR_NAMES}
    for d, de in enumerate(disk_errors):
        unknown = set(de) - set(DISK_ERROR_NAMES)
        if unknown:
            raise GeometryError(f"errors.disk[{d + 1}].{sorted(unknown)[0]}",
                                f"unknown key (allowed: {', '.join(DISK_ERROR_NAMES)})")
        for k in DISK_ERROR_NAMES:
            v = de.get(k)
            if v is not None:
                _check_finite(f"errors.disk[{d + 1}].{k}", v)
                per_disk[k][d] = float(v)
    errors.update({k: v[None] for k, v in per_disk.items()})
    if output is not None:
        output.check(design, modification)
        oe = dict(output_errors or {})
        unknown = set(oe) - set(OUTPUT_PIN_ERROR_NAMES) - set(HOLE_ERROR_NAMES)
        if unknown:
            raise GeometryError(f"output.errors.{sorted(unknown)[0]}",
                                f"unknown key (allowed: {', '.join(OUTPUT_PIN_ERROR_NAMES + HOLE_ERROR_NAMES)})")
        nw = int(output.nw)
        for name in OUTPUT_PIN_ERROR_NAMES:
            errors[name] = _per(oe.get(name), nw, f"output.errors.{name}")[None]
        for name in HOLE_ERROR_NAMES:
            v = oe.get(name)
            if v is not None and (not isinstance(v, (list, tuple, np.ndarray)) or len(v) != disks):
                raise GeometryError(f"output.errors.{name}", f"needs {disks} lists (one per disk) of {nw} numbers")
            errors[name] = np.stack([_per(None if v is None else v[d], nw, f"output.errors.{name}[{d + 1}]")
                                     for d in range(disks)])[None]
    g = build_assemblies(design, modification, disks, output, errors, n=1)
    if g.has_output:
        if np.any(g.output_pin_radius_mm <= 0):
            raise GeometryError("output.errors.A_rw", "output pin radius rw + A_rw must be positive")
        if np.any(g.hole_radius_mm - g.output_pin_radius_mm[:, None, :] < 0):
            raise GeometryError("output.errors.A_rh", "a hole is smaller than its output pin")
    return g


def build_assemblies(design: Design, modification: Modification | None, disks: int, output: OutputDesign | None,
                     errors: dict, n: int | None = None) -> AssemblyGeometry:
    """Geometry of n assemblies from error arrays (absent errors are zero).

    The same mapping as :func:`engine.assembly.assembly_from_errors` for one assembly, vectorised:
    disk d is :func:`engine.geometry.geometry_from_errors` with disk d's D_A, Fp, A_A on the shared
    pin ring; output pin m at radius Rw + A_Rw shifted A_Tw counter-clockwise, hole m of disk d at
    Rw + A_Rh shifted A_Th, radii rw + A_rw and rh + A_rh.
    """
    sizes = {"pin": design.np, "disk": disks, "hole": 0 if output is None else int(output.nw),
             "output_pin": 0 if output is None else int(output.nw)}

    def arr(name):
        """Error ``name`` as an array (n, *its dimensions' sizes) (absent: zeros)."""
        shape = (n,) + ASSEMBLY_ERRORS[name].shape(sizes)
        v = errors.get(name)
        return np.zeros(shape) if v is None else np.broadcast_to(np.asarray(v, dtype=float), shape)

    if n is None:
        n = next((np.shape(v)[0] for v in errors.values() if v is not None and np.ndim(v) >= 1), 1)
    # pin-ring errors go to the single-disk builder as given (it checks and broadcasts them), each
    # disk error as its disk's column
    pin = {k: errors.get(k) for k, s in ASSEMBLY_ERRORS.items() if s.per_pin}
    disk_errors = {k: arr(k) for k, s in ERRORS.items() if s.per_disk}
    parts = [geometry_from_errors(design, modification, n=n, **{k: v[:, d] for k, v in disk_errors.items()}, **pin)
             for d in range(disks)]
    eps = arr("crank_phase_error_rad")

    def stack(field):
        return np.ascontiguousarray(np.stack([getattr(p, field) for p in parts], axis=1))

    out = {}
    if output is not None:
        output.check(design, modification)
        nw = int(output.nw)
        chi = output.angles_rad
        cos, sin = np.cos(chi), np.sin(chi)
        r_w, t_w = output.Rw + arr("A_Rw"), arr("A_Tw")
        r_h, t_h = output.Rw + arr("A_Rh"), arr("A_Th")
        c = np.ascontiguousarray
        out = dict(output_pin_x_mm=c(r_w * cos - t_w * sin), output_pin_y_mm=c(r_w * sin + t_w * cos),
                   output_pin_radius_mm=c(output.rw + arr("A_rw")),
                   hole_x_mm=c(r_h * cos - t_h * sin), hole_y_mm=c(r_h * sin + t_h * cos),
                   hole_radius_mm=c(output.rh + arr("A_rh")))
    return AssemblyGeometry(
        nc=design.nc, disks=disks, pin_x_mm=parts[0].pin_x_mm, pin_y_mm=parts[0].pin_y_mm,
        pin_radius_mm=parts[0].pin_radius_mm, profile_Rg_mm=stack("profile_Rg_mm"),
        profile_rg_mm=stack("profile_rg_mm"), profile_eg_mm=stack("profile_eg_mm"),
        crank_eccentricity_mm=stack("crank_eccentricity_mm"), tooth_angle_rad=stack("tooth_angle_rad"),
        crank_offset_rad=np.ascontiguousarray(2.0 * np.pi * np.arange(disks)[None, :] / disks + eps),
        output_shift_rad=np.ascontiguousarray(eps / design.nc), **out,
    )


def errors_from_assemblies(geometry: AssemblyGeometry, design: Design, output: OutputDesign | None = None) -> dict:
    """The inverse of :func:`build_assemblies`: each error read back from the geometry, by its dimensions.

    Pin-ring errors as :func:`engine.geometry.errors_from_geometry` reads them (``A_Rrp``, ``A_Rp`` and
    the position degree as its tangential and radial parts ``Re_t``, ``Re_r``), (n, np); disk errors
    ``D_A``, ``Fp``, ``A_A`` and ``crank_phase_error_rad`` (n, N); with ``output``, the output pins'
    ``A_Rw``, ``A_Tw``, ``A_rw`` (n, nw) and the holes' ``A_Rh``, ``A_Th``, ``A_rh`` (n, N, nw): the
    radial and counter-clockwise tangential deviations from the nominal circle and the radius errors.
    """
    g = geometry
    per_disk = [errors_from_geometry(ReducerGeometry(g.nc, g.pin_x_mm, g.pin_y_mm, g.pin_radius_mm, g.profile_Rg_mm[:, d],
                                                     g.profile_rg_mm[:, d], g.profile_eg_mm[:, d],
                                                     g.crank_eccentricity_mm[:, d], g.tooth_angle_rad[:, d]), design)
                for d in range(g.disks)]
    out = {k: per_disk[0][k] for k in ("A_Rrp", "A_Rp", "Re_t", "Re_r")}
    for k in (k for k, s in ERRORS.items() if s.per_disk):  # D_A, Fp, A_A: each disk's, as the builder's
        out[k] = np.stack([e[k] for e in per_disk], axis=1)
    out["crank_phase_error_rad"] = g.crank_offset_rad - 2.0 * np.pi * np.arange(g.disks)[None, :] / g.disks
    if output is not None and g.has_output:
        chi = output.angles_rad
        cos, sin = np.cos(chi), np.sin(chi)
        out["A_Rw"] = g.output_pin_x_mm * cos + g.output_pin_y_mm * sin - output.Rw
        out["A_Tw"] = -g.output_pin_x_mm * sin + g.output_pin_y_mm * cos
        out["A_rw"] = g.output_pin_radius_mm - output.rw
        out["A_Rh"] = g.hole_x_mm * cos + g.hole_y_mm * sin - output.Rw
        out["A_Th"] = -g.hole_x_mm * sin + g.hole_y_mm * cos
        out["A_rh"] = g.hole_radius_mm - output.rh
    return out



@dataclass(frozen=True)
class AssemblyAnalysis(Analysis):
    """KE and backlash of one assembly's output over an input grid, and each disk's curves.

    Output angles in arcsec from the theoretical output φ1/nc; NaN where a disk interferes with the
    pin ring, where a disk's holes cannot hold the output pins, or where the output binds (its lag
    above its lead: the disks preload each other; the overlap is ``binding_overlap_arcsec``).
    Disk curves (``disk_*``, (N, m)) are in each disk's own coordinates (from φ_d/nc, as the single disk).
    """

    contact_disk_lag: np.ndarray
    contact_disk_lead: np.ndarray
    state: np.ndarray
    binding_overlap_arcsec: np.ndarray
    disk_lag_arcsec: np.ndarray
    disk_lead_arcsec: np.ndarray
    disk_contact_pin_lag: np.ndarray
    disk_contact_pin_lead: np.ndarray
    disk_clearance_mm: np.ndarray
    hole_play_arcsec: np.ndarray

    @property
    def disks(self) -> int:
        return self.disk_lag_arcsec.shape[0]

    @property
    def is_interfering_at(self) -> np.ndarray:
        """A disk interferes with the pin ring or its holes cannot hold the output pins."""
        return (self.state == 1) | (self.state == 2)

    @property
    def is_binding_at(self) -> np.ndarray:
        return self.state == 3

    @property
    def is_binding(self) -> bool:
        return bool(self.is_binding_at.any())

    @property
    def n_hole_interfering_angles(self) -> int:
        return int((self.state == 2).sum())

    @property
    def n_binding_angles(self) -> int:
        return int(self.is_binding_at.sum())

    @property
    def max_binding_overlap_arcsec(self) -> float | None:
        v = self.binding_overlap_arcsec[self.is_binding_at]
        return float(v.max()) if v.size else None


def analyze_assembly(geometry: AssemblyGeometry, input_deg, solver: str = "exact", profiles=None) -> AssemblyAnalysis:
    """Output and disk curves of the single assembly in ``geometry`` at ``input_deg`` (degrees).

    Each disk is analysed by the single-disk kernel of ``solver`` (exact or TPDPM); the hole intervals
    are closed-form circle geometry for both (engine/assembly_numba.py). ``profiles``: per disk a
    measured profile (engine.measured_profile.MeasuredProfile) analysed on the measured kernel of
    ``solver`` instead of its parametric one, or None (engine/assembly_measured.py).
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {SOLVERS}, got {solver!r}")
    if geometry.n != 1:
        raise ValueError(f"analyze_assembly takes one assembly, got {geometry.n}")
    from .analysis import curves
    from .assembly_numba import BINDING
    from .records import assembly_batch, one, traces_of

    input_deg = np.ascontiguousarray(np.asarray(input_deg, dtype=float))
    m, N = input_deg.shape[0], geometry.disks
    profiles = [None] * N if profiles is None else list(profiles)
    if len(profiles) != N:
        raise ValueError(f"profiles: needs {N} entries (one per disk, None for parametric), got {len(profiles)}")
    traces, rows = traces_of(profiles, geometry.nc)
    dc, oc = curves(one(assembly_batch(geometry, slice(0, 1), traces, rows[None])), np.deg2rad(input_deg), solver)
    d_lag, d_lead, d_pin_lag, d_pin_lead, d_clear = dc
    lag, lead, at_lag, at_lead, state, h_lo, h_hi = oc
    binding = state == BINDING
    overlap = np.where(binding, (lag - lead) * RAD_TO_ARCSEC, np.nan)
    lag_out = np.where(binding, np.nan, lag) * RAD_TO_ARCSEC
    lead_out = np.where(binding, np.nan, lead) * RAD_TO_ARCSEC
    cols = np.arange(m)
    pin_lag = np.where(at_lag > 0, d_pin_lag[np.maximum(at_lag - 1, 0), cols], 0)
    pin_lead = np.where(at_lead > 0, d_pin_lead[np.maximum(at_lead - 1, 0), cols], 0)
    at_lag = np.where(binding, 0, at_lag)
    at_lead = np.where(binding, 0, at_lead)
    return AssemblyAnalysis(
        solver=solver, input_deg=input_deg, lag_arcsec=lag_out, lead_arcsec=lead_out,
        contact_pin_lag=np.where(binding, 0, pin_lag), contact_pin_lead=np.where(binding, 0, pin_lead),
        contact_disk_lag=at_lag, contact_disk_lead=at_lead, clearance_mm=d_clear.min(axis=0), state=state,
        binding_overlap_arcsec=overlap, disk_lag_arcsec=d_lag * RAD_TO_ARCSEC, disk_lead_arcsec=d_lead * RAD_TO_ARCSEC,
        disk_contact_pin_lag=d_pin_lag, disk_contact_pin_lead=d_pin_lead, disk_clearance_mm=d_clear,
        hole_play_arcsec=(h_hi - h_lo) * RAD_TO_ARCSEC,
    )
