"""Sweep definitions: a base case and one or two axes, from a TOML file or a dict.

File layout (examples in ``data/examples/sweeps/``)::

    name = "pitch_error"                      # identifier: letters, digits, _ and -
    title = "Max cumulative pitch error"      # optional, shown in the report
    source = "thesis Table 3-9"               # optional
    solver = "exact"                          # optional: exact | tpdpm

    [base]                                    # optional; a case file's blocks (README, case files)
    design = { nc = 10, Rp = 30.0, Rrp = 3.0, e = 1.1 }      # default: thesis Table 2-1
    modification = { dRp = 0.01, dRrp = 0.03 }
    errors = { A_A = 0.002 }                  # fixed at every point; swept values replace them
    input = { start_deg = 0.0, stop_deg = 360.0, step_deg = 1.0 }

    [[axis]]                                  # one or two axes (two: the full grid)
    parameter = "Fp"                          # see pipelines/sensitivity/parameters.py
    start = -0.02
    stop = 0.02                               # inclusive
    step = 0.001
    # pins = [1, 2]                           # per-pin parameters: which pins (default all)

A *linked* axis moves several parameters together (thesis Table 3-7: the position-degree angles
of two adjacent pins turn in opposite senses)::

    [[axis]]
    name = "angle step"
    count = 19                                # points 0..18 (or give each set a stop)
    set = [ { parameter = "Re_theta_deg", pins = [1], start = 0.0, step = 10.0 },
            { parameter = "Re_theta_deg", pins = [2], start = 180.0, step = -10.0 } ]

Every error names the file and the key (``sweeps/x.toml: axis[1].step: ...``).
"""
from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from engine.casefile import Case, CaseFileError, parse_case

from .parameters import PARAMETERS, parameter

#: thesis Table 2-1: nc = 10 teeth, Rp = 30, Rrp = 3, e = 1.1 mm
THESIS_DESIGN = {"nc": 10, "Rp": 30.0, "Rrp": 3.0, "e": 1.1}
DEFAULT_INPUT = {"start_deg": 0.0, "stop_deg": 360.0, "step_deg": 1.0}
MAX_POINTS = 200_000
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]{0,63}$")
TOP_KEYS = {"name", "title", "source", "solver", "base", "axis"}
BASE_KEYS = {"design", "modification", "errors", "input"}
AXIS_KEYS = {"name", "parameter", "pins", "start", "stop", "step", "count", "set"}
SET_KEYS = {"parameter", "pins", "start", "stop", "step"}
ROUND_DECIMALS = 12


class SweepError(ValueError):
    """A bad sweep definition; the message names the file and the key."""

    def __init__(self, source: str, key: str, message: str):
        super().__init__(f"{source}: {key}: {message}")
        self.source, self.key, self.message = source, key, message


@dataclass(frozen=True)
class Target:
    """One parameter moved by an axis: value at step k is ``start + k·step`` (unit of the parameter)."""

    parameter: str
    pins: tuple[int, ...] | None  # 1-based pin numbers; None: all pins / not a per-pin parameter
    start: float
    step: float

    def values(self, count: int) -> np.ndarray:
        return np.round(self.start + self.step * np.arange(count), ROUND_DECIMALS)

    @property
    def label(self) -> str:
        if self.pins is None:
            return self.parameter
        pins = ",".join(map(str, self.pins))
        return f"{self.parameter}[pin {pins}]" if len(self.pins) == 1 else f"{self.parameter}[pins {pins}]"


@dataclass(frozen=True)
class Axis:
    """``count`` points; every target moves together (the first target is the axis's value)."""

    name: str
    count: int
    targets: tuple[Target, ...]


@dataclass(frozen=True)
class SweepSpec:
    """A named sweep: base case (design, modification, fixed errors, input grid) and 1–2 axes."""

    name: str
    title: str
    source: str
    solver: str
    base: Case
    axes: tuple[Axis, ...]
    raw: dict  # the definition as given (stored in the run's manifest)
    origin: str  # the file it came from, or <thesis sweep NAME>

    @property
    def n_points(self) -> int:
        return int(np.prod([a.count for a in self.axes]))


