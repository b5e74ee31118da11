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
    parameter = "Fp"                          # see pipelines/jobs/sensitivity/parameters.py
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

An *assembly* sweep (docs/assemblies.md) takes its base from a case file with ``design.disks``,
``errors.disk`` or ``output`` (``[base] case = "../cases/two_disk_output_pins.json"``, relative to the
sweep file; the inline blocks ``design``, ``modification``, ``errors``, ``output``, ``input`` replace
the case's keys) and may sweep the assembly errors: per disk (``disks = [2]``, default all disks),
per output pin or hole (``pins`` numbers the output pins / holes 1..nw)::

    [[axis]]
    parameter = "A_Th"                        # hole tangential position error, mm
    disks = [1]                               # the holes of disk 1 ...
    start = -0.002                            # ... all of them (no pins key)
    stop = 0.002
    step = 0.0005

``add = true`` on an axis (or a set entry) adds its values to the base case's instead of setting
them: each pin, disk or hole keeps its own base value plus the axis's value (0 at the base), so the
slopes are those of the base reducer itself; the target's name then starts with Δ.

``compare_one_disk = true`` also sweeps the same values on disk 1 alone (same pin ring and output
pins, :mod:`.assembly`). A file may hold several sweeps that share ``solver``, ``source``, ``base``
and ``compare_one_disk``: one ``[[sweep]]`` table each, with its own ``name``, ``title`` and
``[[sweep.axis]]`` (``data/examples/sweeps/two_disk_new_errors.toml``).

Every error names the file and the key (``sweeps/x.toml: axis[1].step: ...``).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from engine.analysis import SOLVERS
from engine.casefile import Case, CaseFileError, parse_case

from .assembly import TWIN_SUFFIX, AssemblyBase, assembly_base
from .parameters import PARAMETERS, parameter

#: thesis Table 2-1: nc = 10 teeth, Rp = 30, Rrp = 3, e = 1.1 mm
THESIS_DESIGN = {"nc": 10, "Rp": 30.0, "Rrp": 3.0, "e": 1.1}
DEFAULT_INPUT = {"start_deg": 0.0, "stop_deg": 360.0, "step_deg": 1.0}
MAX_POINTS = 200_000
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]{0,63}$")
TOP_KEYS = {"name", "title", "source", "solver", "base", "axis", "compare_one_disk", "sweep"}
SHARED_KEYS = {"source", "solver", "base", "compare_one_disk"}  # of a file's [[sweep]] tables
SWEEP_KEYS = {"name", "title", "source", "solver", "axis", "compare_one_disk"}
BASE_KEYS = {"case", "design", "modification", "errors", "output", "input"}
AXIS_KEYS = {"name", "parameter", "pins", "disks", "add", "start", "stop", "step", "count", "set"}
SET_KEYS = {"parameter", "pins", "disks", "add", "start", "stop", "step"}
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
    pins: tuple[int, ...] | None  # 1-based pin (output pin, hole) numbers; None: all / not per pin
    start: float
    step: float
    disks: tuple[int, ...] | None = None  # 1-based disks of an assembly; None: all disks / not per disk
    assembly_disks: int = 0  # disks of the assembly base case (0: a single-disk base), for the label
    add: bool = False  # values are added to the base case's (each slot its own), not set

    def values(self, count: int) -> np.ndarray:
        return np.round(self.start + self.step * np.arange(count), ROUND_DECIMALS)

    @property
    def label(self) -> str:
        return ("Δ" if self.add else "") + self._label

    @property
    def _label(self) -> str:
        p = PARAMETERS[self.parameter]
        if not self.assembly_disks or p.scope in ("pin", "reducer"):
            if self.pins is None:
                return self.parameter
            pins = ",".join(map(str, self.pins))
            return f"{self.parameter}[pin {pins}]" if len(self.pins) == 1 else f"{self.parameter}[pins {pins}]"
        parts = []
        if p.per_disk and self.assembly_disks > 1:
            parts.append("all disks" if self.disks is None else _numbered("disk", self.disks))
        if p.of_output:
            what = "output pin" if p.scope == "output_pin" else "hole"
            parts.append(f"all {what}s" if self.pins is None else _numbered(what, self.pins))
        return f"{self.parameter}[{', '.join(parts)}]" if parts else self.parameter


def _numbered(what: str, numbers: tuple[int, ...]) -> str:
    return f"{what} {numbers[0]}" if len(numbers) == 1 else f"{what}s {','.join(map(str, numbers))}"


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
    assembly: AssemblyBase | None = None  # the base case's assembly (None: one disk, ideal output)
    compare_one_disk: bool = False  # also sweep disk 1 alone (:func:`one_disk_twin`)
    one_disk_of: str | None = None  # a twin: the assembly sweep it mirrors
    base_case: dict | None = None  # the base case dict when it came from a case file (for the manifest)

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


