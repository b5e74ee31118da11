"""Every section of the TOML configuration, declared here and nowhere else.

Sections (defaults: the thesis example, Table 2-1, and class-1 set 1 of §4.5, Table 4-3)::

    [design]            nc, Rp, Rrp, e                       (mm)
    [modification]      dRp, dRrp                            (mm)
    [tolerances]        one zone per error of the registry engine.errors (mm; σ = TZ/6)
    [limits]            ke_arcsec, backlash_arcsec
    [sampling]          samples, seed, start_deg, stop_deg, step_deg, solver, maxima
    [assembly]          disks, output pins (nw, Rw, rw, rh) and the zones of ASSEMBLY_ERRORS beyond [tolerances]
    [optimize]          problem_class, evaluations, max_failure_rate (Pc), driver, ... (thesis §4.4.4)
    [optimize_bounds]   [lower, upper] mm of each design variable (Table 4-I; assembly zones optional)
    [optimize_weights]  cost weights w_i of f = Σ w_i·TZ_i (§4.4.2; assembly zones optional)
    [verify]            re-sampling of an optimum (§4.5.2)
    [executor]          where the work runs (not recorded in run parameters)
    [ingest]            lot name of an inspection ingest (recorded as the run's ``lot`` parameter)
    [nightly]           the nightly pipeline
    [loaded]            the loaded analysis: rated torque, face width, contact law, materials, limits

Each section is a frozen dataclass whose every key has a default and a ``help`` text. A bad value
raises :class:`SettingError` with the key, which :func:`pipelines.settings.config.load_config` turns into a
``ConfigError`` naming the file and ``[section] key``. A new section: one dataclass here, decorated
with ``@_section("name")``.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, fields
from typing import Any, Optional

from engine.analysis import MAXIMA_METHODS, SOLVERS
from engine.errors import ASSEMBLY_ERRORS, ERRORS, Registry
from engine.geometry import Design, Modification

from ..model.sampling import Tolerances, tolerances_class

#: section name -> dataclass, in declaration order
SECTIONS: dict[str, type] = {}

DRIVERS = ("margin", "scipy-direct", "scipy-direct-l", "nlopt-orig-direct")
INFEASIBLE_MODES = ("penalty", "hidden")
EXECUTOR_KINDS = ("local", "dask")
#: MAXIMA_METHODS (how each reducer's maxima are obtained) and SOLVERS: engine.analysis, imported above


def samples_needed(pc: float, confidence: float) -> int:
    """Fewest reducers whose Clopper–Pearson bound with no failure is <= ``pc`` (29 956 for 1e-4 at 0.95):
    :func:`pipelines.model.bounds.samples_to_demonstrate` with k = 0, the one definition (imported when
    called: scipy.stats stays out of the configuration's import)."""
    from ..model.bounds import samples_to_demonstrate

    return samples_to_demonstrate(pc, 0, confidence)


class SettingError(ValueError):
    """A bad value of one key (``key`` None: of the section as a whole)."""

    def __init__(self, key: str | None, message: str):
        super().__init__(f"{key}: {message}" if key else message)
        self.key, self.message = key, message


def _section(name: str):
    def declare(cls):
        for f in dataclasses.fields(cls):
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise TypeError(f"config section [{name}] key {f.name} needs a default")
        SECTIONS[name] = cls
        return cls

    return declare


def _engine_check(section) -> None:
    """Run the engine's own validation; its field ``design.nc`` becomes key ``nc``."""
    from engine.geometry import GeometryError

    try:
        section.engine()
    except GeometryError as exc:
        key = exc.field.split(".")[-1]
        raise SettingError(key if key in {f.name for f in fields(section)} else None, exc.message) from None


def _help(text: str, **kw):
    return field(metadata={"help": text}, **kw)


@_section("design")
@dataclass(frozen=True)
class DesignSection:
    """Nominal design (thesis Table 2-1)."""

    nc: int = _help("disk teeth (np = nc + 1 pins)", default=10)
    Rp: float = _help("pin-circle radius, mm", default=30.0)
    Rrp: float = _help("pin radius, mm", default=3.0)
    e: float = _help("crank eccentricity, mm", default=1.1)
    np: Optional[int] = _help("pins; optional, must equal nc + 1 (as in case files)", default=None)

    def __post_init__(self):
        if self.np is not None and self.np != self.nc + 1:
            raise SettingError("np", f"must equal nc + 1 = {self.nc + 1}, got {self.np}")
        _engine_check(self)

    def engine(self) -> Design:
        return Design(self.nc, self.Rp, self.Rrp, self.e)


@_section("modification")
@dataclass(frozen=True)
class ModificationSection:
    """Profile modification (thesis §2.3), mm."""

    dRp: float = _help("pin-circle radius modification, mm", default=0.02)
    dRrp: float = _help("equidistant (pin radius) modification, mm", default=0.03)

    def __post_init__(self):
        _engine_check(self)

    def engine(self) -> Modification:
        return Modification(self.dRp, self.dRrp)


class _TolerancesBase:
    def __post_init__(self):
        for f in dataclasses.fields(self):
            if getattr(self, f.name) < 0:
                raise SettingError(f.name, "a tolerance zone must be >= 0 mm")

    def engine(self) -> Tolerances:
        return tolerances_class(self.registry)(**dataclasses.asdict(self))


def _registry_section(name: str, base: type, doc: str, entries: list, registry: Registry) -> type:
    cls = dataclasses.make_dataclass(name, entries, bases=(base,), frozen=True,
                                     namespace={"__doc__": doc, "registry": registry})
    cls.__module__ = __name__
    return cls


def tolerances_section(registry: Registry = ERRORS) -> type:
    """``[tolerances]`` of ``registry``: one zone width (mm) per error with a zone (σ = TZ/6)."""
    return _registry_section(
        "TolerancesSection", _TolerancesBase,
        "Tolerance zone widths, mm (σ = TZ/6; thesis Table 4-3, class-1 set 1, Ns = 1000).",
        [(k, float, _help(f"{registry[k].label} zone, mm", default=registry[k].default_zone_mm))
         for k in registry.zone_names], registry)


TolerancesSection = _section("tolerances")(tolerances_section())


@_section("limits")
@dataclass(frozen=True)
class LimitsSection:
    """Failure limits (thesis §4.4.4)."""

    ke_arcsec: float = _help("max kinematic error limit, arcsec", default=150.0)
    backlash_arcsec: float = _help("max backlash limit, arcsec", default=500.0)

    def __post_init__(self):
        for f in dataclasses.fields(self):
            if getattr(self, f.name) <= 0:
                raise SettingError(f.name, f"a limit must be > 0 arcsec")


@_section("sampling")
@dataclass(frozen=True)
class SamplingSection:
    """Monte Carlo sample count, seed, input grid and solver (thesis §4.4: 10° steps in optimisation)."""

    samples: int = _help("Monte Carlo samples (reducers)", default=1000)
    seed: int = _help("random seed (common random numbers: same seed, same standard draws)", default=0)
    start_deg: float = _help("first input crank angle, deg", default=0.0)
    stop_deg: float = _help("last input crank angle, deg (inclusive)", default=360.0)
    step_deg: float = _help("input step of the grid, deg (the grid method, and the curves of analyze)",
                            default=10.0)
    solver: str = _help("exact or tpdpm", default="exact")
    maxima: str = _help("refined: max KE / backlash / min clearance over the continuous input angle; grid: "
                        "over the grid of step_deg (the thesis)", default="refined")

    def __post_init__(self):
        if self.samples < 1:
            raise SettingError("samples", "must be >= 1")
        if self.seed < 0:
            raise SettingError("seed", "must be >= 0")
        if self.solver not in SOLVERS:
            raise SettingError("solver", f"must be {' or '.join(SOLVERS)}, got {self.solver!r}")
        if self.step_deg <= 0:
            raise SettingError("step_deg", "must be > 0")
        if self.stop_deg < self.start_deg:
            raise SettingError("stop_deg", "must be >= start_deg")
        from engine.analysis import input_angle_count

        try:  # at most MAX_INPUT_ANGLES angles per reducer, and no overflow of the range
            input_angle_count(self.start_deg, self.stop_deg, self.step_deg)
        except ValueError as exc:
            key, _, message = str(exc).partition(": ")
            raise SettingError(key.split(".")[-1], message) from None

        if self.maxima not in MAXIMA_METHODS:
            raise SettingError("maxima", f"must be one of {', '.join(MAXIMA_METHODS)}, got {self.maxima!r}")


class _AssemblyBase:
    """Keys of ``[assembly]`` beyond the zones: how many disks, and the output-pin mechanism."""

    def __post_init__(self):
        if self.disks < 1:
            raise SettingError("disks", f"must be >= 1, got {self.disks}")
        if self.nw < 0:
            raise SettingError("nw", f"must be >= 0 (0: ideal output), got {self.nw}")
        if self.nw:
            for key in ("Rw", "rw", "rh"):
                if not getattr(self, key) > 0:
                    raise SettingError(key, f"must be > 0 mm with nw = {self.nw} output pins")
        for name in self.zone_names:
            if getattr(self, name) < 0:
                raise SettingError(name, "a tolerance zone must be >= 0")

    @property
    def zone_names(self) -> tuple[str, ...]:
        return tuple(k for k in self.registry.zone_names if k not in ERRORS.zone_names)

    @property
    def is_assembly(self) -> bool:
        """More than one disk or an output mechanism: evaluated by ``engine.assembly_batch``."""
        return self.disks > 1 or self.nw > 0

    @property
    def record_in_runs(self) -> bool:
        """A single disk with the ideal output is today's reducer: its runs' parameters are unchanged."""
        return self.is_assembly

    def output(self):
        """``engine.assembly.OutputDesign`` of the section, or None (ideal output)."""
        from engine.assembly import OutputDesign

        return OutputDesign(self.nw, self.Rw, self.rw, self.rh) if self.nw else None

    def zones(self) -> dict[str, float]:
        """Zone of each error of ``[assembly]`` (in the error's unit)."""
        return {k: getattr(self, k) for k in self.zone_names}


def assembly_section(registry: Registry = ASSEMBLY_ERRORS) -> type:
    """``[assembly]``: disks, output mechanism and a zone per error of ``registry`` not in ``[tolerances]``."""
    own = [k for k in registry.zone_names if k not in ERRORS.zone_names]
    return _registry_section(
        "AssemblySection", _AssemblyBase,
        "Phased disks and the output-pin mechanism (docs/assemblies.md); zones σ = TZ/6, in each error's unit.", [
            ("disks", int, _help("disks on eccentrics 2π/N apart (1: the thesis reducer)", default=1)),
            ("nw", int, _help("output pins (0: ideal output, no output-pin mechanism)", default=0)),
            ("Rw", float, _help("output pin (and disk hole) circle radius, mm", default=0.0)),
            ("rw", float, _help("output pin radius, mm", default=0.0)),
            ("rh", float, _help("disk hole radius, mm (rh − rw >= e)", default=0.0)),
            *((k, float, _help(f"{registry[k].label} zone, {registry[k].unit}", default=registry[k].default_zone_mm))
              for k in own),
        ], registry)


AssemblySection = _section("assembly")(assembly_section())


@_section("optimize")
@dataclass(frozen=True)
class OptimizeSection:
    """Reliability-based tolerance optimisation (Eq. 4.3–4.6) and its DIRECT driver."""

    problem_class: int = _help("1: fixed [modification]; 2: dRp and dRrp − dRp optimised too", default=1)
    evaluations: int = _help("DIRECT budget, Monte Carlo passes (thesis: 500 class 1, 1000 class 2)", default=500)
    max_failure_rate: float = _help("Pc: allowed N_f/Ns for KE and for backlash (Eq. 4.1–4.2)", default=0.0001)
    driver: str = _help("margin (margin-guided search on the zone grid, single-disk reducer) | scipy-direct | "
                        "scipy-direct-l | nlopt-orig-direct", default="scipy-direct")
    infeasible: str = _help("penalty (exact L1, graded) | hidden (no value where infeasible)", default="penalty")
    penalty_mm_per_failure: float = _help("L1 penalty weight μ, mm per failing sample beyond Pc·Ns", default=1.0)
    samples: Any = _help("N, common-random-number reducers per point: \"auto\" = the fewest that can "
                         "demonstrate Pc at `confidence` with no failure (29 956 for Pc = 1e-4), or a number "
                         ">= that", default="auto")
    confidence: float = _help("one-sided confidence of the Clopper–Pearson bound that must be <= Pc", default=0.95)
    zone_step_mm: float = _help("recommended zones are rounded down to this manufacturable step, mm", default=0.001)
    verify: bool = _help("verify the recommendation on fresh reducers and repair it until it passes", default=True)
    repair_factor: float = _help("not used: a repair step backs off along the failing reducers' margin gradient "
                                 "per unit weight (one disk and assemblies alike); the key is kept so that older "
                                 "configuration files still load", default=0.9)
    max_repairs: int = _help("repair: back-off steps at most before giving up", default=30)
    it_grade: int = _help("0: the [optimize_bounds] box as given; 1..18: the upper bounds of the size-type zones "
                          "(the pin radius A_Rrp; an assembly's pin and hole radii; not the position zones such as A_Rp) at most "
                          "half the ISO 286 IT grade's diameter tolerance (thesis §5.2 item 4)",
                          default=0)
    threads: int = _help("engine threads", default=2)

    def __post_init__(self):
        if self.problem_class not in (1, 2):
            raise SettingError("problem_class", f"must be 1 (fixed modification) or 2 (modification optimised), "
                             f"got {self.problem_class}")
        if self.evaluations < 1:
            raise SettingError("evaluations", f"must be >= 1, got {self.evaluations}")
        if not 0 <= self.max_failure_rate < 1:
            raise SettingError("max_failure_rate", f"must be in [0, 1), got {self.max_failure_rate}")
        if self.driver not in DRIVERS:
            raise SettingError("driver", f"must be one of {', '.join(DRIVERS)}, got {self.driver!r}")
        if self.infeasible not in INFEASIBLE_MODES:
            raise SettingError("infeasible", f"must be one of {', '.join(INFEASIBLE_MODES)}, got {self.infeasible!r}")
        if self.penalty_mm_per_failure <= 0:
            raise SettingError("penalty_mm_per_failure", f"must be > 0, got {self.penalty_mm_per_failure}")
        if not 0 < self.max_failure_rate < 1:
            raise SettingError("max_failure_rate", f"must be in (0, 1), got {self.max_failure_rate}")
        if not 0.5 <= self.confidence < 1:
            raise SettingError("confidence", f"must be in [0.5, 1), got {self.confidence}")
        needed = samples_needed(self.max_failure_rate, self.confidence)
        if self.samples != "auto" and (isinstance(self.samples, bool) or not isinstance(self.samples, int)
                                       or self.samples < needed):
            raise SettingError("samples", f"must be \"auto\" or an integer >= {needed} (the fewest that can "
                               f"demonstrate Pc = {self.max_failure_rate:g} at {self.confidence:g}), "
                               f"got {self.samples!r}")
        if not self.zone_step_mm > 0:
            raise SettingError("zone_step_mm", f"must be > 0, got {self.zone_step_mm}")
        if not 0 < self.repair_factor < 1:
            raise SettingError("repair_factor", f"must be in (0, 1), got {self.repair_factor}")
        if not 0 <= self.it_grade <= 18:
            raise SettingError("it_grade", f"must be 0 (off) or an ISO 286 grade 1..18, got {self.it_grade}")
        if self.max_repairs < 0:
            raise SettingError("max_repairs", f"must be >= 0, got {self.max_repairs}")
        if self.threads < 1:  # issue 23.10: this check sat after a return
            raise SettingError("threads", f"must be >= 1, got {self.threads}")

    @property
    def resolved_samples(self) -> int:
        """N: ``samples``, or for \"auto\" the fewest reducers that can demonstrate Pc."""
        return samples_needed(self.max_failure_rate, self.confidence) if self.samples == "auto" else self.samples


def _bound(text: str, lo: float, hi: float):
    return _help(f"{text}, [lower, upper] mm", default_factory=lambda: [lo, hi])


class _OptionalKeys:
    """Keys declared with default None (the zones of ``ASSEMBLY_ERRORS`` beyond ``ERRORS``): unset they take
    the registry's value, and a run records them only when set (single-disk run parameters are unchanged)."""

    optional_keys: tuple[str, ...] = ()

    def recorded(self) -> dict:
        """The section as run parameters: every key but the optional keys left unset."""
        return {k: v for k, v in dataclasses.asdict(self).items() if not (v is None and k in self.optional_keys)}

    def set_keys(self) -> tuple[str, ...]:
        """The optional keys given a value."""
        return tuple(k for k in self.optional_keys if getattr(self, k) is not None)


class _BoundsBase(_OptionalKeys):
    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None and f.name in self.optional_keys:
                continue
            if len(v) != 2:
                raise SettingError(f.name, f"must be [lower, upper] in mm, got {list(v)}")
            lo, hi = v
            if lo > hi:
                raise SettingError(f.name, f"lower bound {lo} > upper bound {hi}")
            if lo < 0 and f.name != "dRp":
                raise SettingError(f.name, f"must be >= 0 mm, got lower bound {lo}")


class _WeightsBase(_OptionalKeys):
    def __post_init__(self):
        for f in fields(self):
            if getattr(self, f.name) is None and f.name in self.optional_keys:
                continue
            if getattr(self, f.name) < 0:
                raise SettingError(f.name, f"a cost weight must be >= 0, got {getattr(self, f.name)}")
        if all(getattr(self, f.name) == 0 for f in fields(self) if f.name not in self.optional_keys):
            raise SettingError(None, "every cost weight is 0: the objective would be constant; give at least one weight > 0")


def _optional_names(registry: Registry, optional: Registry | None) -> tuple[str, ...]:
    return () if optional is None else tuple(k for k in optional.zone_names if k not in registry.zone_names)


def _with_optional(cls: type, names: tuple[str, ...]) -> type:
    cls.optional_keys = names
    return cls


def bounds_section(registry: Registry = ERRORS, optional: Registry | None = None) -> type:
    """``[optimize_bounds]``: the box of every zone of ``registry`` (Table 4-I), then (default None: the
    registry's box) every further zone of ``optional``, then the class-2 modification."""
    extra = _optional_names(registry, optional)
    return _with_optional(_registry_section(
        "OptimizeBoundsSection", _BoundsBase,
        "Box of the design variables, mm (Table 4-I; class-2 modification box chosen in module docs).", [
            *((k, list[float], _bound(f"{registry[k].label} zone", *registry[k].bounds_mm))
              for k in registry.zone_names),
            *((k, Optional[list[float]], _help(f"assembly: {optional[k].label} zone, [lower, upper] "
                                               f"{optional[k].unit} (default {list(optional[k].bounds_mm)})",
                                               default=None)) for k in extra),
            ("dRp", list[float], _bound("class 2: pin-circle radius modification", 0.0, 0.045)),
            ("dRrp_minus_dRp", list[float], _bound("class 2: dRrp − dRp (Eq. 4.6)", 0.002, 0.03)),
        ], registry), extra)


def weights_section(registry: Registry = ERRORS, optional: Registry | None = None) -> type:
    """``[optimize_weights]``: the cost weight of every zone of ``registry`` (§4.4.4), then (default None:
    the registry's weight) every further zone of ``optional``."""
    extra = _optional_names(registry, optional)
    return _with_optional(_registry_section(
        "OptimizeWeightsSection", _WeightsBase,
        "Cost weights w_i of the objective f = Σ w_i·TZ_i (thesis §4.4.2, 1 ≤ w ≤ 10).",
        [*((k, float, _help(registry[k].label, default=registry[k].weight)) for k in registry.zone_names),
         *((k, Optional[float], _help(f"assembly: {optional[k].label} (default {optional[k].weight:g})",
                                      default=None)) for k in extra)],
        registry), extra)


OptimizeBoundsSection = _section("optimize_bounds")(bounds_section(ERRORS, ASSEMBLY_ERRORS))
OptimizeWeightsSection = _section("optimize_weights")(weights_section(ERRORS, ASSEMBLY_ERRORS))


@_section("verify")
@dataclass(frozen=True)
class VerifySection:
    """Fresh verification of a recommendation: a single acceptance-sampling plan (ISO 2859-1 vocabulary).

    The plan (n, c) accepts a failure mode when at most c of n fresh reducers fail; it is the
    smallest n for which a design at the LTPD = ``max_failure_rate`` passes with probability
    ≤ β (consumer's risk, split over ``max_attempts`` verifications of one optimisation) and a
    design at the AQL = ``margin``·LTPD passes with probability ≥ 1 − α (producer's risk)
    (``pipelines.jobs.reliability.plan``; Pc = 1e-4 with the defaults: n = 254 989, c = 17).
    """

    samples: Any = _help("fresh reducers: \"auto\" = the plan's n (254 989 for Pc = 1e-4 with the default "
                         "risks), or a number >= that (c is then the largest count that keeps the consumer's risk)",
                         default="auto")
    step_deg: float = _help("input step of the grid method, deg (refined maxima need none)", default=1.0)
    maxima: str = _help("refined (the supremum over the input angle) | grid (the thesis's grid of step_deg)",
                        default="refined")
    seed: int | None = _help("seed of the fresh draws (default: derived from the optimisation seed)", default=None)
    threads: int = _help("engine threads", default=2)
    # -- the acceptance-sampling plan ------------------------------------------------------------
    max_failure_rate: Optional[float] = _help("LTPD: the failure rate a design must not have (default: "
                                              "[optimize] max_failure_rate, Pc)", default=None)
    margin: float = _help("design margin m: AQL = m·LTPD, the rate a good design has (0 < m < 1)", default=0.5)
    producer_risk: float = _help("α: at most this probability that a design at the AQL fails a verification",
                                 default=0.10)
    consumer_risk: float = _help("β: at most this probability that a design at the LTPD passes any of the "
                                 "max_attempts verifications of one optimisation", default=0.05)
    max_attempts: int = _help("declared maximum number of verification attempts of one optimisation "
                              "(each gets consumer_risk / max_attempts; the repair's back-off steps are attempts)",
                              default=3)

    def __post_init__(self):
        if self.samples != "auto" and (isinstance(self.samples, bool) or not isinstance(self.samples, int)
                                       or self.samples < 1):
            raise SettingError("samples", f"must be \"auto\" or an integer >= 1, got {self.samples!r}")
        if self.step_deg <= 0:
            raise SettingError("step_deg", f"must be > 0, got {self.step_deg}")
        if self.maxima not in MAXIMA_METHODS:
            raise SettingError("maxima", f"must be one of {', '.join(MAXIMA_METHODS)}, got {self.maxima!r}")
        if self.seed is not None and self.seed < 0:
            raise SettingError("seed", f"must be >= 0, got {self.seed}")
        if self.threads < 1:
            raise SettingError("threads", f"must be >= 1, got {self.threads}")
        if self.max_failure_rate is not None and not 0 < self.max_failure_rate < 1:
            raise SettingError("max_failure_rate", f"must be in (0, 1), got {self.max_failure_rate}")
        if not 0 < self.margin < 1:
            raise SettingError("margin", f"must be in (0, 1) (AQL = margin·LTPD), got {self.margin}")
        if not 0 < self.producer_risk < 0.5:
            raise SettingError("producer_risk", f"must be in (0, 0.5), got {self.producer_risk}")
        if not 0 < self.consumer_risk < 0.5:
            raise SettingError("consumer_risk", f"must be in (0, 0.5), got {self.consumer_risk}")
        if isinstance(self.max_attempts, bool) or not isinstance(self.max_attempts, int) or self.max_attempts < 1:
            raise SettingError("max_attempts", f"must be an integer >= 1, got {self.max_attempts!r}")


@_section("executor")
@dataclass(frozen=True)
class ExecutorSection:
    """Where evaluate, sample and each optimisation pass run (docs/scale-out.md)."""

    kind: str = _help("local (threads in this process) or dask (a dask.distributed cluster)", default="local")
    scheduler: str = _help("dask scheduler address (tcp://host:8786) or scheduler JSON file; "
                           "empty: kind = dask starts a local cluster", default="")
    connect_timeout_s: float = _help("seconds to wait for the scheduler and its first worker", default=10.0)
    retries: int = _help("re-runs of a partition whose task raised (worker deaths are re-run by Dask)",
                         default=2)
    partition_rows: int = _help("reducers per partition (0: about 4 per worker thread, 64..8192)", default=0)
    workers: int = _help("worker processes of the local cluster started when scheduler is empty "
                         "(0: one per core)", default=0)

    record_in_runs = False  # not a key: pipelines.settings.config leaves this section out of run parameters

    def __post_init__(self):
        if self.kind not in EXECUTOR_KINDS:
            raise SettingError("kind", f"must be local or dask, got {self.kind!r}")
        if not self.connect_timeout_s > 0:
            raise SettingError("connect_timeout_s", f"must be > 0 s, got {self.connect_timeout_s}")
        for name in ("retries", "partition_rows", "workers"):
            if getattr(self, name) < 0:
                raise SettingError(name, f"must be >= 0, got {getattr(self, name)}")


@_section("form")
@dataclass(frozen=True)
class FormSection:
    """Form tolerance of a traced disk profile (ISO 1101 profile of a line), judged after registration."""

    profile_pv_mm: float = _help(
        "zone width of each tooth's residual form (peak-to-valley after the registration fits centre, rotation, "
        "D_A and per-tooth pitch), mm; cyclo's default, not the thesis's", default=0.005)

    def __post_init__(self):
        if isinstance(self.profile_pv_mm, bool) or not 0.0 < self.profile_pv_mm <= 1.0:
            raise SettingError("profile_pv_mm", f"must lie in (0, 1] mm, got {self.profile_pv_mm!r}")


@_section("ingest")
@dataclass(frozen=True)
class IngestSection:
    """Inspection ingest (``cyclo ingest``): how the lot is named."""

    lot: str = _help("lot name stored with the ingest run (empty: the name of the input folder)", default="")

    record_in_runs = False  # not a key: the lot is recorded as the run's own ``lot`` parameter

    def __post_init__(self):
        import unicodedata

        if not isinstance(self.lot, str) or len(self.lot) > 64 or ";" in self.lot or any(
                unicodedata.category(c)[0] == "C" or unicodedata.category(c) in ("Zl", "Zp") for c in self.lot):
            raise SettingError("lot", "must be text of at most 64 characters without ';' or control characters "
                               "(terminal escapes, bidirectional overrides)")


@_section("nightly")
@dataclass(frozen=True)
class NightlySection:
    """The nightly pipeline (inspection lots to ingest, where reports go, which stages run)."""

    inspection: list[str] = field(default_factory=lambda: ["inspection/csv"],
                                  metadata={"help": "inspection lots: each a directory or file (relative to the config file)"})
    report_dir: str = field(default="reports", metadata={"help": "directory of the HTML reports (relative to the working directory)"})
    optimize: bool = field(default=True, metadata={"help": "run the optimise and verify stages"})
    lot_step_deg: float = field(default=1.0, metadata={"help": "input step of the lot evaluation, deg ([sampling] "
                                                         "step_deg is the optimisation's)"})

    def __post_init__(self):
        if not isinstance(self.inspection, list) or not all(isinstance(p, str) and p for p in self.inspection):
            raise SettingError("inspection", "must be a list of paths")
        if not self.lot_step_deg > 0:
            raise SettingError("lot_step_deg", f"must be > 0, got {self.lot_step_deg}")
        if not self.report_dir:
            raise SettingError("report_dir", "must not be empty")




@_section("loaded")
@dataclass(frozen=True)
class LoadedSection:
    """The loaded analysis (docs/loaded.md): the keys of a case file's ``"loaded"`` block, with the limits
    that judge it. Absent (every key at its default): no loaded analysis, and nothing is recorded."""

    rated_torque_Nm: Optional[float] = _help("rated torque T_r, N·m (required with any other key)", default=None)
    face_width_mm: Optional[float] = _help("face width L of the disk and pins, mm (required with any other key)",
                                           default=None)
    test_torque_fraction: float = _help("x: lost motion is θ(−x·T_r) − θ(+x·T_r), 0 < x < 0.5", default=0.03)
    contact_law: str = _help("johnson (line contact, Johnson eq. 4.45) | palmgren", default="johnson")
    pin: Any = _help("the pins' material, {E_MPa = 206000, nu = 0.3} (steel)", default=None)
    disk: Any = _help("the disk's material, {E_MPa = 206000, nu = 0.3} (steel)", default=None)
    allowable_hertz_MPa: Optional[float] = _help("limit: a reducer fails when its max Hertz pressure p0 exceeds it, MPa",
                                                 default=None)
    lost_motion_arcmin: Optional[float] = _help("limit: a reducer fails when its max lost motion exceeds it, arcmin",
                                                default=None)
    min_rigidity_Nm_per_arcmin: Optional[float] = _help("limit: a reducer fails when its min torsional rigidity is "
                                                        "below it, N·m/arcmin", default=None)
    step_deg: float = _help("input step of the loaded grid of `cyclo evaluate`, deg, over the evaluation's range "
                            "(10: 37 angles a turn; the loaded extrema are this grid's)", default=10.0)

    def given(self) -> dict:
        """The keys set to something other than their default (the ``"loaded"`` block they make)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) != f.default}

    @property
    def enabled(self) -> bool:
        return bool(self.given())

    def spec(self):
        """The :class:`engine.loaded.LoadedSpec`, or None without a ``[loaded]`` section."""
        from engine.loaded import loaded_spec

        return loaded_spec({k: v for k, v in self.given().items() if k != "step_deg"}) if self.enabled else None

    def recorded(self):
        """Run parameters: the keys given (None without a section, so a run without one records nothing)."""
        return self.given() or None

    def __post_init__(self):
        from engine.loaded import LoadedSpecError

        if isinstance(self.step_deg, bool) or not isinstance(self.step_deg, (int, float)) \
                or not 0 < self.step_deg < float("inf"):
            raise SettingError("step_deg", f"must be a finite number > 0, got {self.step_deg!r}")
        try:
            self.spec()
        except LoadedSpecError as exc:
            raise SettingError(exc.field.split(".", 1)[1] if "." in exc.field else None, exc.message) from None


@_section("lake")
@dataclass(frozen=True)
class LakeSection:
    """The parquet lake's housekeeping (``cyclo lake gc``)."""

    keep_replaced_days: float = _help("days a replaced run is kept in the lake's _history folder "
                                      "(`cyclo lake restore RUN` puts it back) before `cyclo lake gc` deletes it",
                                      default=30.0)

    record_in_runs = False  # not a key: housekeeping, not what a run computes

    def __post_init__(self):
        if not (isinstance(self.keep_replaced_days, (int, float)) and self.keep_replaced_days >= 0):
            raise SettingError("keep_replaced_days", f"must be >= 0 days, got {self.keep_replaced_days!r}")
