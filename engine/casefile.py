"""Case files (DESIGN.md §7): the JSON interchange format of one reducer.

Errors raise :class:`CaseFileError` naming the file and the field.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ERRORS
from .geometry import (
    Design,
    GeometryError,
    Modification,
    ReducerGeometry,
    check_design_space,
    geometry_from_errors,
)
from .assembly_case import PITCH_KEY, _check_offsets, parse_assembly, parse_profiles, tooth_pitch_rad  # noqa: F401
from .case_parts import CASE_FIELDS, CaseFileError, _block, _number, _profile  # noqa: F401 (re-exported)
from .measured_profile import MeasuredProfile

TOP_KEYS = {"design", "modification", "errors", "input", "name", "description", "source", "profile", "profiles",
            "output", "loaded"}
DESIGN_KEYS = {"nc", "np", "Rp", "Rrp", "e", "disks"}
INPUT_KEYS = {"start_deg", "stop_deg", "step_deg"}
DEFAULT_INPUT = {"start_deg": 0.0, "stop_deg": 360.0, "step_deg": 1.0}
@dataclass(frozen=True)
class Case:
    name: str
    path: Path
    design: Design
    modification: Modification
    errors: dict
    input: dict
    geometry: ReducerGeometry
    #: the measured disk profile (``profile.teeth``), None for the parametric one
    profile: MeasuredProfile | None = None
    #: the assembly (engine.assembly.AssemblyGeometry) when the case has ``design.disks`` > 1, an
    #: ``errors.disk`` list or an ``output`` section; None for the single-disk, ideal-output reducer
    assembly: object = None
    #: the assembly's disk profiles (``profiles``, or ``profile`` for one disk): per disk a
    #: MeasuredProfile or None (parametric); None for the single-disk, ideal-output reducer
    profiles: tuple | None = None
    #: the loaded analysis's settings (``"loaded"``, engine/loaded.py), None when absent
    loaded: object = None

    # the one dispatch over the case's model (one disk or an assembly, parametric or traced disks): the
    # commands ask the case, never test its kind
    def analyze(self, input_deg, solver: str = "exact"):
        """Curves at ``input_deg``: an :class:`engine.analysis.Analysis` of the single disk, or an
        :class:`engine.assembly.AssemblyAnalysis` (a subclass) of the assembly, on their profiles."""
        from .analysis import analyze
        from .assembly import analyze_assembly

        if self.assembly is None:
            return analyze(self.geometry, input_deg, solver, profile=self.profile)
        return analyze_assembly(self.assembly, input_deg, solver, profiles=self.profiles)

    def suprema(self, start_deg: float, stop_deg: float, step_deg: float = 1.0, solver: str = "exact") -> dict:
        """Maxima over the continuous input angle (:func:`engine.suprema.reducer_suprema`)."""
        from .suprema import reducer_suprema

        return reducer_suprema(start_deg, stop_deg, **self.model, step_deg=step_deg, solver=solver)

    @property
    def model(self) -> dict:
        """The reducer as the engine's functions take it, whatever its kind: ``geometry`` (and its disk's
        ``profile``) for the single disk, ``assembly`` (and per-disk ``profiles``) otherwise."""
        if self.assembly is None:
            return {"geometry": self.geometry, "profile": self.profile}
        return {"assembly": self.assembly, "profiles": self.profiles}

    def reducer(self):
        """The kernels' record of this reducer (engine/records.py), any kind: one disk or N, parametric or
        traced disks, ideal output or output pins."""
        from .records import assembly_batch, one, single_disk_batch, traces_of

        if self.assembly is None:
            traces, rows = traces_of([self.profile], self.geometry.nc)
            return one(single_disk_batch(self.geometry, slice(0, 1), rows[0], traces))
        traces, rows = traces_of(self.profiles, self.geometry.nc)
        return one(assembly_batch(self.assembly, slice(0, 1), traces, rows[None]))

    def analyze_loaded(self, input_deg, refine: bool = True):
        """The loaded analysis (:func:`engine.loaded.analyze_loaded`) with the case's ``loaded`` settings."""
        from .loaded import analyze_loaded

        return analyze_loaded(self.reducer(), input_deg, self.loaded, self.design.Rp, refine=refine)

    def hysteresis(self, input_deg: float, points: int = 20) -> dict:
        """θ(T) at one input angle (:func:`engine.loaded.hysteresis`)."""
        from .loaded import hysteresis

        return hysteresis(self.reducer(), input_deg, self.loaded, self.design.Rp, points)

    @property
    def profile_fields(self) -> dict:
        """What a report says of the profiles: ``{}`` when every disk is parametric, else
        ``profile_model: "measured"`` (and, for an assembly, ``disk_profile_models`` per disk)."""
        if self.profile is not None:
            return {"profile_model": "measured"}
        if self.profiles is not None and any(p is not None for p in self.profiles):
            return {"profile_model": "measured",
                    "disk_profile_models": ["parametric" if p is None else "measured" for p in self.profiles]}
        return {}