@dataclass(frozen=True)
class _Shape:
    """What a base case offers to the axes: pins of the ring, disks (0: one disk), output pins (0: none)."""

    np_: int
    disks: int = 0
    nw: int = 0


def _numbers_list(src: str, key: str, value, what: str, top: int) -> tuple[int, ...]:
    if not isinstance(value, list) or not value or any(isinstance(i, bool) or not isinstance(i, int) for i in value):
        raise SweepError(src, key, f"must be a list of {what} numbers 1..{top}, got {value!r}")
    bad = [i for i in value if not 1 <= i <= top]
    if bad:
        raise SweepError(src, key, f"{what} {bad[0]} is not in 1..{top}")
    if len(set(value)) != len(value):
        raise SweepError(src, key, f"lists a {what} twice: {value}")
    return tuple(sorted(value))


def _target(src: str, key: str, raw: dict, shape: _Shape, axis_count: int | None) -> tuple[Target, int | None]:
    if "parameter" not in raw:
        raise SweepError(src, f"{key}.parameter", "missing")
    name = raw["parameter"]
    if name not in PARAMETERS:
        raise SweepError(src, f"{key}.parameter", f"unknown parameter {name!r} (known: {', '.join(PARAMETERS)})")
    p = parameter(name)
    if p.assembly_only and not shape.disks:
        raise SweepError(src, f"{key}.parameter", f"{name} is an assembly error: the base case needs design.disks, "
                         "errors.disk or an output section (docs/assemblies.md)")
    if p.of_output and not shape.nw:
        raise SweepError(src, f"{key}.parameter", f"{name} belongs to the output-pin mechanism: the base case "
                         "has no output section")
    pins = raw.get("pins")
    if pins is not None:
        if p.per_pin:
            pins = _numbers_list(src, f"{key}.pins", pins, "pin", shape.np_)
        elif p.of_output:
            pins = _numbers_list(src, f"{key}.pins", pins, "output pin" if p.scope == "output_pin" else "hole",
                                 shape.nw)
            pins = None if len(pins) == shape.nw else pins
        else:
            raise SweepError(src, f"{key}.pins", f"{name} is one value per reducer, not per pin: remove pins")
    disks = raw.get("disks")
    if disks is not None:
        if not (p.per_disk and shape.disks):
            where = "one value per reducer" if not shape.disks else "not set per disk"
            raise SweepError(src, f"{key}.disks", f"{name} is {where}: remove disks")
        disks = _numbers_list(src, f"{key}.disks", disks, "disk", shape.disks)
        disks = None if len(disks) == shape.disks else disks
    add = raw.get("add", False)
    if not isinstance(add, bool):
        raise SweepError(src, f"{key}.add", f"must be true or false, got {add!r}")
    for k in ("start", "step"):
        if k not in raw:
            raise SweepError(src, f"{key}.{k}", "missing")
    start, step = _number(src, f"{key}.start", raw["start"]), _number(src, f"{key}.step", raw["step"])
    count = None
    if "stop" in raw:
        count = _count(src, key, start, _number(src, f"{key}.stop", raw["stop"]), step)
    elif axis_count is None:
        raise SweepError(src, f"{key}.stop", "missing (give stop, or count on the axis)")
    return Target(name, pins, start, step, disks, shape.disks, add), count


def _axis(src: str, key: str, raw, shape: _Shape) -> Axis:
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
        t, c = _target(src, k, entry, shape, count)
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


def slots(t: Target, shape: _Shape) -> list[tuple]:
    """(error, disk, pin) slots a target sets (disk 0 / pin 0: not per disk / not per pin)."""
    p = PARAMETERS[t.parameter]
    disks = (t.disks or tuple(range(1, shape.disks + 1))) if p.per_disk and shape.disks else (0,)
    if p.per_pin:
        pins = t.pins or tuple(range(1, shape.np_ + 1))
    elif p.of_output:
        pins = t.pins or tuple(range(1, shape.nw + 1))
    else:
        pins = (0,)
    return [(p.target, d, i) for d in disks for i in pins]