def _number(src: str, key: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SweepError(src, key, f"must be a number, got {value!r}")
    if not math.isfinite(value):
        raise SweepError(src, key, f"must be finite, got {value!r}")
    return float(value)


def _table(src: str, key: str, value, allowed: set[str]) -> dict:
    if not isinstance(value, dict):
        raise SweepError(src, key, f"must be a table, got {type(value).__name__}")
    unknown = sorted(set(value) - allowed)
    if unknown:
        raise SweepError(src, f"{key}.{unknown[0]}" if key else unknown[0],
                         f"unknown key (allowed: {', '.join(sorted(allowed))})")
    return value


def _count(src: str, key: str, start: float, stop: float, step: float) -> int:
    """Points of the inclusive grid start, start+step, …, ≤ stop (step may be negative)."""
    if step == 0:
        raise SweepError(src, f"{key}.step", "must not be 0")
    span = (stop - start) / step
    if span < -1e-9:
        raise SweepError(src, f"{key}.step",
                         f"goes away from stop ({start} → {stop} with step {step}): flip its sign")
    return int(math.floor(span + 1e-9)) + 1


def _target(src: str, key: str, raw: dict, np_: int, axis_count: int | None) -> tuple[Target, int | None]:
    if "parameter" not in raw:
        raise SweepError(src, f"{key}.parameter", "missing")
    name = raw["parameter"]
    if name not in PARAMETERS:
        raise SweepError(src, f"{key}.parameter", f"unknown parameter {name!r} (known: {', '.join(PARAMETERS)})")
    p = parameter(name)
    pins = raw.get("pins")
    if pins is not None:
        if not p.per_pin:
            raise SweepError(src, f"{key}.pins", f"{name} is one value per reducer, not per pin: remove pins")
        if not isinstance(pins, list) or not pins or any(isinstance(i, bool) or not isinstance(i, int) for i in pins):
            raise SweepError(src, f"{key}.pins", f"must be a list of pin numbers 1..{np_}, got {pins!r}")
        bad = [i for i in pins if not 1 <= i <= np_]
        if bad:
            raise SweepError(src, f"{key}.pins", f"pin {bad[0]} is not in 1..{np_} (np = nc + 1)")
        if len(set(pins)) != len(pins):
            raise SweepError(src, f"{key}.pins", f"lists a pin twice: {pins}")
        pins = tuple(sorted(pins))
    for k in ("start", "step"):
        if k not in raw:
            raise SweepError(src, f"{key}.{k}", "missing")
    start, step = _number(src, f"{key}.start", raw["start"]), _number(src, f"{key}.step", raw["step"])
    count = None
    if "stop" in raw:
        count = _count(src, key, start, _number(src, f"{key}.stop", raw["stop"]), step)
    elif axis_count is None:
        raise SweepError(src, f"{key}.stop", "missing (give stop, or count on the axis)")
    return Target(name, pins, start, step), count


def _axis(src: str, key: str, raw, np_: int) -> Axis:
    raw = _table(src, key, raw, AXIS_KEYS)
    count = raw.get("count")
    if count is not None and (isinstance(count, bool) or not isinstance(count, int) or count < 1):
        raise SweepError(src, f"{key}.count", f"must be an integer >= 1, got {count!r}")
    if "set" in raw:
        clash = sorted(set(raw) & SET_KEYS)
        if clash:
            raise SweepError(src, f"{key}.{clash[0]}", "give it inside each entry of set, not on the axis")
        sets = raw["set"]
        if not isinstance(sets, list) or not sets:
            raise SweepError(src, f"{key}.set", "must be a non-empty list of {parameter, start, step, ...} tables")
        entries = [(f"{key}.set[{i + 1}]", _table(src, f"{key}.set[{i + 1}]", s, SET_KEYS)) for i, s in enumerate(sets)]
    else:
        entries = [(key, {k: v for k, v in raw.items() if k in SET_KEYS})]
    targets, counts = [], []
    for k, entry in entries:
        t, c = _target(src, k, entry, np_, count)
        targets.append(t)
        if c is not None:
            counts.append((k, c))
    for k, c in counts:
        if count is None:
            count = c
        elif c != count:
            raise SweepError(src, f"{k}.stop", f"gives {c} points but the axis has {count}")
    name = raw.get("name", targets[0].label)
    if not isinstance(name, str) or not name:
        raise SweepError(src, f"{key}.name", f"must be a non-empty string, got {name!r}")
    return Axis(name, int(count), tuple(targets))


def _check_targets(src: str, axes: tuple[Axis, ...], np_: int) -> None:
    """No pin/parameter set twice; Re never negative; grid not absurdly large."""
    seen: dict[tuple[str, int], str] = {}
    for a, axis in enumerate(axes, 1):
        for i, t in enumerate(axis.targets, 1):
            key = f"axis[{a}]" + (f".set[{i}]" if len(axis.targets) > 1 else "")
            p = PARAMETERS[t.parameter]
            for pin in (t.pins or tuple(range(1, np_ + 1))) if p.per_pin else (0,):
                slot = (p.target, pin)
                if slot in seen:
                    what = f"{p.target} of pin {pin}" if pin else p.target
                    raise SweepError(src, key, f"sets {what}, already set by {seen[slot]}")
                seen[slot] = key
            if p.target == "Re" and t.values(axis.count).min() < 0:
                raise SweepError(src, f"{key}.start", "the position-degree radius Re must stay >= 0 along the axis")
    total = int(np.prod([a.count for a in axes]))
    if total > MAX_POINTS:
        raise SweepError(src, "axis", f"{total} points is more than {MAX_POINTS}; use a coarser step")


def parse_sweep(raw: dict, source: str = "<sweep>") -> SweepSpec:
    """Validate a decoded sweep definition (TOML or dict) and build its base case."""
    src = str(source)
    raw = _table(src, "", raw, TOP_KEYS)
    name = raw.get("name")
    if name is None:
        raise SweepError(src, "name", "missing: a sweep needs a name = \"...\" (letters, digits, _ or -, up to 64)")
    if not isinstance(name, str) or not _NAME.match(name):
        raise SweepError(src, "name", f"must be an identifier (letters, digits, _ or -, up to 64), got {name!r}")
    title = raw.get("title", name)
    source_text = raw.get("source", "user-defined")
    for k, v in (("title", title), ("source", source_text)):
        if not isinstance(v, str):
            raise SweepError(src, k, f"must be a string, got {v!r}")
    solver = raw.get("solver", "exact")
    if solver not in ("exact", "tpdpm"):
        raise SweepError(src, "solver", f"must be exact or tpdpm, got {solver!r}")
    base_raw = _table(src, "base", raw.get("base", {}), BASE_KEYS)
    case_raw = {
        "name": name,
        "design": base_raw.get("design", THESIS_DESIGN),
        "modification": base_raw.get("modification", {}),
        "errors": base_raw.get("errors", {}),
        "input": {**DEFAULT_INPUT, **(base_raw.get("input") or {})},
    }
    try:
        base = parse_case(case_raw, src)
    except CaseFileError as exc:
        raise SweepError(src, f"base.{exc.field}", exc.message) from None
    axes_raw = raw.get("axis")
    if not isinstance(axes_raw, list) or not 1 <= len(axes_raw) <= 2:
        raise SweepError(src, "axis", "give one or two [[axis]] tables")
    axes = tuple(_axis(src, f"axis[{i + 1}]", a, base.design.np) for i, a in enumerate(axes_raw))
    _check_targets(src, axes, base.design.np)
    return SweepSpec(name, title, source_text, solver, base, axes, raw, src)


def load_sweep_file(path: str | Path) -> SweepSpec:
    """Read and validate a sweep TOML file (errors name the file and the key)."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SweepError(str(path), "(file)", "not found") from None
    except IsADirectoryError:
        raise SweepError(str(path), "(file)", "is a directory; give a .toml file") from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(str(path), "(syntax)", f"invalid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise SweepError(str(path), "(file)", "is not UTF-8 text") from None
    return parse_sweep(raw, str(path))