_NUMBER_TYPES = {int, float}


def _numbers(path, field: str, values: list) -> np.ndarray:
    """A JSON list of finite numbers as a float array; else :func:`_number`'s error naming ``field[i]``
    (1-based). One C pass when every entry is an int or a float (bools are neither), then the finiteness."""
    if set(map(type, values)) <= _NUMBER_TYPES:
        arr = np.array(values, dtype=float)
        if np.isfinite(arr).all():
            return arr
    return np.array([_number(path, f"{field}[{i + 1}]", x) for i, x in enumerate(values)])


def _errors(path, block: dict, np_: int) -> dict:
    """The ``errors`` block as engine values: per-pin lists of np numbers (or None), scalars (0 if absent)."""
    errors: dict = {}
    for k, spec in ERRORS.items():
        v = block.get(k)
        if not spec.per_pin:
            errors[k] = 0.0 if v is None else _number(path, f"errors.{k}", v)
            continue
        if v is None:
            errors[k] = None
            continue
        if not isinstance(v, list):
            raise CaseFileError(path, f"errors.{k}", f"must be a list of {np_} numbers or null")
        if len(v) != np_:
            raise CaseFileError(path, f"errors.{k}", f"needs {np_} entries (one per pin, np = nc + 1), got {len(v)}")
        errors[k] = _numbers(path, f"errors.{k}", v)
        if spec.nonnegative and np.any(errors[k] < 0):
            i = int(np.flatnonzero(errors[k] < 0)[0])
            raise CaseFileError(path, f"errors.{k}[{i + 1}]", f"{spec.label} must be >= 0")
    return errors


def _with_tooth_pitch(path, geometry, block: dict, errors: dict, design):
    """``geometry`` with its teeth turned by ``errors.tooth_pitch_deviation_mm`` (instead of Fp's Eq. 3.2)."""
    import dataclasses

    theta = tooth_pitch_rad(path, f"errors.{PITCH_KEY}", block[PITCH_KEY], design, errors.get("Fp"))[None, :]
    return dataclasses.replace(geometry, tooth_angle_rad=np.ascontiguousarray(theta))


@dataclass(frozen=True)
class _Parts:
    """What :func:`parse_case` reads of a case before it builds the geometry (every check up to it done)."""

    raw: dict
    path: Path
    design_block: dict
    errors_block: dict
    errors: dict
    grid: dict
    design: Design
    modification: Modification


