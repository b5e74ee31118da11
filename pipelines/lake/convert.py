"""Engine geometry and results <-> lake tables (samples, results, designs).

Samples have one layout for every reducer kind (pipelines/lake/layout.py): :func:`reducers_to_table`
writes it, :func:`table_to_reducers` reads it back (and the rows of lakes written before), as the
engine's geometry of the rows' kind; :func:`table_to_geometry` is every reducer's disk 1 on its ring.
"""
from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from engine.assembly import AssemblyGeometry
from engine.geometry import Design, Modification, ReducerGeometry

from ..model.failure import is_failure
from ..model.reducer_batch import is_assemblies
from ..model.sampling import TOLERANCE_NAMES
from .layout import upgrade_samples
from .schema import ASSEMBLY_COLUMNS, GEOMETRY_COLUMNS, LOADED_RESULT_COLUMNS, file_schema
from .store import LakeError

#: ReducerGeometry fields of the pin ring: one list entry per pin
PER_PIN_FIELDS = ("pin_x_mm", "pin_y_mm", "pin_radius_mm")
PER_PIN_COLUMNS = tuple(GEOMETRY_COLUMNS[f] for f in PER_PIN_FIELDS)
#: AssemblyGeometry fields with one list (per disk) or a list of lists (per disk and tooth/hole) per row,
#: and one list per output pin (pipelines/lake/layout.py: the one samples layout, N = 1 included)
PER_DISK_FIELDS = ("profile_Rg_mm", "profile_rg_mm", "profile_eg_mm", "crank_eccentricity_mm",
                   "crank_offset_rad", "output_shift_rad")
NESTED_FIELDS = ("tooth_angle_rad", "hole_x_mm", "hole_y_mm", "hole_radius_mm")
OUTPUT_PIN_FIELDS = ("output_pin_x_mm", "output_pin_y_mm", "output_pin_radius_mm")
#: the one-disk geometry's per-reducer fields (disk 1 of the per-disk columns)
PER_REDUCER_FIELDS = ("profile_Rg_mm", "profile_rg_mm", "profile_eg_mm", "crank_eccentricity_mm")


def _lists(values: np.ndarray) -> pa.ListArray:
    """(n, w) -> list<double>; (n, N, w) -> list<list<double>>."""
    values = np.ascontiguousarray(values, dtype=float)
    if values.ndim == 3:
        n, k, w = values.shape
        inner = _lists(values.reshape(n * k, w))
        return pa.ListArray.from_arrays(pa.array(np.arange(0, n * k + 1, k, dtype=np.int32)), inner)
    n, w = values.shape
    return pa.ListArray.from_arrays(pa.array(np.arange(0, n * w + 1, w, dtype=np.int32)), pa.array(values.ravel()))


def reducers_to_table(geometry, start_index: int = 0, sample_index=None, serials=None) -> pa.Table:
    """Samples rows (file schema, no run_id) of reducers of any kind — one disk (``ReducerGeometry``:
    N = 1, the ideal output) or assemblies (``AssemblyGeometry``) — in the one layout: one row per
    reducer, the pin ring per pin, each disk per disk (``disks`` = N), the output per output pin and
    hole (null: ideal). THE converter of samples (its inverse :func:`table_to_reducers`).

    ``sample_index`` defaults to ``start_index .. start_index + n - 1``; ``serials`` to null.
    """
    g = geometry if is_assemblies(geometry) else AssemblyGeometry.of_single_disk(geometry)
    n = g.n
    schema = file_schema("samples")
    idx = np.arange(start_index, start_index + n, dtype=np.int64) if sample_index is None \
        else np.asarray(sample_index, dtype=np.int64)
    cols = {
        "sample_index": pa.array(idx),
        "serial": pa.nulls(n, pa.string()) if serials is None else pa.array(list(serials), pa.string()),
        "nc": pa.array(np.full(n, g.nc, dtype=np.int32)),
        **{GEOMETRY_COLUMNS[f]: _lists(getattr(g, f)) for f in PER_PIN_FIELDS},
        "disks": pa.array(np.full(n, g.disks, dtype=np.int32)),
    }
    for f in PER_DISK_FIELDS + NESTED_FIELDS + OUTPUT_PIN_FIELDS:
        v = getattr(g, f)
        cols[ASSEMBLY_COLUMNS[f]] = pa.nulls(n, schema.field(ASSEMBLY_COLUMNS[f]).type) if v is None else _lists(v)
    return pa.Table.from_pydict(cols, schema=schema)


