"""Config sections of the tolerance optimisation (thesis §4.4.4, DESIGN.md §6).

Declared in ``pipelines.settings.sections`` (one TOML file for every command), next to the shared
sections: ``[design]``, ``[modification]`` (class 1: the fixed dRp, dRrp), ``[limits]`` (150″ KE,
500″ backlash) and ``[sampling]`` (Ns = ``samples`` 1000, ``seed``, 0–360° by ``step_deg`` 10°,
``solver``). Ours, every key with the thesis default::

    [optimize]          problem_class, evaluations, max_failure_rate (Pc), driver, infeasible,
                        penalty_mm_per_failure, samples ("auto": N to demonstrate Pc),
                        confidence, zone_step_mm, verify, repair_factor, max_repairs, threads
    [optimize_bounds]   A_Rrp, A_Rp, Re, D_A, Fp, A_A = [lower, upper] mm (Table 4-I);
                        class 2 also dRp and dRrp_minus_dRp
    [optimize_weights]  A_Rrp 10, A_Rp 1, Re 1, D_A 2, Fp 2, A_A 3 (§4.4.4)
    [verify]            samples "auto", maxima "refined", step_deg 1 (grid), seed (default: derived)

``[sampling] maxima`` ("refined" by default, or "grid" of ``step_deg``) says how each reducer's
maxima are obtained during the optimisation; ``[sampling] samples`` is not used here (N comes from
``[optimize] samples``).

Class 2 (Eq. 4.5–4.6) makes the modification a design variable. Instead of the constraint
0.002 ≤ dRrp − dRp ≤ 0.03 the problem is parametrised by ``dRp`` and ``dRrp_minus_dRp`` whose box
*is* that constraint, so DIRECT (a box method) never samples an infeasible modification. Chosen
box: dRp ∈ [0, 0.045] mm (contains every thesis set of Table 4-1 and the class-2 optimum 0.0154)
and dRrp − dRp ∈ [0.002, 0.03] mm, so dRrp ∈ [0.002, 0.075] mm.

With an ``[assembly]`` section (disks > 1 or output pins) the problem is an assembly's
(:mod:`pipelines.jobs.optimize.assembly`): the applicable assembly zones follow the single-disk zones in
the design vector, with their boxes and weights from ``[optimize_bounds]`` / ``[optimize_weights]``
(registry defaults where not given), and the maxima are grid maxima of ``[sampling] step_deg``
(``[verify] step_deg`` in the fresh verification) whatever ``maxima`` says; the run records that.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from engine.geometry import Design, Modification, min_convex_curvature_radius

from engine.errors import ERRORS, Registry

from ...settings.config import Config, ConfigError, load_config
from ...settings.sections import OptimizeBoundsSection, OptimizeWeightsSection, samples_needed
from .assembly import ONE_DISK, AssemblySpec, OneDiskSpec  # noqa: F401 (OneDiskSpec: the annotation)

MODIFICATION_VARIABLES = ("dRp", "dRrp_minus_dRp")


def design_variable_names(problem_class: int, registry: Registry = ERRORS) -> tuple[str, ...]:
    """The optimisation vector: the zones of ``registry`` in its order, then (class 2) the modification."""
    return registry.zone_names + (MODIFICATION_VARIABLES if problem_class == 2 else ())


@dataclass(frozen=True)
class InputRange:
    start_deg: float = 0.0
    stop_deg: float = 360.0
    step_deg: float = 10.0


@dataclass(frozen=True)
class OptimizeConfig:
    """A fully resolved tolerance-optimisation problem and its driver settings (thesis defaults)."""

    problem_class: int = 1
    design: Design = field(default_factory=lambda: Design(10, 30.0, 3.0, 1.1))
    modification: Modification = field(default_factory=lambda: Modification(0.02, 0.03))
    bounds_mm: dict = field(default_factory=lambda: {k: tuple(v) for k, v in asdict(OptimizeBoundsSection()).items()
                                                     if v is not None})
    weights: dict = field(default_factory=lambda: {k: v for k, v in asdict(OptimizeWeightsSection()).items()
                                                   if v is not None})
    ke_limit_arcsec: float = 150.0
    backlash_limit_arcsec: float = 500.0
    max_failure_rate: float = 0.0001
    samples: int = 1000
    seed: int = 0
    evaluations: int = 500
    input: InputRange = field(default_factory=InputRange)
    solver: str = "exact"
    driver: str = "scipy-direct"
    infeasible: str = "penalty"
    penalty_mm_per_failure: float = 1.0
    maxima: str = "refined"
    confidence: float = 0.95
    zone_step_mm: float = 0.001
    verify: bool = True
    verify_samples: int | None = None  # None: the verification plan's n
    verify_maxima: str = "refined"
    verify_step_deg: float = 1.0
    repair_factor: float = 0.9
    max_repairs: int = 30
    threads: int = 2
    assembly: AssemblySpec | None = None  # None: the single-disk reducer with the ideal output
    # -- the verification plan ([verify], pipelines.jobs.reliability.plan) -------------------------------
    # LTPD (None: max_failure_rate, Pc), AQL = margin·LTPD, producer's risk α, consumer's risk β over
    # at most verify_max_attempts verification attempts of one optimisation (β / attempts each).
    verify_max_failure_rate: float | None = None
    verify_margin: float = 0.5
    verify_producer_risk: float = 0.10
    verify_consumer_risk: float = 0.05
    verify_max_attempts: int = 3

    @property
    def verify_ltpd(self) -> float:
        """The plan's LTPD: ``[verify] max_failure_rate``, else Pc of the optimisation."""
        return self.max_failure_rate if self.verify_max_failure_rate is None else self.verify_max_failure_rate

    def verification_plan(self, attempts: int | None = None, samples: int | None = None):
        """The acceptance-sampling plan of one verification attempt (:class:`~pipelines.jobs.reliability.plan.SamplingPlan`).

        ``attempts`` (default ``verify_max_attempts``): the consumer's risk is split over that many
        attempts. ``samples`` (default ``verify_samples``, None: the chosen plan's n): a larger n keeps
        the LTPD and the per-attempt consumer's risk with the largest c they allow; a smaller one
        cannot meet both risks and raises ``ValueError``.
        """
        from ..reliability.plan import choose_plan, plan_for_samples, split_consumer_risk

        beta = split_consumer_risk(self.verify_consumer_risk, self.verify_max_attempts if attempts is None
                                   else attempts)
        plan = choose_plan(self.verify_ltpd, self.verify_margin, self.verify_producer_risk, beta)
        n = self.verify_samples if samples is None else samples
        return plan if n is None or n == plan.n else plan_for_samples(plan, int(n))

    @property
    def reducer(self) -> "AssemblySpec | OneDiskSpec":
        """The reducer optimised: the ``[assembly]`` spec, else the one disk with the ideal output
        (:data:`~pipelines.jobs.optimize.assembly.ONE_DISK`; the same methods: the one place that picks)."""
        return self.assembly or ONE_DISK

    @property
    def registry(self) -> Registry:
        """The errors whose zones are design variables, in design-vector order."""
        return self.reducer.registry

    @property
    def zone_names(self) -> tuple[str, ...]:
        return self.registry.zone_names

    @property
    def variable_names(self) -> tuple[str, ...]:
        return design_variable_names(self.problem_class, self.registry)

    def as_dict(self) -> dict:
        """Plain JSON-able parameters (recorded in the run manifest)."""
        d = asdict(self)
        d["bounds_mm"] = {k: list(self.bounds_mm[k]) for k in self.variable_names}
        if self.problem_class == 2:
            d.pop("modification")
        if self.assembly is None:
            d.pop("assembly")
        return d

    def fingerprint(self) -> str:
        """sha256 of everything that determines the result (not threads: they change only speed)."""
        d = self.as_dict()
        d.pop("threads")
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()

    @classmethod
    def from_dict(cls, d: dict) -> "OptimizeConfig":
        """Inverse of :meth:`as_dict` (a recorded run's parameters)."""
        d = dict(d)
        d["design"] = Design(**d["design"])
        d["modification"] = Modification(**d.get("modification") or {"dRp": 0.0, "dRrp": 0.0})
        d["bounds_mm"] = {k: tuple(v) for k, v in d["bounds_mm"].items()}
        d["input"] = InputRange(**d["input"])
        d["assembly"] = AssemblySpec(**d["assembly"]) if d.get("assembly") else None
        if "verify_margin" not in d:  # a run recorded before verification plans: its n was the k = 0 rule's
            d.pop("verify_samples", None)
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in known})


