"""Assemblies (``engine.assembly.AssemblyGeometry``) <-> samples rows (docs/assemblies.md).

An assembly's row keeps the single-disk columns for its shared pin ring and for disk 1 (drawn as the
single-disk sampler draws it), and the per-disk, per-output-pin and per-hole list columns of
:data:`pipelines.lake.schema.ASSEMBLY_COLUMNS`; ``disks`` is null in the rows of a single disk with
the ideal output, and so is every assembly column.
"""
from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from engine.assembly import AssemblyGeometry
from engine.geometry import ReducerGeometry

from .convert import geometry_to_table, table_to_geometry
from .schema import ASSEMBLY_COLUMNS, file_schema
from .store import LakeError

#: AssemblyGeometry fields with one list (per disk) or a list of lists (per disk and tooth/hole) per row
PER_DISK_FIELDS = ("profile_Rg_mm", "profile_rg_mm", "profile_eg_mm", "crank_eccentricity_mm",
                   "crank_offset_rad", "output_shift_rad")
NESTED_FIELDS = ("tooth_angle_rad", "hole_x_mm", "hole_y_mm", "hole_radius_mm")
OUTPUT_PIN_FIELDS = ("output_pin_x_mm", "output_pin_y_mm", "output_pin_radius_mm")


def _lists(values: np.ndarray) -> pa.ListArray:
    """(n, w) -> list<double>; (n, N, w) -> list<list<double>>."""
    values = np.ascontiguousarray(values, dtype=float)
    if values.ndim == 3:
        n, k, w = values.shape
        inner = _lists(values.reshape(n * k, w))
        return pa.ListArray.from_arrays(pa.array(np.arange(0, n * k + 1, k, dtype=np.int32)), inner)
    n, w = values.shape
    return pa.ListArray.from_arrays(pa.array(np.arange(0, n * w + 1, w, dtype=np.int32)), pa.array(values.ravel()))


def assembly_to_table(geometry: AssemblyGeometry, start_index: int = 0, serials=None) -> pa.Table:
    """Samples rows (file schema) of ``geometry``: pin ring and disk 1 in the single-disk columns;
    ``serials`` (e.g. measured reducers' serial numbers) default to null."""
    g = geometry
    table = geometry_to_table(_disk(g, 0), start_index, serials=serials)
    n = g.n
    cols = {"disks": pa.array(np.full(n, g.disks, dtype=np.int32))}
    for f in PER_DISK_FIELDS + NESTED_FIELDS + OUTPUT_PIN_FIELDS:
        v = getattr(g, f)
        cols[ASSEMBLY_COLUMNS[f]] = pa.nulls(n, file_schema("samples").field(ASSEMBLY_COLUMNS[f]).type) \
            if v is None else _lists(v)
    for name, col in cols.items():
        table = table.set_column(table.schema.get_field_index(name), table.schema.field(name), col)
    return table


def _disk(g: AssemblyGeometry, d: int) -> ReducerGeometry:
    return ReducerGeometry(g.nc, g.pin_x_mm, g.pin_y_mm, g.pin_radius_mm, g.profile_Rg_mm[:, d],
                           g.profile_rg_mm[:, d], g.profile_eg_mm[:, d], g.crank_eccentricity_mm[:, d],
                           np.ascontiguousarray(g.tooth_angle_rad[:, d]))


def _array(table: pa.Table, name: str, shape: tuple) -> np.ndarray:
    col = table.column(name).combine_chunks()
    if col.null_count:
        raise LakeError(f"samples.{name}: null at row {pc.index(pc.is_null(col), True).as_py()} of an assembly run")
    flat = col
    while pa.types.is_list(flat.type) or pa.types.is_large_list(flat.type):
        flat = pc.list_flatten(flat)
    values = flat.to_numpy(zero_copy_only=False)
    if values.size != int(np.prod(shape)):
        raise LakeError(f"samples.{name}: {values.size} values, expected {' × '.join(map(str, shape))}")
    return np.ascontiguousarray(values.reshape(shape), dtype=float)


def is_assembly_table(table: pa.Table) -> bool:
    """Whether the samples rows are assemblies (``disks`` set)."""
    return "disks" in table.column_names and table.column("disks").null_count < table.num_rows


def table_to_assembly(table) -> AssemblyGeometry:
    """AssemblyGeometry of the samples rows of an assembly run (one design per batch)."""
    if not isinstance(table, pa.Table):
        table = table.to_arrow()
    ring = table_to_geometry(table)
    disks_values = pc.unique(table.column("disks")).to_pylist()
    if len(disks_values) != 1 or disks_values[0] is None:
        raise LakeError(f"samples.disks: one disk count per batch expected, got {disks_values}")
    n, N, nc = table.num_rows, int(disks_values[0]), ring.nc
    arrays = {f: _array(table, ASSEMBLY_COLUMNS[f], (n, N)) for f in PER_DISK_FIELDS}
    arrays["tooth_angle_rad"] = _array(table, ASSEMBLY_COLUMNS["tooth_angle_rad"], (n, N, nc))
    if table.column("output_pin_x_mm").null_count < n:
        nw = len(table.column("output_pin_x_mm")[0])
        for f in OUTPUT_PIN_FIELDS:
            arrays[f] = _array(table, ASSEMBLY_COLUMNS[f], (n, nw))
        for f in ("hole_x_mm", "hole_y_mm", "hole_radius_mm"):
            arrays[f] = _array(table, ASSEMBLY_COLUMNS[f], (n, N, nw))
    return AssemblyGeometry(nc=nc, disks=N, pin_x_mm=ring.pin_x_mm, pin_y_mm=ring.pin_y_mm,
                            pin_radius_mm=ring.pin_radius_mm, **arrays)


def table_to_reducers(table):
    """The samples rows as the engine's geometry of their kind: an ``AssemblyGeometry`` of assemblies,
    else the one-disk ``ReducerGeometry`` (one design per batch)."""
    if not isinstance(table, pa.Table):
        table = table.to_arrow()
    return table_to_assembly(table) if is_assembly_table(table) else table_to_geometry(table)