def _parts(raw: dict, path: Path) -> _Parts:
    if not isinstance(raw, dict):
        raise CaseFileError(path, "(top level)", "must be a JSON object")
    unknown = set(raw) - TOP_KEYS
    if unknown:
        raise CaseFileError(path, sorted(unknown)[0], f"unknown key (allowed: {', '.join(sorted(TOP_KEYS))})")
    d = _block(path, raw, "design", DESIGN_KEYS, required=("nc", "Rp", "Rrp", "e"))
    nc = _number(path, "design.nc", d["nc"], integer=True)
    if nc < 2:
        raise CaseFileError(path, "design.nc", f"must be an integer >= 2, got {nc}")
    if "np" in d and d["np"] is not None:
        np_given = _number(path, "design.np", d["np"], integer=True)
        if np_given != nc + 1:
            raise CaseFileError(path, "design.np", f"must equal nc + 1 = {nc + 1}, got {np_given}")
    values = {k: _number(path, f"design.{k}", d[k]) for k in ("Rp", "Rrp", "e")}
    m = _block(path, raw, "modification", {"dRp", "dRrp"})
    mod = {k: _number(path, f"modification.{k}", m.get(k) or 0.0) for k in ("dRp", "dRrp")}
    errors_block = _block(path, raw, "errors", set(ERRORS) | {"disk", PITCH_KEY})
    errors = _errors(path, errors_block, nc + 1)
    _check_offsets(path, "errors", errors, _number(path, "design.e", d["e"]))
    inp = _block(path, raw, "input", INPUT_KEYS)
    grid = {k: _number(path, f"input.{k}", inp.get(k, DEFAULT_INPUT[k])) for k in INPUT_KEYS}
    if grid["step_deg"] <= 0:
        raise CaseFileError(path, "input.step_deg", f"must be positive, got {grid['step_deg']}")
    if grid["stop_deg"] < grid["start_deg"]:
        raise CaseFileError(path, "input.stop_deg", "must be >= input.start_deg")
    try:
        design = Design(nc=nc, **values)
        modification = Modification(**mod)
    except GeometryError as exc:
        raise CaseFileError(path, CASE_FIELDS.get(exc.field, exc.field), exc.message) from None
    return _Parts(raw, path, d, errors_block, errors, grid, design, modification)


def _geometry(parts: _Parts, errors: dict | None = None) -> ReducerGeometry:
    """The case's single-disk geometry (validated), or of many cases of one design and modification given
    their stacked ``errors`` ((n, np) and (n,) arrays; :func:`load_cases`)."""
    path, design, modification = parts.path, parts.design, parts.modification
    try:
        check_design_space(design, modification)
        geometry = geometry_from_errors(design, modification, **(parts.errors if errors is None else errors))
        if parts.errors_block.get(PITCH_KEY) is not None:  # measured per-tooth pitch instead of the Fp model
            geometry = _with_tooth_pitch(path, geometry, parts.errors_block, parts.errors, design)
        geometry.validate()
    except GeometryError as exc:
        raise CaseFileError(path, CASE_FIELDS.get(exc.field, exc.field), exc.message) from None
    return geometry


def _is_single_parametric(parts: _Parts) -> bool:
    """One disk, the ideal output, the Fp pitch model and a parametric profile (the geometry is all there is)."""
    raw, d, errors_block = parts.raw, parts.design_block, parts.errors_block
    return (d.get("disks", 1) == 1 and "disk" not in errors_block and errors_block.get(PITCH_KEY) is None
            and raw.get("output") is None and raw.get("profile") is None and raw.get("profiles") is None)


def _case(parts: _Parts, geometry: ReducerGeometry) -> Case:
    """The case of ``parts`` with its single-disk ``geometry`` (:func:`_geometry`): its assembly, profiles
    and loaded settings read."""
    raw, path, d, errors_block, errors = parts.raw, parts.path, parts.design_block, parts.errors_block, parts.errors
    design, modification = parts.design, parts.modification
    assembly, profiles, profile = None, None, None
    if errors_block.get(PITCH_KEY) is not None and (d.get("disks", 1) != 1 or "disk" in errors_block
                                                    or raw.get("output") is not None or raw.get("profile") is not None):
        raise CaseFileError(path, f"errors.{PITCH_KEY}", "is for one disk with the ideal output and a parametric "
                            "profile (an assembly's disk gives it in its errors.disk entry; a traced profile "
                            "holds its own pitch)")
    if d.get("disks", 1) != 1 or "disk" in errors_block or raw.get("output") is not None:
        assembly = parse_assembly(path, raw, d, errors_block, errors, design, modification)
        geometry = assembly.disk(0)
        profiles = parse_profiles(path, raw, errors_block, assembly.disks, design, modification)
    elif raw.get("profiles") is not None:
        raise CaseFileError(path, "profiles", "per-disk profiles are for assemblies (design.disks, errors.disk or "
                            "output); give the single disk's trace in profile.teeth")
    elif raw.get("profile") is not None:
        profile = _profile(path, raw, design, modification, errors, registered=True)
    loaded = None
    if raw.get("loaded") is not None:
        from .loaded import LoadedSpecError, loaded_spec

        try:
            loaded = loaded_spec(raw["loaded"])
        except LoadedSpecError as exc:
            raise CaseFileError(path, exc.field, exc.message) from None
    name = raw.get("name") or path.stem
    return Case(str(name) if raw.get("name") else path.stem, path, design, modification, errors, parts.grid, geometry,
                profile, assembly, profiles, loaded)


