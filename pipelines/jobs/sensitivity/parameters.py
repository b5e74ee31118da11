"""What a sweep can vary: the swept parameters and how each one changes a reducer.

A sweep point starts from its base case (design, modification, the errors of thesis §3.2 in ``engine.errors``,
DESIGN.md §3) and *sets* (never adds) the swept parameters. Per-pin parameters act on the pins
listed in the axis (all pins by default, pin 1 first as in the case file).

Parameters named after a physical dimension are the thesis's axes (Tables 3-5, 3-6, 3-8, 3-10):
``pin_radius`` is the actual pin radius (A_Rrp = value − Rrp), ``pin_circle_radius`` the actual
radial position of the pin centres (A_Rp = value − Rp), ``profile_eccentricity`` the generating
eccentricity of the disk profile (D_A = value − e) and ``crank_eccentricity`` the assembly
eccentricity (A_A = value − e). The error names themselves (A_Rrp, …, A_A) sweep the error.

Assembly parameters (docs/assemblies.md, ``engine.errors.ASSEMBLY_ERRORS``) need a base case with
``design.disks`` / ``errors.disk`` / ``output``: the per-disk errors (D_A, Fp, A_A, the two
eccentricities and ``crank_phase_error_rad``, in rad) act on the disks an axis lists in ``disks``
(default all), the output pin errors (A_Rw, A_Tw, A_rw) on the output pins listed in ``pins``, the
hole errors (A_Rh, A_Th, A_rh) on the holes ``pins`` of the disks ``disks``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.errors import ASSEMBLY_ERRORS, ERRORS, ErrorSpec
from engine.geometry import Design


@dataclass(frozen=True)
class Parameter:
    """One sweepable quantity.

    Attributes
    ----------
    name : the name used in sweep files and in the ``sweep_points`` table.
    unit : unit of the swept value (``mm`` or ``deg``).
    target : the error or modification it sets (a key of :func:`engine.geometry.geometry_from_errors`).
    per_pin : whether it is set pin by pin (then an axis may name ``pins``).
    offset : how the target follows from the value: ``target = value − offset(design)``.
    description : one line for ``--help`` and the report.
    scope : what one value belongs to (``engine.errors.SCOPES``): ``pin`` (pin ring), ``reducer``,
        ``disk`` (per disk of an assembly; one per reducer for a single disk), ``output_pin``, ``hole``.
    """

    name: str
    unit: str
    target: str
    per_pin: bool
    offset: str | None
    description: str
    scope: str = "reducer"

    def __post_init__(self):
        if self.per_pin and self.scope == "reducer":
            object.__setattr__(self, "scope", "pin")

    @property
    def of_output(self) -> bool:
        """Set on output pins or disk holes (an axis's ``pins`` number output pins / holes, 1..nw)."""
        return self.scope in ("output_pin", "hole")

    @property
    def per_disk(self) -> bool:
        """Set disk by disk in an assembly (an axis's ``disks``, default all)."""
        return self.scope in ("disk", "hole")

    @property
    def assembly_only(self) -> bool:
        """Needs an assembly base case (the eccentric phase, output pins and holes)."""
        return self.of_output or self.target == "crank_phase_error_rad"

    def nominal(self, design: Design) -> float:
        """The value of this parameter on the nominal reducer (no error, no modification change)."""
        return float(getattr(design, self.offset)) if self.offset else 0.0

    def to_target(self, value, design: Design):
        """The error/modification value (mm, rad for Re_theta) that ``value`` stands for."""
        value = np.asarray(value, dtype=float)
        if self.unit == "deg":
            return np.deg2rad(value)
        return value - self.nominal(design)


def error_parameter(spec: ErrorSpec) -> Parameter:
    """The parameter that sweeps one error itself (angles in degrees: ``Re_theta_deg``)."""
    if spec.unit == "rad" and spec.per_pin:
        return Parameter(f"{spec.name}_deg", "deg", spec.name, spec.per_pin, None, spec.description)
    return Parameter(spec.name, spec.unit, spec.name, spec.per_pin, None, f"{spec.description} ({spec.thesis})",
                     spec.scope)


PARAMETERS: dict[str, Parameter] = {
    p.name: p
    for p in (
        Parameter("pin_radius", "mm", "A_Rrp", True, "Rrp", "actual pin radius Rrp + A_Rrp (thesis Table 3-5)"),
        Parameter("pin_circle_radius", "mm", "A_Rp", True, "Rp",
                  "actual radial position of the pin centres Rp + A_Rp (thesis Table 3-6)"),
        Parameter("profile_eccentricity", "mm", "D_A", False, "e",
                  "generating eccentricity of the disk profile e + D_A (thesis Table 3-8)", "disk"),
        Parameter("crank_eccentricity", "mm", "A_A", False, "e",
                  "assembly (crank) eccentricity e + A_A (thesis Table 3-10)", "disk"),
        *(error_parameter(spec) for spec in ASSEMBLY_ERRORS.values()),
        Parameter("dRp", "mm", "dRp", False, None, "pin-circle profile modification"),
        Parameter("dRrp", "mm", "dRrp", False, None, "equidistant profile modification"),
    )
}

PER_PIN_TARGETS = ERRORS.per_pin_names
SCALAR_TARGETS = (*ERRORS.scalar_names, "dRp", "dRrp")


def parameter(name: str) -> Parameter:
    """The parameter called ``name``; unknown names raise ``KeyError`` listing the known ones."""
    try:
        return PARAMETERS[name]
    except KeyError:
        raise KeyError(f"unknown parameter {name!r} (known: {', '.join(PARAMETERS)})") from None
