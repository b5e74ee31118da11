"""Config sections of the tolerance optimisation (thesis §4.4.4, DESIGN.md §6).

Registered with ``pipelines.config`` (one TOML file for every command), next to its shared
sections: ``[design]``, ``[modification]`` (class 1: the fixed dRp, dRrp), ``[limits]`` (150″ KE,
500″ backlash) and ``[sampling]`` (Ns = ``samples`` 1000, ``seed``, 0–360° by ``step_deg`` 10°,
``solver``). Ours, every key with the thesis default::

    [optimize]          problem_class, evaluations, max_failure_rate (Pc), driver, infeasible,
                        penalty_mm_per_failure, estimate_after_failures, threads
    [optimize_bounds]   A_Rrp, A_Rp, Re, D_A, Fp, A_A = [lower, upper] mm (Table 4-I);
                        class 2 also dRp and dRrp_minus_dRp
    [optimize_weights]  A_Rrp 10, A_Rp 1, Re 1, D_A 2, Fp 2, A_A 3 (§4.4.4)
    [verify]            samples 2000, step_deg 1, seed (default: derived, another stream), solver

Class 2 (Eq. 4.5–4.6) makes the modification a design variable. Instead of the constraint
0.002 ≤ dRrp − dRp ≤ 0.03 the problem is parametrised by ``dRp`` and ``dRrp_minus_dRp`` whose box
*is* that constraint, so DIRECT (a box method) never samples an infeasible modification. Chosen
box: dRp ∈ [0, 0.045] mm (contains every thesis set of Table 4-1 and the class-2 optimum 0.0154)
and dRrp − dRp ∈ [0.002, 0.03] mm, so dRrp ∈ [0.002, 0.075] mm.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field, fields, make_dataclass
from pathlib import Path

from engine.errors import ERRORS, Registry
from engine.geometry import Design, Modification, min_convex_curvature_radius

from ..config import Config, ConfigError, load_config, register_section

DRIVERS = ("scipy-direct", "scipy-direct-l", "nlopt-orig-direct")
INFEASIBLE_MODES = ("penalty", "hidden")
MODIFICATION_VARIABLES = ("dRp", "dRrp_minus_dRp")


def _help(text: str, **kw):
    return field(metadata={"help": text}, **kw)


@register_section("optimize")
@dataclass(frozen=True)
class OptimizeSection:
    """Reliability-based tolerance optimisation (Eq. 4.3–4.6) and its DIRECT driver."""

    problem_class: int = _help("1: fixed [modification]; 2: dRp and dRrp − dRp optimised too", default=1)
    evaluations: int = _help("DIRECT budget, Monte Carlo passes (thesis: 500 class 1, 1000 class 2)", default=500)
    max_failure_rate: float = _help("Pc: allowed N_f/Ns for KE and for backlash (Eq. 4.1–4.2)", default=0.0001)
    driver: str = _help("scipy-direct | scipy-direct-l | nlopt-orig-direct", default="scipy-direct")
    infeasible: str = _help("penalty (exact L1, graded) | hidden (no value where infeasible)", default="penalty")
    penalty_mm_per_failure: float = _help("L1 penalty weight μ, mm per failing sample beyond Pc·Ns", default=1.0)
    estimate_after_failures: int = _help("penalty: stop a pass once a constraint has this many failures and "
                                         "estimate the rest, N·Ns/n (0: always count all Ns)", default=0)
    threads: int = _help("engine threads", default=2)

    def __post_init__(self):
        if self.problem_class not in (1, 2):
            raise ValueError(f"problem_class: must be 1 (fixed modification) or 2 (modification optimised), "
                             f"got {self.problem_class}")
        if self.evaluations < 1:
            raise ValueError(f"evaluations: must be >= 1, got {self.evaluations}")
        if not 0 <= self.max_failure_rate < 1:
            raise ValueError(f"max_failure_rate: must be in [0, 1), got {self.max_failure_rate}")
        if self.driver not in DRIVERS:
            raise ValueError(f"driver: must be one of {', '.join(DRIVERS)}, got {self.driver!r}")
        if self.infeasible not in INFEASIBLE_MODES:
            raise ValueError(f"infeasible: must be one of {', '.join(INFEASIBLE_MODES)}, got {self.infeasible!r}")
        if self.penalty_mm_per_failure <= 0:
            raise ValueError(f"penalty_mm_per_failure: must be > 0, got {self.penalty_mm_per_failure}")
        if self.estimate_after_failures < 0:
            raise ValueError(f"estimate_after_failures: must be >= 0, got {self.estimate_after_failures}")
        if self.threads < 1:
            raise ValueError(f"threads: must be >= 1, got {self.threads}")


def _bound(text: str, lo: float, hi: float):
    return _help(f"{text}, [lower, upper] mm", default_factory=lambda: [lo, hi])


class _BoundsBase:
    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if len(v) != 2:
                raise ValueError(f"{f.name}: must be [lower, upper] in mm, got {list(v)}")
            lo, hi = v
            if lo > hi:
                raise ValueError(f"{f.name}: lower bound {lo} > upper bound {hi}")
            if lo < 0 and f.name != "dRp":
                raise ValueError(f"{f.name}: must be >= 0 mm, got lower bound {lo}")


class _WeightsBase:
    def __post_init__(self):
        for f in fields(self):
            if getattr(self, f.name) < 0:
                raise ValueError(f"{f.name}: a cost weight must be >= 0, got {getattr(self, f.name)}")
        if all(getattr(self, f.name) == 0 for f in fields(self)):
            raise ValueError("every cost weight is 0: the objective would be constant; give at least one weight > 0")


def _section(name: str, base: type, doc: str, entries: list) -> type:
    cls = make_dataclass(name, entries, bases=(base,), frozen=True, namespace={"__doc__": doc})
    cls.__module__ = __name__
    return cls


def bounds_section(registry: Registry = ERRORS) -> type:
    """``[optimize_bounds]``: the box of every zone of ``registry`` (Table 4-I), then the class-2 modification."""
    return _section("OptimizeBoundsSection", _BoundsBase,
                    "Box of the design variables, mm (Table 4-I; class-2 modification box chosen in module docs).", [
                        *((k, list[float], _bound(f"{registry[k].label} zone", *registry[k].bounds_mm))
                          for k in registry.zone_names),
                        ("dRp", list[float], _bound("class 2: pin-circle radius modification", 0.0, 0.045)),
                        ("dRrp_minus_dRp", list[float], _bound("class 2: dRrp − dRp (Eq. 4.6)", 0.002, 0.03)),
                    ])


def weights_section(registry: Registry = ERRORS) -> type:
    """``[optimize_weights]``: the cost weight of every zone of ``registry`` (§4.4.4)."""
    return _section("OptimizeWeightsSection", _WeightsBase,
                    "Cost weights w_i of the objective f = Σ w_i·TZ_i (thesis §4.4.2, 1 ≤ w ≤ 10).",
                    [(k, float, _help(registry[k].label, default=registry[k].weight))
                     for k in registry.zone_names])


def design_variable_names(problem_class: int, registry: Registry = ERRORS) -> tuple[str, ...]:
    """The optimisation vector: the zones of ``registry`` in its order, then (class 2) the modification."""
    return registry.zone_names + (MODIFICATION_VARIABLES if problem_class == 2 else ())


OptimizeBoundsSection = register_section("optimize_bounds")(bounds_section())
OptimizeWeightsSection = register_section("optimize_weights")(weights_section())


@register_section("verify")
@dataclass(frozen=True)
class VerifySection:
    """Re-sampling of an optimum with fresh draws (thesis §4.5.2, Tables 4-10–4-13)."""

    samples: int = _help("verification samples", default=2000)
    step_deg: float = _help("input step, deg", default=1.0)
    seed: int | None = _help("seed of the fresh draws (default: derived from the optimisation seed)", default=None)
    threads: int = _help("engine threads", default=2)

    def __post_init__(self):
        if self.samples < 1:
            raise ValueError(f"samples: must be >= 1, got {self.samples}")
        if self.step_deg <= 0:
            raise ValueError(f"step_deg: must be > 0, got {self.step_deg}")
        if self.seed is not None and self.seed < 0:
            raise ValueError(f"seed: must be >= 0, got {self.seed}")
        if self.threads < 1:
            raise ValueError(f"threads: must be >= 1, got {self.threads}")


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
    bounds_mm: dict = field(default_factory=lambda: {k: tuple(v) for k, v in asdict(OptimizeBoundsSection()).items()})
    weights: dict = field(default_factory=lambda: asdict(OptimizeWeightsSection()))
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
    estimate_after_failures: int = 0
    threads: int = 2

    @property
    def variable_names(self) -> tuple[str, ...]:
        return design_variable_names(self.problem_class)

    def as_dict(self) -> dict:
        """Plain JSON-able parameters (recorded in the run manifest)."""
        d = asdict(self)
        d["bounds_mm"] = {k: list(self.bounds_mm[k]) for k in self.variable_names}
        if self.problem_class == 2:
            d.pop("modification")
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
        return cls(**d)


def optimize_config(cfg: Config) -> OptimizeConfig:
    """Resolve the sections of a loaded config into the optimisation problem (checks the undercut)."""
    o, s = cfg["optimize"], cfg["sampling"]
    c = OptimizeConfig(
        problem_class=o.problem_class, design=cfg["design"].engine(), modification=cfg["modification"].engine(),
        bounds_mm={f.name: tuple(getattr(cfg["optimize_bounds"], f.name)) for f in fields(OptimizeBoundsSection)},
        weights=asdict(cfg["optimize_weights"]), ke_limit_arcsec=cfg["limits"].ke_arcsec,
        backlash_limit_arcsec=cfg["limits"].backlash_arcsec, max_failure_rate=o.max_failure_rate,
        samples=s.samples, seed=s.seed, evaluations=o.evaluations,
        input=InputRange(s.start_deg, s.stop_deg, s.step_deg), solver=s.solver, driver=o.driver,
        infeasible=o.infeasible, penalty_mm_per_failure=o.penalty_mm_per_failure,
        estimate_after_failures=o.estimate_after_failures, threads=o.threads,
    )
    c = OptimizeConfig(**{**c.__dict__, "bounds_mm": {k: c.bounds_mm[k] for k in c.variable_names}})
    check_undercut(c, cfg.source)
    return c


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


def load_optimize_config(path: str | Path | None = None, assignments: list[str] = ()) -> tuple[Config, OptimizeConfig]:
    """Load a TOML file (``--set`` assignments on top) and resolve the optimisation problem."""
    cfg = load_config(path, assignments=list(assignments))
    return cfg, optimize_config(cfg)