def _assembly_spec(cfg: Config) -> AssemblySpec | None:
    """The assembly of ``cfg`` (None: one disk, ideal output), after checking that every assembly key set
    in ``[optimize_bounds]`` / ``[optimize_weights]`` names a design variable of it."""
    a = cfg["assembly"] if "assembly" in cfg else None
    spec = AssemblySpec.from_section(a) if a is not None and a.is_assembly else None
    names = () if spec is None else spec.variable_names
    for section in ("optimize_bounds", "optimize_weights"):
        for key in cfg[section].set_keys():
            if key not in names:
                loc = f"{cfg.source}: " if cfg.source else ""
                why = ("more than one disk ([assembly] disks > 1)" if key == "crank_phase_error_rad"
                       else "the output-pin mechanism ([assembly] nw > 0)")
                raise ConfigError(f"{loc}[{section}] {key}: a design variable only with {why}")
    return spec


def _resolved(section, names: tuple[str, ...], registry_value) -> dict:
    """Value of each of ``names`` in ``section``; an optional key left unset takes ``registry_value(name)``."""
    out = {}
    for k in names:
        v = getattr(section, k)
        out[k] = registry_value(k) if v is None else v
    return out


def optimize_config(cfg: Config) -> OptimizeConfig:
    """Resolve the sections of a loaded config into the optimisation problem (checks the undercut)."""
    from engine.errors import ASSEMBLY_ERRORS

    spec = _assembly_spec(cfg)
    o, s, v = cfg["optimize"], cfg["sampling"], cfg["verify"]
    if spec is not None and o.driver == "margin":
        loc = f"{cfg.source}: " if cfg.source else ""
        raise ConfigError(f"{loc}[optimize] driver: 'margin' covers the single-disk reducer for now; "
                          "use a DIRECT driver (scipy-direct) for an [assembly]")
    zone_names = ERRORS.zone_names if spec is None else spec.registry.zone_names
    bound_names = tuple(f.name for f in fields(OptimizeBoundsSection)
                        if f.name in zone_names or f.name not in ASSEMBLY_ERRORS)
    c = OptimizeConfig(
        problem_class=o.problem_class, design=cfg["design"].engine(), modification=cfg["modification"].engine(),
        bounds_mm={k: tuple(b) for k, b in _resolved(cfg["optimize_bounds"], bound_names,
                                                     lambda k: ASSEMBLY_ERRORS[k].bounds_mm).items()},
        weights=_resolved(cfg["optimize_weights"], zone_names, lambda k: ASSEMBLY_ERRORS[k].weight),
        assembly=spec, ke_limit_arcsec=cfg["limits"].ke_arcsec,
        backlash_limit_arcsec=cfg["limits"].backlash_arcsec, max_failure_rate=o.max_failure_rate,
        samples=o.resolved_samples, seed=s.seed, evaluations=o.evaluations,
        input=InputRange(s.start_deg, s.stop_deg, s.step_deg), solver=s.solver, driver=o.driver,
        infeasible=o.infeasible, penalty_mm_per_failure=o.penalty_mm_per_failure,
        maxima=s.maxima, confidence=o.confidence, zone_step_mm=o.zone_step_mm, verify=o.verify,
        verify_samples=None if v.samples == "auto" else v.samples, verify_maxima=v.maxima,
        verify_step_deg=v.step_deg, repair_factor=o.repair_factor, max_repairs=o.max_repairs, threads=o.threads,
        verify_max_failure_rate=v.max_failure_rate, verify_margin=v.margin, verify_producer_risk=v.producer_risk,
        verify_consumer_risk=v.consumer_risk, verify_max_attempts=v.max_attempts,
    )
    bounds = {k: c.bounds_mm[k] for k in c.variable_names}
    if o.it_grade:
        bounds = it_grade_bounds(bounds, c.design, o.it_grade, cfg.source, c.assembly)
    c = OptimizeConfig(**{**c.__dict__, "bounds_mm": bounds})
    if c.verify:
        loc = f"{cfg.source}: " if cfg.source else ""
        try:
            c.verification_plan()
        except ValueError as exc:
            msg = str(exc)
            key, _, rest = msg.partition(": ")
            if key != "samples":
                key, rest = "margin", msg  # no plan within MAX_PLAN_SAMPLES: the margin (or a risk) is too tight
            raise ConfigError(f"{loc}[verify] {key}: {rest}") from None
    check_undercut(c, cfg.source)
    check_sizes(c, cfg.source)
    return c