def geometry_to_table(geometry: ReducerGeometry, start_index: int = 0, sample_index=None,
                      serials=None) -> pa.Table:
    """Samples rows of one-disk reducers: :func:`reducers_to_table` (kept for its callers)."""
    return reducers_to_table(geometry, start_index, sample_index, serials)


def _array(table: pa.Table, name: str, shape: tuple, what: str = "") -> np.ndarray:
    """The list (of lists) column ``name`` as an array of ``shape``; a null or a wrong length names the
    row (its sample_index) and the column."""
    col = table.column(name).combine_chunks()
    if col.null_count:
        i = pc.index(pc.is_null(col), True).as_py()
        raise LakeError(f"samples.{name}: null at row {i} (sample_index {table.column('sample_index')[i].as_py()})")
    flat, width = col, 1
    for size in shape[1:]:
        lengths = pc.list_value_length(flat).to_numpy(zero_copy_only=False)
        bad = np.flatnonzero(lengths != size)
        if bad.size:
            i = int(bad[0]) // width
            raise LakeError(f"samples.{name}: row {i} (sample_index {table.column('sample_index')[i].as_py()}) has "
                            f"{lengths[bad[0]]} entries, expected {size}{f' ({what})' if what else ''}")
        flat, width = pc.list_flatten(flat), width * size
    values = flat.to_numpy(zero_copy_only=False)
    return np.ascontiguousarray(values.reshape(shape), dtype=float)


def _one(table: pa.Table, name: str) -> int:
    values = pc.unique(table.column(name)).to_pylist()
    if len(values) != 1 or values[0] is None:
        what = "design" if name == "nc" else "disk count"
        raise LakeError(f"samples.{name}: one {what} per batch expected, got {name} values {values}")
    return int(values[0])


def _ring(table: pa.Table, nc: int) -> dict:
    return {f: _array(table, GEOMETRY_COLUMNS[f], (table.num_rows, nc + 1), "one per pin, np = nc + 1")
            for f in PER_PIN_FIELDS}


def is_assembly_table(table: pa.Table) -> bool:
    """Whether the samples rows are assemblies (N > 1 disks or output pins), not one disk with the ideal output."""
    table = upgrade_samples(table)
    if not table.num_rows:
        return False
    disks = pc.max(table.column("disks")).as_py()
    return bool(disks and disks > 1) or table.column("output_pin_x_mm").null_count < table.num_rows


def table_to_assembly(table) -> AssemblyGeometry:
    """AssemblyGeometry of samples rows (one design and disk count per batch; a single disk: N = 1)."""
    if not isinstance(table, pa.Table):
        table = table.to_arrow()
    table = upgrade_samples(table)
    nc, N, n = _one(table, "nc"), _one(table, "disks"), table.num_rows
    arrays = _ring(table, nc)
    for f in PER_DISK_FIELDS:
        arrays[f] = _array(table, ASSEMBLY_COLUMNS[f], (n, N), "one per disk")
    arrays["tooth_angle_rad"] = _array(table, ASSEMBLY_COLUMNS["tooth_angle_rad"], (n, N, nc), "per disk, one per tooth")
    if table.column("output_pin_x_mm").null_count < n:
        nw = len(table.column("output_pin_x_mm")[0])
        for f in OUTPUT_PIN_FIELDS:
            arrays[f] = _array(table, ASSEMBLY_COLUMNS[f], (n, nw), "one per output pin")
        for f in ("hole_x_mm", "hole_y_mm", "hole_radius_mm"):
            arrays[f] = _array(table, ASSEMBLY_COLUMNS[f], (n, N, nw), "per disk, one per hole")
    return AssemblyGeometry(nc=nc, disks=N, **arrays)


