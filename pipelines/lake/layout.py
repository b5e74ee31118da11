"""The one layout of ``samples`` for every reducer kind, and how rows of lakes written before read in it.

Every reducer is a pin ring (per-pin list columns) and N ≥ 1 disks (per-disk list columns
``disk_*``, N = 1 included, ``disks`` = N) with an output (the output pin and hole columns; null:
the ideal output). Lakes written before this layout held a single disk's profile, crank and tooth
angles in scalar columns (:data:`LEGACY_SCALAR_COLUMNS`, ``disks`` null; an assembly's rows held
disk 1 there as well as its lists). Such rows read in the one layout everywhere cyclo reads samples:
:func:`upgrade_samples` for pyarrow (``Lake.read``, ``Lake.iter_batches``), :func:`samples_select_sql`
for DuckDB (``Lake.connect``, ``cyclo lake views``); ``cyclo lake compact`` moves them into
segments in the one layout. The single-disk scalar columns, for plain
DuckDB users, are the view ``samples_one_disk`` (queries/views/samples_one_disk.sql) over ``samples``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from .schema import file_schema

#: scalar samples column of lakes written before the one layout -> the per-disk list column it is disk 1 of
LEGACY_SCALAR_COLUMNS: dict[str, str] = {
    "profile_generating_radius_mm": "disk_profile_generating_radius_mm",
    "profile_generating_pin_radius_mm": "disk_profile_generating_pin_radius_mm",
    "profile_generating_eccentricity_mm": "disk_profile_generating_eccentricity_mm",
    "crank_eccentricity_mm": "disk_crank_eccentricity_mm",
    "tooth_angle_rad": "disk_tooth_angle_rad",
}
#: per-disk columns a single disk of those lakes had no value for: its one entry is 0 (no phase, no shift)
LEGACY_ZERO_COLUMNS = ("disk_crank_offset_rad", "disk_output_shift_rad")
#: the columns :func:`upgrade_samples` gives such a file
UPGRADED_COLUMNS = ("disks", *LEGACY_SCALAR_COLUMNS.values(), *LEGACY_ZERO_COLUMNS)

#: the view of the single-disk scalar columns (disk 1 of every reducer) for plain DuckDB
ONE_DISK_VIEW_SQL = Path(__file__).resolve().parents[2] / "queries" / "views" / "samples_one_disk.sql"


def is_legacy(names) -> bool:
    """Whether a samples file with these column names was written before the one layout."""
    return any(n in LEGACY_SCALAR_COLUMNS for n in names)


def _wrap(values: pa.Array) -> pa.ListArray:
    """Each value as a one-entry list (a single disk's per-disk list)."""
    values = values.combine_chunks() if isinstance(values, pa.ChunkedArray) else values
    n = len(values)
    return pa.ListArray.from_arrays(pa.array(np.arange(n + 1, dtype=np.int32)), values)


def upgrade_samples(table: pa.Table) -> pa.Table:
    """Samples rows of a lake written before the one layout in the one layout (rows already in it,
    and tables without the legacy columns, unchanged): a single disk's scalar columns become its
    one-entry per-disk lists, ``disks`` 1, crank offset and output shift [0]; the scalar columns are
    dropped (an assembly's held its disk 1, which its lists hold too)."""
    names = table.column_names
    if not is_legacy(names):
        return table
    schema = file_schema("samples")
    n = table.num_rows
    one_disk = (pc.is_null(table.column("disks")) if "disks" in names
                else pa.array(np.ones(n, dtype=bool)))
    for legacy, column in LEGACY_SCALAR_COLUMNS.items():
        if legacy not in names:
            continue
        wrapped = _wrap(table.column(legacy).combine_chunks()).cast(schema.field(column).type)
        table = _set(table, column, wrapped if column not in names else
                     pc.if_else(one_disk, wrapped, table.column(column).combine_chunks()))
        table = table.drop_columns([legacy])
    zero = _wrap(pa.array(np.zeros(n)))
    for column in LEGACY_ZERO_COLUMNS:
        table = _set(table, column, zero if column not in names else
                     pc.if_else(one_disk, zero, table.column(column).combine_chunks()))
    disks = pa.array(np.ones(n, dtype=np.int32))
    table = _set(table, "disks", disks if "disks" not in names else
                 pc.if_else(one_disk, disks, table.column("disks").combine_chunks().cast(pa.int32())))
    for f in schema:  # a nullable column declared after the file was written (e.g. the output's)
        if f.name not in table.column_names and f.nullable:
            table = table.append_column(f.name, pa.nulls(n, f.type))
    order = [f for f in schema.names if f in table.column_names]
    return table.select(order + [c for c in table.column_names if c not in order])


def _set(table: pa.Table, name: str, column) -> pa.Table:
    if name in table.column_names:
        return table.set_column(table.column_names.index(name), name, column)
    return table.append_column(name, column)


def samples_select_sql(declared: list[str], present: set[str], quote, null_of) -> list[str]:
    """DuckDB select expressions of the declared samples columns over files of which some may be
    written before the one layout (``present``: every column some file holds; ``quote`` quotes a
    name, ``null_of(name)`` is the typed NULL of a declared column no file holds)."""
    legacy = is_legacy(present)
    of_legacy = {v: k for k, v in LEGACY_SCALAR_COLUMNS.items()}
    out = []
    for name in declared:
        q = quote(name)
        if legacy and name in of_legacy and of_legacy[name] in present:
            one = f"[{quote(of_legacy[name])}]"
            out.append(f"COALESCE({q}, {one}) AS {q}" if name in present else f"{one} AS {q}")
        elif legacy and name in LEGACY_ZERO_COLUMNS:
            zero = "CAST([0.0] AS DOUBLE[])"
            out.append(f"COALESCE({q}, {zero}) AS {q}" if name in present else f"{zero} AS {q}")
        elif legacy and name == "disks":
            out.append(f"CAST(COALESCE({q}, 1) AS INTEGER) AS {q}" if name in present else f"CAST(1 AS INTEGER) AS {q}")
        elif name in present:
            out.append(q)
        else:
            out.append(null_of(name))
    return out


def one_disk_view_sql() -> str:
    """``CREATE OR REPLACE VIEW samples_one_disk ...`` over the ``samples`` view."""
    return ONE_DISK_VIEW_SQL.read_text(encoding="utf-8")


def with_one_disk_columns(frame):
    """A polars frame of samples rows with disk 1's scalar columns added, as the view
    ``samples_one_disk`` has them (:data:`LEGACY_SCALAR_COLUMNS`: the name -> the list it is entry 1 of)."""
    import polars as pl

    return frame.with_columns(pl.col(column).list.get(0).alias(name) for name, column in LEGACY_SCALAR_COLUMNS.items())