#: most DIRECT evaluations, reducers per point and fresh reducers an optimisation may ask for (10^7
#: reducers demonstrate Pc = 3e-7 at 95 %; more is a typo that would run for years)
MAX_EVALUATIONS = 100_000
MAX_SAMPLES = 10_000_000
MAX_THREADS = 1024


def check_sizes(c: OptimizeConfig, source=None) -> None:
    """The size-like settings within bounds, the zone step below every zone's lower bound, before any work."""
    from engine.analysis import MAX_INPUT_ANGLES

    loc = f"{source}: " if source else ""
    for where, value, cap in (("[optimize] evaluations", c.evaluations, MAX_EVALUATIONS),
                              ("[optimize] samples", c.samples, MAX_SAMPLES),
                              ("[verify] samples", c.verify_samples if c.verify else 0, MAX_SAMPLES)):
        if value is not None and value > cap:  # None: the plan's n (bounded by MAX_PLAN_SAMPLES)
            raise ConfigError(f"{loc}{where}: {value:.3g} is more than {cap:,} (it would run for years); "
                              f"use at most {cap:,}")
    if not 1 <= c.threads <= MAX_THREADS:
        raise ConfigError(f"{loc}[optimize] threads: must be 1..{MAX_THREADS}, got {c.threads:.3g}")
    if not 0.5 < c.confidence < 1:
        raise ConfigError(f"{loc}[optimize] confidence: must be above 0.5 and below 1 (a one-sided bound at 50 % "
                          f"demonstrates nothing), got {c.confidence:g}")
    for where, (start, stop, step) in (("[sampling] step_deg", (c.input.start_deg, c.input.stop_deg, c.input.step_deg)),
                                       ("[verify] step_deg", (0.0, 360.0, c.verify_step_deg))):
        if where.startswith("[verify]") and not c.verify:
            continue
        if (stop - start) / step >= MAX_INPUT_ANGLES:
            raise ConfigError(f"{loc}{where}: {step:g}° gives more than {MAX_INPUT_ANGLES:,} input angles per "
                              f"reducer; use at least {(stop - start) / MAX_INPUT_ANGLES:.2g}°")
    lowest = {}
    for k in c.zone_names:
        lo = c.bounds_mm[k][0]
        if c.registry[k].unit != "mm":  # an eccentric phase zone rounds by its arc at e (the registry's lower
            continue                    # bound, 0.5 mrad, is 0.55 µm of arc): not a size the step must fit
        if lo > 0:
            lowest[k] = lo
    if lowest:
        name = min(lowest, key=lowest.get)
        if c.zone_step_mm > lowest[name] + 1e-12:
            raise ConfigError(f"{loc}[optimize] zone_step_mm: {c.zone_step_mm:g} mm is larger than the lower bound of "
                              f"{name} ({lowest[name]:g} mm, [optimize_bounds]): every zone would round down to a "
                              f"multiple below its box, to 0; use at most {lowest[name]:g}")


