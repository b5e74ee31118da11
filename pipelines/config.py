"""TOML configuration with the thesis's names; command-line values override the file.

Sections (defaults: the thesis example, Table 2-1, and class-1 set 1 of §4.5, Table 4-3)::

    [design]        nc, Rp, Rrp, e                       (mm)
    [modification]  dRp, dRrp                            (mm)
    [tolerances]    A_Rrp, A_Rp, Re, D_A, Fp, A_A        (zone widths, mm; σ = TZ/6; engine.errors)
    [limits]        ke_arcsec, backlash_arcsec
    [sampling]      samples, seed, start_deg, stop_deg, step_deg, solver

An unknown section or key, or a value of the wrong type, is a :class:`ConfigError` naming the
file and ``[section] key``. Another module adds its own section with :func:`register_section`::

    @register_section("optimisation")
    @dataclass(frozen=True)
    class OptimisationSection:
        evaluations: int = 500
        Pc: float = 0.0001
"""
from __future__ import annotations

import dataclasses
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Optional

from engine.errors import ERRORS, Registry
from engine.geometry import Design, Modification

SECTIONS: dict[str, type] = {}


class ConfigError(ValueError):
    """A bad configuration value; the message names the file, section and key."""


def register_section(name: str):
    """Class decorator: make the frozen dataclass the ``[name]`` section of every config."""

    def decorate(cls):
        if not dataclasses.is_dataclass(cls):
            raise TypeError(f"config section [{name}] must be a dataclass")
        for f in dataclasses.fields(cls):
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise TypeError(f"config section [{name}] key {f.name} needs a default")
        SECTIONS[name] = cls
        return cls

    return decorate


def _engine_check(section) -> None:
    """Run the engine's own validation; its field ``design.nc`` becomes key ``nc``."""
    from engine.geometry import GeometryError

    try:
        section.engine()
    except GeometryError as exc:
        raise ValueError(f"{exc.field.split('.')[-1]}: {exc.message}") from None


def _help(text: str, **kw):
    return field(metadata={"help": text}, **kw)


@register_section("design")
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
            raise ValueError(f"np: must equal nc + 1 = {self.nc + 1}, got {self.np}")
        _engine_check(self)

    def engine(self) -> Design:
        return Design(self.nc, self.Rp, self.Rrp, self.e)


@register_section("modification")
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
                raise ValueError(f"{f.name}: a tolerance zone must be >= 0 mm")

    def engine(self):
        from .sampling import tolerances_class

        return tolerances_class(self.registry)(**dataclasses.asdict(self))


def tolerances_section(registry: Registry = ERRORS) -> type:
    """The ``[tolerances]`` section of ``registry``: one zone width (mm) per error with a zone."""
    cls = dataclasses.make_dataclass(
        "TolerancesSection",
        [(k, float, _help(f"{registry[k].label} zone, mm", default=registry[k].default_zone_mm))
         for k in registry.zone_names],
        bases=(_TolerancesBase,), frozen=True,
        namespace={"registry": registry,
                   "__doc__": "Tolerance zone widths, mm (σ = TZ/6; thesis Table 4-3, class-1 set 1, Ns = 1000)."},
    )
    cls.__module__ = __name__
    return cls


TolerancesSection = register_section("tolerances")(tolerances_section())


@register_section("limits")
@dataclass(frozen=True)
class LimitsSection:
    """Failure limits (thesis §4.4.4)."""

    ke_arcsec: float = _help("max kinematic error limit, arcsec", default=150.0)
    backlash_arcsec: float = _help("max backlash limit, arcsec", default=500.0)

    def __post_init__(self):
        for f in dataclasses.fields(self):
            if getattr(self, f.name) <= 0:
                raise ValueError(f"{f.name}: a limit must be > 0 arcsec")


@register_section("sampling")
@dataclass(frozen=True)
class SamplingSection:
    """Monte Carlo sample count, seed, input grid and solver (thesis §4.4: 10° steps in optimisation)."""

    samples: int = _help("Monte Carlo samples (reducers)", default=1000)
    seed: int = _help("random seed (common random numbers: same seed, same standard draws)", default=0)
    start_deg: float = _help("first input crank angle, deg", default=0.0)
    stop_deg: float = _help("last input crank angle, deg (inclusive)", default=360.0)
    step_deg: float = _help("input step, deg", default=10.0)
    solver: str = _help("exact or tpdpm", default="exact")

    def __post_init__(self):
        if self.samples < 1:
            raise ValueError("samples: must be >= 1")
        if self.seed < 0:
            raise ValueError("seed: must be >= 0")
        if self.solver not in ("exact", "tpdpm"):
            raise ValueError(f"solver: must be exact or tpdpm, got {self.solver!r}")
        if self.step_deg <= 0:
            raise ValueError("step_deg: must be > 0")
        if self.stop_deg < self.start_deg:
            raise ValueError("stop_deg: must be >= start_deg")