def _check_targets(src: str, axes: tuple[Axis, ...], shape: _Shape) -> None:
    """No pin/parameter set twice; Re never negative; grid not absurdly large."""
    seen: dict[tuple, str] = {}
    for a, axis in enumerate(axes, 1):
        for i, t in enumerate(axis.targets, 1):
            key = f"axis[{a}]" + (f".set[{i}]" if len(axis.targets) > 1 else "")
            p = PARAMETERS[t.parameter]
            for slot in slots(t, shape):
                if slot in seen:
                    what = p.target + (f" of disk {slot[1]}" if slot[1] else "") + (
                        f" of {'pin' if p.per_pin else 'output pin' if p.scope == 'output_pin' else 'hole'} {slot[2]}"
                        if slot[2] else "")
                    raise SweepError(src, key, f"sets {what}, already set by {seen[slot]}")
                seen[slot] = key
            if p.target == "Re" and not t.add and t.values(axis.count).min() < 0:
                raise SweepError(src, f"{key}.start", "the position-degree radius Re must stay >= 0 along the axis")
    total = int(np.prod([a.count for a in axes]))
    if total > MAX_POINTS:
        raise SweepError(src, "axis", f"{total} points is more than {MAX_POINTS}; use a coarser step")


def _case_file(src: str, base_raw: dict) -> dict:
    """The case file named by ``base.case`` (relative to the sweep file), as a dict."""
    name = base_raw["case"]
    if not isinstance(name, str) or not name:
        raise SweepError(src, "base.case", f"must be the path of a case file, got {name!r}")
    path = Path(name)
    if not path.is_absolute() and not src.startswith("<"):
        path = Path(src).parent / path
    from engine.userfiles import UserFileError, load_user_json

    try:
        case = load_user_json(path, "case file")
    except UserFileError as exc:
        raise SweepError(src, "base.case", str(exc)) from None
    if not isinstance(case, dict):
        raise SweepError(src, "base.case", f"{path}: must be a JSON object")
    if case.get("profile") is not None:
        raise SweepError(src, "base.case", f"{path}: a measured profile cannot be swept")
    return case


def _base_case(src: str, name: str, base_raw: dict) -> tuple[dict, dict | None]:
    """(case dict of the base, the case file's dict if one was named)."""
    case = _case_file(src, base_raw) if "case" in base_raw else None
    blocks = {}
    for block, default in (("design", THESIS_DESIGN), ("modification", {}), ("errors", {}), ("output", None),
                           ("input", {})):
        given = base_raw.get(block)
        if given is not None and not isinstance(given, dict):
            raise SweepError(src, f"base.{block}", f"must be a table, got {type(given).__name__}")
        from_case = (case or {}).get(block)
        if from_case is None and given is None:
            value = default if case is None or block != "design" else None
        else:
            value = {**(from_case or {}), **(given or {})}
        if value is not None:
            blocks[block] = value
    blocks["input"] = {**DEFAULT_INPUT, **blocks.get("input", {})}
    return {"name": name, **blocks}, case


def _parse_one(raw: dict, src: str) -> SweepSpec:
    raw = _table(src, "", raw, TOP_KEYS - {"sweep"})
    name = raw.get("name")
    if name is None:
        raise SweepError(src, "name", "missing: a sweep needs a name = \"...\" (letters, digits, _ or -, up to 64)")
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise SweepError(src, "name", f"must be an identifier (letters, digits, _ or -, up to 64), got {name!r}")
    title = raw.get("title", name)
    source_text = raw.get("source", "user-defined")
    for k, v in (("title", title), ("source", source_text)):
        if not isinstance(v, str):
            raise SweepError(src, k, f"must be a string, got {v!r}")
    solver = raw.get("solver", "exact")
    if solver not in SOLVERS:
        raise SweepError(src, "solver", f"must be {' or '.join(SOLVERS)}, got {solver!r}")
    compare = raw.get("compare_one_disk", False)
    if not isinstance(compare, bool):
        raise SweepError(src, "compare_one_disk", f"must be true or false, got {compare!r}")
    base_raw = _table(src, "base", raw.get("base", {}), BASE_KEYS)
    case_raw, case_file = _base_case(src, name, base_raw)
    try:
        base = parse_case(case_raw, src)
    except CaseFileError as exc:
        raise SweepError(src, f"base.{exc.field}", exc.message) from None
    assembly = assembly_base(case_raw, base)
    if compare and assembly is None:
        raise SweepError(src, "compare_one_disk", "needs an assembly base case (design.disks, errors.disk or output)")
    shape = _Shape(base.design.np, 0 if assembly is None else assembly.disks, 0 if assembly is None else assembly.nw)
    axes_raw = raw.get("axis")
    if not isinstance(axes_raw, list) or not 1 <= len(axes_raw) <= 2:
        raise SweepError(src, "axis", "give one or two [[axis]] tables")
    axes = tuple(_axis(src, f"axis[{i + 1}]", a, shape) for i, a in enumerate(axes_raw))
    _check_targets(src, axes, shape)
    return SweepSpec(name, title, source_text, solver, base, axes, raw, src, assembly, compare,
                     base_case=case_raw if case_file is not None else None)


