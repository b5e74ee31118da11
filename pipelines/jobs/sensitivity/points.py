"""Expand a sweep into its points: one reducer geometry per point and its ``sweep_points`` rows.

Two axes make the full grid; point ``i1·n2 + i2`` has step ``i1`` on axis 1 and ``i2`` on axis 2.
An assembly sweep's points are assemblies (:mod:`.assembly`).
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from engine.assembly import AssemblyGeometry
from engine.geometry import GeometryError, ReducerGeometry, geometry_from_errors

from .assembly import build_points, point_arrays
from .parameters import PARAMETERS, PER_PIN_TARGETS, SCALAR_TARGETS
from ...lake.schema import file_schema
from .spec import SweepError, SweepSpec


@dataclass(frozen=True)
class SweepPoints:
    """Points of one sweep: geometry (n reducers), step index per axis (n, n_axes), table rows."""

    spec: SweepSpec
    sample_index: np.ndarray
    step_index: np.ndarray
    geometry: ReducerGeometry | AssemblyGeometry
    table: pa.Table  # sweep_points rows without run_id

    @property
    def is_assembly(self) -> bool:
        return isinstance(self.geometry, AssemblyGeometry)


def _base_arrays(spec: SweepSpec, n: int) -> dict[str, np.ndarray]:
    np_ = spec.base.design.np
    if spec.assembly is not None:
        return {**point_arrays(spec.assembly, n), "dRp": np.full(n, spec.base.modification.dRp),
                "dRrp": np.full(n, spec.base.modification.dRrp)}
    out = {}
    for k in PER_PIN_TARGETS:
        v = spec.base.errors.get(k)
        out[k] = np.zeros((n, np_)) if v is None else np.tile(np.asarray(v, dtype=float), (n, 1))
    for k in ("D_A", "Fp", "A_A"):
        out[k] = np.full(n, float(spec.base.errors.get(k) or 0.0))
    out["dRp"] = np.full(n, spec.base.modification.dRp)
    out["dRrp"] = np.full(n, spec.base.modification.dRrp)
    return out


def _base_value(spec: SweepSpec, name: str, pins, disks=None) -> float | None:
    """The parameter's value in the base case, in its own unit (None if it differs between pins)."""
    p = PARAMETERS[name]
    base = _base_arrays(spec, 1)[p.target][0]
    if spec.assembly is not None:
        base = base[_index(spec, p, disks, pins)]
    elif p.per_pin:
        base = base[[i - 1 for i in pins]] if pins else base
    base = np.ravel(base)
    if np.ptp(base) > 0:
        return None
    base = float(base[0])
    return float(np.rad2deg(base)) if p.unit == "deg" else base + p.nominal(spec.base.design)


def _index(spec: SweepSpec, p, disks, pins) -> tuple:
    """Index of the slots a target sets in an assembly array without its leading point axis."""
    a = spec.assembly
    d = [i - 1 for i in (disks or range(1, a.disks + 1))]
    if p.scope == "disk":
        return (d,)
    if p.scope == "hole":
        return np.ix_(d, [i - 1 for i in (pins or range(1, a.nw + 1))])
    if p.scope == "output_pin":
        return ([i - 1 for i in (pins or range(1, a.nw + 1))],)
    if p.per_pin:
        return ([i - 1 for i in (pins or range(1, spec.base.design.np + 1))],)
    return ()


def _set(spec: SweepSpec, arrays: dict, p, t, values: np.ndarray) -> None:
    """Set the target's slots of every point to its value at that point (``add``: base + value).

    No slot is set twice (:func:`.spec._check_targets`), so a slot holds its base value here."""
    a = arrays[p.target]
    if t.add:
        values = np.deg2rad(values) if p.unit == "deg" else np.asarray(values, dtype=float)
    else:
        values = p.to_target(values, spec.base.design)
    if spec.assembly is not None and p.target not in ("dRp", "dRrp"):
        key = (slice(None), *_index(spec, p, t.disks, t.pins))
    elif p.per_pin:
        key = (slice(None), [i - 1 for i in (t.pins or range(1, spec.base.design.np + 1))])
    else:
        key = (slice(None),)
    values = values.reshape((-1,) + (1,) * (a[key].ndim - 1))
    a[key] = a[key] + values if t.add else values