def table_to_geometry(table) -> ReducerGeometry:
    """ReducerGeometry of the samples rows in ``table`` (pyarrow Table or polars DataFrame): each
    reducer's disk 1 on its pin ring (the reducer itself for one disk with the ideal output)."""
    if not isinstance(table, pa.Table):
        table = table.to_arrow()
    table = upgrade_samples(table)
    nc, n = _one(table, "nc"), table.num_rows
    arrays = _ring(table, nc)
    first = pc.list_element  # disk 1 of each per-disk list
    for f in PER_REDUCER_FIELDS:
        col = table.column(ASSEMBLY_COLUMNS[f]).combine_chunks()
        _lengths_at_least_one(table, ASSEMBLY_COLUMNS[f], col)
        arrays[f] = np.ascontiguousarray(first(col, 0).to_numpy(zero_copy_only=False), dtype=float)
    teeth = table.column(ASSEMBLY_COLUMNS["tooth_angle_rad"]).combine_chunks()
    _lengths_at_least_one(table, ASSEMBLY_COLUMNS["tooth_angle_rad"], teeth)
    arrays["tooth_angle_rad"] = _array(pa.table({"sample_index": table.column("sample_index"),
                                                 "tooth_angle_rad": first(teeth, 0)}), "tooth_angle_rad", (n, nc),
                                       "one per tooth")
    return ReducerGeometry(nc=nc, **arrays)


def _lengths_at_least_one(table: pa.Table, name: str, col) -> None:
    if col.null_count:
        i = pc.index(pc.is_null(col), True).as_py()
        raise LakeError(f"samples.{name}: null at row {i} (sample_index {table.column('sample_index')[i].as_py()})")
    lengths = pc.list_value_length(col).to_numpy(zero_copy_only=False)
    bad = np.flatnonzero(lengths < 1)
    if bad.size:
        i = int(bad[0])
        raise LakeError(f"samples.{name}: row {i} (sample_index {table.column('sample_index')[i].as_py()}) has no "
                        "entry (one per disk expected)")


def table_to_reducers(table):
    """The samples rows as the engine's geometry of their kind (THE reader of samples, any lake): an
    ``AssemblyGeometry`` of assemblies, else the one-disk ``ReducerGeometry`` (one design per batch)."""
    if not isinstance(table, pa.Table):
        table = table.to_arrow()
    table = upgrade_samples(table)
    return table_to_assembly(table) if is_assembly_table(table) else table_to_geometry(table)