def parse_sweep(raw: dict, source: str = "<sweep>") -> SweepSpec:
    """Validate a decoded sweep definition (TOML or dict) and build its base case."""
    specs = parse_sweeps(raw, source)
    if len(specs) != 1:
        raise SweepError(str(source), "sweep", f"holds {len(specs)} sweeps; read it with parse_sweeps")
    return specs[0]


def parse_sweeps(raw: dict, source: str = "<sweep>") -> list[SweepSpec]:
    """The sweeps of a decoded definition: one, or one per ``[[sweep]]`` table (sharing SHARED_KEYS)."""
    src = str(source)
    if not isinstance(raw, dict) or "sweep" not in raw:
        return [_parse_one(raw, src)]
    raw = _table(src, "", raw, SHARED_KEYS | {"sweep", "name", "title"})
    entries = raw["sweep"]
    if not isinstance(entries, list) or not entries:
        raise SweepError(src, "sweep", "must be a non-empty list of [[sweep]] tables")
    shared = {k: raw[k] for k in SHARED_KEYS if k in raw}
    specs = []
    for i, entry in enumerate(entries):
        key = f"sweep[{i + 1}]"
        entry = _table(src, key, entry, SWEEP_KEYS)
        try:
            specs.append(_parse_one({**shared, **entry}, src))
        except SweepError as exc:
            where = exc.key if exc.key.startswith("base") or exc.key in SHARED_KEYS else f"{key}.{exc.key}"
            raise SweepError(src, where, exc.message) from None
    names = [s.name for s in specs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SweepError(src, "sweep", f"sweep name {dup[0]!r} is used twice")
    return specs


def one_disk_twin(spec: SweepSpec) -> SweepSpec | None:
    """The same axes on disk 1 alone (:meth:`AssemblyBase.one_disk`); None if ``spec`` has no twin.

    A target of disk d sets the one disk's value; of two targets that set the same slot of the one
    disk (say disk 1 and disk 2 of a linked axis) the first is kept.
    """
    if not spec.compare_one_disk or spec.assembly is None:
        return None
    base = spec.assembly.one_disk()
    shape = _Shape(spec.base.design.np, 1, base.nw)
    case_raw = {"name": spec.name + TWIN_SUFFIX,
                "design": {**_design_dict(spec.base.design), "disks": 1},
                "modification": {"dRp": spec.base.modification.dRp, "dRrp": spec.base.modification.dRrp},
                "errors": {**{k: (None if v is None else np.asarray(v).tolist()) for k, v in spec.base.errors.items()
                              if k in ("A_Rrp", "A_Rp", "Re", "Re_theta")}, **{"disk": base.case_blocks()["disk"]}},
                "input": dict(spec.base.input), **{k: v for k, v in base.case_blocks().items() if k == "output"}}
    axes, seen = [], set()
    for axis in spec.axes:
        targets = []
        for t in axis.targets:
            twin = replace(t, disks=None, assembly_disks=1)
            mine = set(slots(twin, shape))
            if mine & seen:
                continue
            seen |= mine
            targets.append(twin)
        axes.append(Axis(axis.name, axis.count, tuple(targets)))
    return replace(spec, name=spec.name + TWIN_SUFFIX, title=f"{spec.title} — disk 1 alone",
                   base=parse_case(case_raw, spec.origin), axes=tuple(axes), assembly=base, compare_one_disk=False,
                   one_disk_of=spec.name, base_case=None)


def _design_dict(design) -> dict:
    return {"nc": design.nc, "Rp": design.Rp, "Rrp": design.Rrp, "e": design.e}


def with_twins(specs: list[SweepSpec]) -> list[SweepSpec]:
    """``specs``, each assembly sweep with ``compare_one_disk`` followed by its one-disk twin."""
    out = []
    for s in specs:
        out.append(s)
        twin = one_disk_twin(s)
        if twin is not None:
            out.append(twin)
    return out


def _read_toml(path: Path) -> dict:
    from engine.userfiles import UserFileError, load_user_toml

    try:
        return load_user_toml(path, "sweep file")
    except UserFileError as exc:
        if exc.message.startswith("not valid TOML: "):
            raise SweepError(str(path), "(syntax)", "invalid TOML: " + exc.message[16:]) from None
        raise SweepError(str(path), "(file)", exc.message) from None


def load_sweep_file(path: str | Path) -> SweepSpec:
    """Read and validate a sweep TOML file of one sweep (errors name the file and the key)."""
    path = Path(path)
    return parse_sweep(_read_toml(path), str(path))


def load_sweep_files(path: str | Path) -> list[SweepSpec]:
    """Read and validate a sweep TOML file of one or several (``[[sweep]]``) sweeps."""
    path = Path(path)
    return parse_sweeps(_read_toml(path), str(path))
