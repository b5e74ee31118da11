"""TOML configuration with the thesis's names; command-line values override the file.

The sections are declared in :mod:`pipelines.settings.sections` (one module, imported here, so a config
is valid or not whatever else was imported). An unknown section or key, or a value of the wrong
type, is a :class:`ConfigError` naming the file and ``[section] key``.
"""
from __future__ import annotations

import dataclasses
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, Mapping

from .sections import SECTIONS, SettingError


class ConfigError(ValueError):
    """A bad configuration value; the message names the file, section and key."""


class Config(Mapping):
    """All sections (a mapping name -> section dataclass); ``config.design`` etc. also work."""

    def __init__(self, sections: dict[str, Any], source: Path | None = None, given: frozenset = frozenset()):
        self._sections = dict(sections)
        self.source = source
        self.given = given  # sections the file, --set or an option gave (the others are defaults or ``base``)

    def zones_source(self) -> str:
        """Where the tolerance zones that judge parts come from: the file's ``[tolerances]``, or the defaults."""
        if "tolerances" in self.given:
            return f"{self.source} [tolerances]" if self.source else "[tolerances] set on the command line"
        return "defaults (thesis Table 4-3, class 1 set 1): no [tolerances] in the config"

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
        ``record_in_runs = False`` (e.g. ``[executor]``: where work runs, not what it computes) are left out;
        a section with ``recorded()`` gives its own record (optional keys left unset are left out; None: the
        section is left out)."""
        record = {name: s.recorded() if hasattr(s, "recorded") else dataclasses.asdict(s)
                  for name, s in self._sections.items() if getattr(s, "record_in_runs", True)}
        return {name: v for name, v in record.items() if v is not None}  # None: a section left out ([loaded])


def _where(source, section: str, key: str | None = None) -> str:
    loc = f"{source}: " if source else ""
    return f"{loc}[{section}]" + (f" {key}" if key else "")


#: largest integer a setting takes (a 64-bit integer: what a run's parameters and the lake hold)
MAX_INTEGER = 2 ** 63 - 1


def _shown(value) -> str:
    """``value`` for a message: a huge integer as 1e+300, not 300 digits; long text cut."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > MAX_INTEGER:
        digits = int(abs(value).bit_length() * 0.30103) + 1
        return f"{value:.3g}" if digits < 300 else f"an integer of about {digits} digits"
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _coerce(value, hint, where: str):
    """Check ``value`` against the annotation ``hint`` (TOML already typed it)."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin is typing.Union or origin is types.UnionType:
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
            raise ConfigError(f"{where}: expected an integer, got {_shown(value)}")
        if abs(value) > MAX_INTEGER:
            raise ConfigError(f"{where}: {_shown(value)} is out of range (at most {MAX_INTEGER:.3g} in size)")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {_shown(value)}")
        if isinstance(value, int) and abs(value) > MAX_INTEGER:
            raise ConfigError(f"{where}: expected a finite number of sensible size, got {_shown(value)}")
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
    except SettingError as exc:
        raise ConfigError(f"{_where(source, name, exc.key)}: {exc.message}") from None
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{_where(source, name)}: {exc}") from None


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
        from engine.userfiles import UserFileError, load_user_toml

        try:
            raw = load_user_toml(source, "config file")
        except UserFileError as exc:
            raise ConfigError(str(exc)) from None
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
    _check_design_space(sections, source)
    return Config(sections, source, frozenset(raw) | {section for section, _, _ in cli})


def _check_design_space(sections: dict, source) -> None:
    """[design] with [modification] must give a possible disk profile (engine.geometry.check_design_space)."""
    from engine.geometry import GeometryError, check_design_space

    try:
        check_design_space(sections["design"].engine(), sections["modification"].engine())
    except GeometryError as exc:
        section, key = exc.field.split(".", 1)
        raise ConfigError(f"{_where(source, section, key)}: {exc.message}") from None
    output = sections["assembly"].output()
    if output is not None:
        try:
            output.check(sections["design"].engine(), sections["modification"].engine())
        except GeometryError as exc:
            raise ConfigError(f"{_where(source, 'assembly', exc.field.split('.')[-1])}: {exc.message}") from None