def results_to_table(out: dict, *, sample_run_id: str, sample_index, serial, solver: str,
                     start_deg: float, stop_deg: float, step_deg: float,
                     ke_limit_arcsec: float | None, backlash_limit_arcsec: float | None,
                     maxima_method: str | None = None) -> pa.Table:
    """Results rows (file schema) from ``engine.batch.evaluate`` output; NaN maxima become null.

    Failure columns: :func:`pipelines.model.failure.is_failure` against each limit (null: no limit).
    """
    n = len(out["max_ke_arcsec"])
    interfering = np.asarray(out["is_interfering"], dtype=bool)
    binding = out.get("is_binding")  # assemblies only (engine.assembly_batch); None: one disk

    def maybe_null(x):
        x = np.asarray(x, dtype=float)
        return pa.array(x, mask=np.isnan(x))

    def failure(values, limit):
        if limit is None:
            return pa.nulls(n, pa.bool_())
        return pa.array(is_failure(interfering, values, limit, is_binding=False if binding is None else binding))

    def constant(v, type_):
        return pa.nulls(n, type_) if v is None else pa.array(np.full(n, v), type_)

    cols = {
        "sample_run_id": pa.array([sample_run_id] * n, pa.string()),
        "sample_index": pa.array(np.asarray(sample_index, dtype=np.int64)),
        "serial": serial if isinstance(serial, (pa.Array, pa.ChunkedArray)) else pa.array(serial, pa.string()),
        "max_ke_arcsec": maybe_null(out["max_ke_arcsec"]),
        "max_backlash_arcsec": maybe_null(out["max_backlash_arcsec"]),
        "is_interfering": pa.array(interfering),
        "n_interfering_angles": pa.array(np.asarray(out["n_interfering_angles"], dtype=np.int32)),
        "min_clearance_mm": pa.array(np.asarray(out["min_clearance_mm"], dtype=float)),
        "solver": pa.array([solver] * n, pa.string()),
        "start_deg": constant(float(start_deg), pa.float64()),
        "stop_deg": constant(float(stop_deg), pa.float64()),
        "step_deg": constant(float(step_deg), pa.float64()),
        "ke_limit_arcsec": constant(ke_limit_arcsec, pa.float64()),
        "backlash_limit_arcsec": constant(backlash_limit_arcsec, pa.float64()),
        "is_ke_failure": failure(out["max_ke_arcsec"], ke_limit_arcsec),
        "is_backlash_failure": failure(out["max_backlash_arcsec"], backlash_limit_arcsec),
        "is_binding": pa.nulls(n, pa.bool_()) if binding is None else pa.array(np.asarray(binding, dtype=bool)),
        "max_binding_overlap_arcsec": maybe_null(out.get("max_binding_overlap_arcsec", np.full(n, np.nan))),
        "maxima_method": (pa.array(list(maxima_method), pa.string()) if isinstance(maxima_method, (list, np.ndarray))
                          else constant(maxima_method, pa.string())),
        **_loaded_columns(out, n),
    }
    return pa.Table.from_pydict(cols, schema=file_schema("results"))


def _loaded_columns(out: dict, n: int) -> dict:
    """The loaded summary columns of results (``engine.loaded.geometry_loaded_summaries`` keys in ``out``,
    plus ``loaded_maxima_method``); all null when the evaluation had no ``[loaded]``."""
    if "max_lost_motion_arcmin" not in out:
        return {c: pa.nulls(n, file_schema("results").field(c).type) for c in LOADED_RESULT_COLUMNS}

    def f64(key):
        x = np.asarray(out[key], dtype=float)
        return pa.array(x, mask=np.isnan(x))

    return {"max_lost_motion_arcmin": f64("max_lost_motion_arcmin"),
            "min_rigidity_Nm_per_arcmin": f64("min_rigidity_Nm_per_arcmin"),
            "max_hertz_pressure_MPa": f64("max_hertz_pressure_MPa"),
            "max_contact_force_N": f64("max_contact_force_N"),
            "min_loaded_pins": pa.array(np.asarray(out["min_loaded_pins"], dtype=np.int32)),
            "is_preloaded": pa.array(np.asarray(out["is_preloaded"], dtype=bool)),
            "preload_N": f64("preload_N"),
            "n_loaded_unsolved_angles": pa.array(np.asarray(out["n_unsolved_angles"], dtype=np.int32)),
            "loaded_maxima_method": pa.array([str(out["loaded_maxima_method"])] * n, pa.string())}


def design_to_table(design: Design, modification: Modification, tolerances=None,
                    ke_limit_arcsec: float | None = None, backlash_limit_arcsec: float | None = None) -> pa.Table:
    """The one designs row (file schema) of a run; ``tolerances`` (sampling.Tolerances) or None."""
    tz = tolerances.as_dict() if tolerances is not None else {}
    row = {
        "nc": [design.nc], "np": [design.np], "Rp_mm": [design.Rp], "Rrp_mm": [design.Rrp], "e_mm": [design.e],
        "dRp_mm": [modification.dRp], "dRrp_mm": [modification.dRrp],
        **{f"tz_{k}_mm": [tz.get(k)] for k in TOLERANCE_NAMES},
        "ke_limit_arcsec": [ke_limit_arcsec], "backlash_limit_arcsec": [backlash_limit_arcsec],
    }
    return pa.Table.from_pydict(row, schema=file_schema("designs"))