def parse_case(raw: dict, path: str | Path = "<case>") -> Case:
    """Validate a decoded case object and build its geometry."""
    parts = _parts(raw, Path(path))
    return _case(parts, _geometry(parts))


def load_case(path: str | Path) -> Case:
    """Read and validate the case file ``path`` (:mod:`engine.userfiles`: regular file, size cap, UTF-8,
    no duplicated keys, bounded nesting)."""
    from .userfiles import UserFileError, load_user_json

    path = Path(path)
    try:
        raw = load_user_json(path, "case file")
    except UserFileError as exc:
        raise CaseFileError(path, "(file)", exc.message) from None
    return parse_case(raw, path)


def _read(path: Path) -> dict:
    from .userfiles import UserFileError, load_user_json

    try:
        return load_user_json(path, "case file")
    except UserFileError as exc:
        raise CaseFileError(path, "(file)", exc.message) from None


def load_cases(paths) -> list[Case]:
    """The cases of ``paths``, equal to ``[load_case(p) for p in paths]`` field for field and bit for bit, and
    the first bad file's error as that list would raise it.

    The single-disk parametric cases of one design and modification (a directory of one product's
    reducers) get their geometry built and validated once, as one geometry of n reducers (every
    operation elementwise, so each reducer's arrays are those its own build gives), each case a row of
    it: a case file costs its JSON and field checks, not a dozen numpy calls of a few elements. Any
    error anywhere: the cases are read again one by one, so the error named is the first file's.
    """
    paths = [Path(p) for p in paths]
    try:
        return _load_batched(paths)
    except CaseFileError:
        return [load_case(p) for p in paths]  # raises the error of the first bad file, as one by one


def _load_batched(paths: list[Path]) -> list[Case]:
    cases: list = [None] * len(paths)
    groups: dict = {}
    for i, path in enumerate(paths):
        parts = _parts(_read(path), path)
        if _is_single_parametric(parts):
            groups.setdefault((parts.design, parts.modification), []).append((i, parts))
        else:
            cases[i] = _case(parts, _geometry(parts))
    for members in groups.values():
        if len(members) == 1:
            i, parts = members[0]
            cases[i] = _case(parts, _geometry(parts))
            continue
        n, np_ = len(members), members[0][1].design.np
        stacked = {}
        for name, spec in ERRORS.items():
            if spec.per_pin:
                rows = np.zeros((n, np_))
                for j, (_, parts) in enumerate(members):
                    if parts.errors[name] is not None:
                        rows[j] = parts.errors[name]
            else:
                rows = np.array([parts.errors[name] for _, parts in members], dtype=float)
            stacked[name] = rows
        geometry = _geometry(members[0][1], stacked)
        for j, (i, parts) in enumerate(members):
            cases[i] = _case(parts, geometry[j])
    return cases


def case_paths(path: str | Path) -> list[Path]:
    """The case files at ``path``: the file itself, or every ``*.json`` in a directory, sorted."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob("*.json"))
        if not files:
            raise CaseFileError(path, "(directory)", "holds no *.json case files")
        return files
    return [path]
