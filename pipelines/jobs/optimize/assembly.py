"""Tolerance optimisation of an assembly: N phased disks and the output-pin mechanism (docs/assemblies.md).

The design vector of an assembly config is the zones of the single-disk errors (``engine.errors.ERRORS``:
A_Rrp, A_Rp, Re, D_A, Fp, A_A — the disk errors' zones shared by every disk) followed by the zones of
the assembly errors that apply (``ASSEMBLY_ERRORS`` order): ``crank_phase_error_rad`` with more than one
disk, the output pin and hole errors (A_Rw, A_Tw, A_rw, A_Rh, A_Th, A_rh) with an output mechanism;
class 2 appends the modification as for one disk. An applicable error that is not a variable (the
eccentric phase of a single disk with output pins) keeps its ``[assembly]`` zone. Each zone is in its
error's unit (rad for the eccentric phase), and so is its term w·TZ of the objective.

Common random numbers: ``pipelines.model.assembly_sampling.assembly_standard_draws`` once per run; every x
only rescales them (thesis §4.5.1). Rounding: a zone in mm is rounded down to ``zone_step_mm``; the
eccentric phase zone so that the arc it spans at the eccentricity e is a multiple of ``zone_step_mm``
(the eccentric centre's position, as a drawing gives it: 1 µm at e = 1.1 mm is 0.909 mrad).
"""
from __future__ import annotations

import functools
from dataclasses import asdict, dataclass, field, replace

from engine.assembly import AssemblyGeometry, OutputDesign
from engine.assembly_batch import build_assemblies
from engine.errors import ASSEMBLY_ERRORS, ERRORS, Registry
from engine.geometry import Design, Modification, PinBasis, ReducerGeometry, build_geometry

from ...model.assembly_sampling import assembly_standard_draws, sample_assemblies
from ..reliability.assembly_flags import assembly_mode_flags
from ..reliability.rounding import round_down_mm
from ..reliability.screened import mode_flags
from ...model.sampling import Tolerances, errors_from_draws, standard_draws, tolerances_class


def applicable_names(disks: int, nw: int) -> tuple[str, ...]:
    """Zones of ``ASSEMBLY_ERRORS`` beyond ``ERRORS`` that act on an assembly of ``disks`` disks and ``nw``
    output pins (0: ideal output), in registry order."""
    out = []
    for name in ASSEMBLY_ERRORS.zone_names:
        spec = ASSEMBLY_ERRORS[name]
        if name in ERRORS.zone_names or (spec.of_output and nw == 0):
            continue
        out.append(name)
    return tuple(out)


def variable_names(disks: int, nw: int) -> tuple[str, ...]:
    """Assembly zones that are design variables: the eccentric phase with disks > 1, the output-pin
    mechanism's errors with nw > 0."""
    return tuple(k for k in applicable_names(disks, nw) if ASSEMBLY_ERRORS[k].of_output or disks > 1)


@functools.lru_cache(maxsize=None)
def _registry(names: tuple[str, ...]) -> Registry:
    return Registry([ERRORS[k] for k in ERRORS] + [ASSEMBLY_ERRORS[k] for k in names])


@functools.lru_cache(maxsize=None)
def _tolerances(names: tuple[str, ...]) -> type:
    return tolerances_class(_registry(names), "AssemblyTolerances")


@dataclass(frozen=True)
class AssemblySpec:
    """The assembly of an optimisation: ``disks``, the output mechanism (``nw`` = 0: ideal) and the zones of
    the applicable assembly errors that are not design variables (``fixed_zones``)."""

    disks: int = 1
    nw: int = 0
    Rw: float = 0.0
    rw: float = 0.0
    rh: float = 0.0
    fixed_zones: dict = field(default_factory=dict)

    @classmethod
    def from_section(cls, section) -> "AssemblySpec":
        """From a loaded ``[assembly]`` section (``pipelines.settings.sections.AssemblySection``)."""
        fixed = {k: getattr(section, k) for k in applicable_names(section.disks, section.nw)
                 if k not in variable_names(section.disks, section.nw)}
        return cls(section.disks, section.nw, section.Rw, section.rw, section.rh, fixed)

    @property
    def variable_names(self) -> tuple[str, ...]:
        return variable_names(self.disks, self.nw)

    @property
    def registry(self) -> Registry:
        """``ERRORS`` then the assembly errors that are design variables (the zone order of x)."""
        return _registry(self.variable_names)

    @property
    def tolerances(self) -> type:
        """The zones' dataclass (fields: ``registry.zone_names``)."""
        return _tolerances(self.variable_names)

    def output(self) -> OutputDesign | None:
        return OutputDesign(self.nw, self.Rw, self.rw, self.rh) if self.nw else None

    def as_dict(self) -> dict:
        return asdict(self)

    def zones(self, tol) -> dict[str, float]:
        """Zone of every error drawn for this assembly: the design variables ``tol`` and the fixed zones."""
        return {**self.fixed_zones, **tol.as_dict()}

    # -- what the optimisation asks of its reducer (the same methods as OneDiskSpec) ----------------
    #: the margin driver's margin models and subset simulation cover the one disk only
    margin_models = False
    subset_simulation = False

    def sample_flags(self, executor, design: Design, modification: Modification, tol, seed: int, start: int,
                     count: int, how, ke_limit_arcsec: float, backlash_limit_arcsec: float):
        """Failure flags of fresh assemblies ``start .. start + count`` of stream ``seed`` at ``tol``."""
        g = sample_assemblies(design, modification, self.disks, self.output(), self.zones(tol), seed, start, count)
        return assembly_mode_flags(executor, g, how, ke_limit_arcsec, backlash_limit_arcsec)

    def recommended(self, result: dict):
        """The recommended zones of an optimize run's result row."""
        return self.tolerances(*result["recommended_zones"])

    def zones_of(self, result: dict) -> dict:
        """Zone name -> the result row's recommended zone (None where the row has none)."""
        return dict(zip(self.registry.zone_names, result["recommended_zones"]))

    def result_columns(self, tol) -> dict:
        """The result row's columns of the recommendation beyond the ``tz_*`` ones."""
        return {"recommended_zones": [float(v) for v in tol.as_dict().values()]}

    def draws(self, design: Design, seed: int, samples: int) -> "AssemblyDraws":
        """The optimisation's common random numbers of this reducer (:class:`AssemblyDraws`)."""
        return AssemblyDraws(design, self, seed, samples)

    def summary(self) -> dict | None:
        """The ``assembly`` block of the optimize command's JSON (None for the one disk)."""
        return {"disks": self.disks, "nw": self.nw,
                "zone_units": {k: self.registry[k].unit for k in self.registry.zone_names}}