def expand(spec: SweepSpec, start_index: int = 0) -> SweepPoints:
    """Geometry and ``sweep_points`` rows of every point of ``spec`` (sample_index from start_index).

    Raises :class:`SweepError` naming the axis when a point is not a valid reducer (undercut
    profile, non-positive pin radius, …).
    """
    design = spec.base.design
    counts = [a.count for a in spec.axes]
    n = int(np.prod(counts))
    steps = np.stack([g.ravel() for g in np.indices(counts)], axis=1).astype(np.int32)  # (n, n_axes)
    arrays = _base_arrays(spec, n)
    cols: dict[str, list] = {f.name: [] for f in file_schema("sweep_points")}
    sample_index = np.arange(start_index, start_index + n, dtype=np.int64)
    for a, axis in enumerate(spec.axes):
        k = steps[:, a]
        for t in axis.targets:
            p = PARAMETERS[t.parameter]
            values = t.values(axis.count)[k]
            _set(spec, arrays, p, t, values)
            if t.add and p.target == "Re" and np.any(arrays["Re"] < 0):
                raise SweepError(spec.origin, f"axis[{a + 1}].start",
                                 "the position-degree radius Re (base + added value) must stay >= 0 along the axis")
            cols["sample_index"].append(sample_index)
            cols["sweep_name"].append(np.full(n, spec.name, dtype=object))
            cols["sweep_title"].append(np.full(n, spec.title, dtype=object))
            cols["axis"].append(np.full(n, a + 1, dtype=np.int32))
            cols["axis_name"].append(np.full(n, axis.name, dtype=object))
            cols["step_index"].append(k)
            cols["parameter"].append(np.full(n, t.parameter, dtype=object))
            cols["target"].append(np.full(n, t.label, dtype=object))
            cols["pins"].append([list(t.pins) if t.pins else None] * n if (p.per_pin or p.of_output) else [None] * n)
            cols["target_disks"].append([list(t.disks) if t.disks else None] * n)
            cols["one_disk_of"].append(np.full(n, spec.one_disk_of, dtype=object))
            cols["value"].append(values)
            cols["unit"].append(np.full(n, p.unit, dtype=object))
            base = 0.0 if t.add else _base_value(spec, t.parameter, t.pins, t.disks)
            cols["base_value"].append(np.full(n, base, dtype=object))
    try:
        if spec.assembly is not None:
            geometry = build_points(design, arrays["dRp"], arrays["dRrp"], spec.assembly,
                                    {k: v for k, v in arrays.items() if k not in ("dRp", "dRrp")})
        else:
            geometry = geometry_from_errors(design, spec.base.modification, n=n,
                                            **{k: arrays[k] for k in (*PER_PIN_TARGETS, *SCALAR_TARGETS)})
    except GeometryError as exc:
        raise SweepError(spec.origin, "axis", f"a point is not a valid reducer: {exc}") from None
    _validate(spec, geometry, steps)
    schema = file_schema("sweep_points")
    data = {}
    for f in schema:
        parts = cols[f.name]
        if f.name in ("pins", "target_disks"):
            data[f.name] = pa.array([x for part in parts for x in part], f.type)
        else:
            data[f.name] = pa.array(np.concatenate(parts).tolist() if parts[0].dtype == object
                                    else np.concatenate(parts), f.type)
    return SweepPoints(spec, sample_index, steps, geometry, pa.Table.from_pydict(data, schema=schema))


def _validate(spec: SweepSpec, geometry: ReducerGeometry, steps: np.ndarray) -> None:
    """Raise :class:`SweepError` naming the first point (axis values) that is not a valid reducer."""
    try:
        geometry.validate()
        return
    except GeometryError:
        pass
    for i in range(geometry.n):
        try:
            geometry[i:i + 1].validate()  # either geometry type cuts by a slice
        except GeometryError as exc:
            where = ", ".join(
                f"{t.label} = {t.values(axis.count)[steps[i, a]]:g}"
                for a, axis in enumerate(spec.axes) for t in axis.targets)
            reason = re.sub(r" \(reducer \d+\)$", "", str(exc))
            raise SweepError(spec.origin, "axis", f"the point {where} is not a valid reducer: {reason}") from None