class Config(Mapping):
    """All sections (a mapping name -> section dataclass); ``config.design`` etc. also work."""

    def __init__(self, sections: dict[str, Any], source: Path | None = None):
        self._sections = dict(sections)
        self.source = source

    def __getitem__(self, name: str):
        return self._sections[name]

    def __iter__(self):
        return iter(self._sections)

    def __len__(self):
        return len(self._sections)

    def __getattr__(self, name: str):
        try:
            return self.__dict__["_sections"][name]
        except KeyError:
            raise AttributeError(name) from None

    def as_dict(self) -> dict:
        """Plain nested dict (what goes into a run's manifest); sections whose class sets
        ``record_in_runs = False`` (e.g. ``[executor]``: where work runs, not what it computes) are left out."""
        return {name: dataclasses.asdict(s) for name, s in self._sections.items()
                if getattr(s, "record_in_runs", True)}


def _where(source, section: str, key: str | None = None) -> str:
    loc = f"{source}: " if source else ""
    return f"{loc}[{section}]" + (f" {key}" if key else "")


def _coerce(value, hint, where: str):
    """Check ``value`` against the annotation ``hint`` (TOML already typed it)."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin is typing.Union or origin is getattr(__import__("types"), "UnionType", None):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(value, inner[0], where)
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):  # a tuple: a value already coerced once (overrides)
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        item = args[0] if args else Any
        items = [_coerce(v, item, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if hint is Any:
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        if value != value or value in (float("inf"), float("-inf")):
            raise ConfigError(f"{where}: expected a finite number, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    raise ConfigError(f"{where}: unsupported setting type {hint!r}")


def _build(name: str, values: Mapping, source) -> Any:
    cls = SECTIONS[name]
    hints = typing.get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}
    for key in values:
        if key not in known:
            raise ConfigError(f"{_where(source, name, key)}: unknown key; known keys: {', '.join(sorted(known))}")
    typed = {key: _coerce(v, hints[key], _where(source, name, key)) for key, v in values.items()}
    try:
        return cls(**typed)
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        head, _, rest = msg.partition(":")
        key = head if rest and head in known else None
        detail = rest.strip() if rest and (key or head == name) else msg
        raise ConfigError(f"{_where(source, name, key)}: {detail}") from None


def parse_assignment(text: str) -> tuple[str, str, Any]:
    """``section.key=value`` (value in TOML syntax; bare words are strings) -> (section, key, value)."""
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise ConfigError(f"--set {text!r}: expected section.key=value, e.g. tolerances.A_Rrp=0.003")
    lhs, rhs = text.split("=", 1)
    section, key = (s.strip() for s in lhs.split(".", 1))
    rhs = rhs.strip()
    try:
        value = tomllib.loads(f"v = {rhs}")["v"]
    except tomllib.TOMLDecodeError:
        value = rhs
    return section, key, value


def load_config(path: str | Path | None = None, overrides: Mapping[str, Any] | None = None,
                assignments: list[str] = (), base: Mapping[str, Mapping[str, Any]] | None = None) -> Config:
    """Defaults < ``base`` (e.g. a run's recorded config) < TOML file ``path`` < ``assignments``
    (``--set s.k=v``) < ``overrides`` (``{"s.k": v}``, option values; ``None`` = not given).
    """
    raw: dict[str, dict] = {}
    source = None
    if path is not None:
        source = Path(path)
        try:
            raw = tomllib.loads(source.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"{source}: config file not found") from None
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{source}: not valid TOML: {exc}") from None
        except UnicodeDecodeError as exc:
            raise ConfigError(f"{source}: not UTF-8 text: {exc}") from None
        except OSError as exc:
            what = "is a directory, not a TOML file" if source.is_dir() else f"cannot be read ({exc.strerror})"
            raise ConfigError(f"{source}: config file {what}") from None
    for name, values in raw.items():
        if name not in SECTIONS:
            raise ConfigError(f"{_where(source, name)}: unknown section; known sections: {', '.join(SECTIONS)}")
        if not isinstance(values, dict):
            raise ConfigError(f"{_where(source, name)}: expected a table [{name}], got a value")
    base = base or {}
    merged = {name: {**{k: v for k, v in base.get(name, {}).items() if k in typing.get_type_hints(SECTIONS[name])},
                     **raw.get(name, {})} for name in SECTIONS}
    cli = []
    for text in assignments:
        cli.append(parse_assignment(text))
    for dotted, value in (overrides or {}).items():
        if value is not None:
            section, key = dotted.split(".", 1)
            cli.append((section, key, value))
    for section, key, value in cli:
        where = _where("command line", section, key)
        if section not in SECTIONS:
            raise ConfigError(f"{where}: unknown section; known sections: {', '.join(SECTIONS)}")
        hints = typing.get_type_hints(SECTIONS[section])
        if key not in hints:
            raise ConfigError(f"{where}: unknown key; known keys: {', '.join(sorted(hints))}")
        merged[section][key] = _coerce(value, hints[key], where)
    sections = {name: _build(name, merged[name], source) for name in SECTIONS}
    return Config(sections, source)