@dataclass(frozen=True)
class OneDiskSpec:
    """The one disk with the ideal output as an optimisation's reducer: the twin of :class:`AssemblySpec`
    (the same attributes and methods), so ``OptimizeConfig.reducer`` answers for either kind and the
    optimisation's modules do not test which they hold."""

    disks = 1
    nw = 0
    fixed_zones = {}
    margin_models = True
    subset_simulation = True

    @property
    def variable_names(self) -> tuple[str, ...]:
        return ()

    @property
    def registry(self) -> Registry:
        return ERRORS

    @property
    def tolerances(self) -> type:
        return Tolerances

    def output(self) -> None:
        return None

    def zones(self, tol) -> dict[str, float]:
        return tol.as_dict()

    def sample_flags(self, executor, design: Design, modification: Modification, tol, seed: int, start: int,
                     count: int, how, ke_limit_arcsec: float, backlash_limit_arcsec: float):
        g = executor.sample_geometry(design, modification, tol, seed, start, count)
        return mode_flags(executor, g, how, ke_limit_arcsec, backlash_limit_arcsec)

    def recommended(self, result: dict):
        return Tolerances(**{k: result[f"tz_{k}_mm"] for k in ERRORS.zone_names})

    def zones_of(self, result: dict) -> dict:
        return {k: result.get(f"tz_{k}_mm") for k in ERRORS.zone_names}

    def result_columns(self, tol) -> dict:
        return {}

    def draws(self, design: Design, seed: int, samples: int) -> "OneDiskDraws":
        return OneDiskDraws(design, seed, samples)

    def summary(self) -> dict | None:
        return None


#: the one-disk reducer of every config without an ``[assembly]``
ONE_DISK = OneDiskSpec()


def round_zones_down(tol, step_mm: float, design: Design):
    """``tol`` with each zone rounded down: mm to ``step_mm``, an angle so that its arc at the eccentricity
    ``design.e`` is a multiple of ``step_mm``."""
    out = {}
    for name, value in tol.as_dict().items():
        unit = tol.registry[name].unit
        out[name] = round_down_mm(value, step_mm) if unit == "mm" else round_down_mm(value * design.e, step_mm) / design.e
    return replace(tol, **out)


class AssemblyDraws:
    """The common random numbers of an assembly optimisation and the geometry they give at any zones."""

    #: the screened decision of assemblies (pipelines.jobs.reliability.assembly_flags)
    flags = staticmethod(assembly_mode_flags)
    #: the margin driver's margin models cover the one-disk reducer only
    has_margin_models = False

    def __init__(self, design: Design, spec: AssemblySpec, seed: int, samples: int):
        self.design, self.spec = design, spec
        self.draws = assembly_standard_draws(seed, 0, samples, design.np, spec.disks, spec.nw)

    def geometry(self, tol, modification: Modification, idx=None) -> AssemblyGeometry:
        """Assemblies ``idx`` (all by default) at zones ``tol`` and ``modification``: the draws rescaled."""
        sel = slice(None) if idx is None else idx
        zones = self.spec.zones(tol)
        errors = {}
        for name, d in self.draws.items():
            spec = ASSEMBLY_ERRORS[name]
            errors[name] = spec.scale(d[sel], zones.get(name, 0.0) if spec.has_zone else None)
        return build_assemblies(self.design, modification, self.spec.disks, self.spec.output(), errors,
                                n=errors["A_Rrp"].shape[0])


class OneDiskDraws:
    """The common random numbers of a one-disk optimisation (ideal output) and the geometry they give at
    any zones: the twin of :class:`AssemblyDraws` (same methods), so
    the problem holds either without asking which (``OptimizeConfig.reducer.draws``)."""

    #: the screened decision of one-disk reducers (pipelines.jobs.reliability.screened)
    flags = staticmethod(mode_flags)
    #: the margin driver's finite-difference margin models cover this reducer
    has_margin_models = True

    def __init__(self, design, seed: int, samples: int):
        self.design = design
        self.draws = standard_draws(seed, 0, samples, design.np)
        self.basis = PinBasis.of(design.np, ERRORS["Re_theta"].scale(self.draws["Re_theta"], None))

    def geometry(self, tol, modification: Modification, idx=None) -> ReducerGeometry:
        """Reducers ``idx`` (all by default) at zones ``tol`` and ``modification``: the draws rescaled."""
        sel = slice(None) if idx is None else idx
        e = errors_from_draws({k: v[sel] for k, v in self.draws.items()}, tol)
        return build_geometry(self.design, e, modification.dRp, modification.dRrp, self.basis.rows(sel))