#: size-type zones (a radius) and their nominal diameter for ISO 286: zone ≤ IT(grade, 2R) / 2
def it_grade_bounds(bounds: dict, design: Design, grade: int, source=None, assembly=None) -> dict:
    """``bounds`` with the upper bound of each size-type zone capped at half the IT ``grade`` tolerance
    (the diameter tolerance 2·TZ within the grade). Sizes only (``pipelines.jobs.reliability.drawing``: the
    pin radius, an assembly's output-pin and hole radii); a position zone such as A_Rp is no IT size."""
    from ..reliability.drawing import size_nominals
    from ..reliability.rounding import it_tolerance_mm

    out = dict(bounds)
    for name, nominal in size_nominals(design, assembly).items():
        if name not in out:
            continue
        lo, hi = out[name]
        cap = it_tolerance_mm(grade, nominal) / 2
        if cap < lo:
            loc = f"{source}: " if source else ""
            raise ConfigError(f"{loc}[optimize] it_grade: IT{grade} gives {name} at most {cap:g} mm, below its "
                              f"lower bound {lo:g} mm ([optimize_bounds] {name})")
        out[name] = (lo, min(hi, cap))
    return out


def check_undercut(c: OptimizeConfig, source=None) -> None:
    """The nominal profile must not be undercut anywhere in the modification box (thesis §2.3)."""
    d = c.design
    if c.problem_class == 1:
        corners, where = [(c.modification.dRp, c.modification.dRrp)], "[modification]"
    else:
        (p0, p1), (q0, q1) = c.bounds_mm["dRp"], c.bounds_mm["dRrp_minus_dRp"]
        corners, where = [(p, p + q) for p in (p0, p1) for q in (q0, q1)], "[optimize_bounds] dRp, dRrp_minus_dRp"
    for dRp, dRrp in corners:
        rho = float(min_convex_curvature_radius(d.Rp + dRp, d.e, d.nc)[0])
        if rho < d.Rrp + dRrp:
            loc = f"{source}: " if source else ""
            raise ConfigError(f"{loc}{where}: (dRp, dRrp) = ({dRp}, {dRrp}) undercuts the profile "
                              f"(trochoid curvature radius {rho:.4f} mm < Rrp + dRrp)")


#: the ``[loaded]`` limits (docs/loaded.md) that the optimiser does not take as constraints yet
LOADED_LIMIT_KEYS = ("lost_motion_arcmin", "min_rigidity_Nm_per_arcmin", "allowable_hertz_MPa")


def check_no_loaded_limits(cfg: Config) -> None:
    """Refuse a ``[loaded]`` limit in an optimisation config (ConfigError naming the key): neither driver
    (DIRECT nor margin) nor the verification plan counts loaded failures yet, and a recommendation that
    silently ignored a limit the engineer set would be a wrong answer (issue 20)."""
    loaded = cfg["loaded"] if "loaded" in cfg else None
    if loaded is None:
        return
    for key in LOADED_LIMIT_KEYS:
        if getattr(loaded, key) is not None:
            loc = f"{cfg.source}: " if cfg.source else ""
            raise ConfigError(f"{loc}[loaded] {key}: the optimiser does not take loaded limits as constraints yet "
                              f"(driver {cfg['optimize'].driver}: only [limits] KE and backlash count); remove "
                              "the key, and judge the recommended zones under load with cyclo sample + cyclo "
                              "evaluate with [loaded] and cyclo query loaded_reliability")


def load_optimize_config(path: str | Path | None = None, assignments: list[str] = ()) -> tuple[Config, OptimizeConfig]:
    """Load a TOML file (``--set`` assignments on top) and resolve the optimisation problem (a ``[loaded]``
    limit refused: :func:`check_no_loaded_limits`)."""
    cfg = load_config(path, assignments=list(assignments))
    check_no_loaded_limits(cfg)
    return cfg, optimize_config(cfg)
