"""Engine geometry and results <-> lake tables (samples, results, designs)."""
from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from engine.geometry import Design, Modification, ReducerGeometry

from ..model.failure import is_failure
from ..model.sampling import TOLERANCE_NAMES
from .schema import ASSEMBLY_COLUMNS, GEOMETRY_COLUMNS, LOADED_RESULT_COLUMNS, file_schema
from .store import LakeError

#: ReducerGeometry fields stored as list columns (one entry per pin) and as one value per reducer
PER_PIN_FIELDS = ("pin_x_mm", "pin_y_mm", "pin_radius_mm")
PER_REDUCER_FIELDS = ("profile_Rg_mm", "profile_rg_mm", "profile_eg_mm", "crank_eccentricity_mm")
PER_PIN_COLUMNS = tuple(GEOMETRY_COLUMNS[f] for f in PER_PIN_FIELDS)
PER_REDUCER_COLUMNS = tuple(GEOMETRY_COLUMNS[f] for f in PER_REDUCER_FIELDS)
SAMPLE_COLUMNS = ("sample_index", "serial", "nc", *PER_PIN_COLUMNS, *PER_REDUCER_COLUMNS,
                  GEOMETRY_COLUMNS["tooth_angle_rad"])


def null_assembly_columns(n: int) -> dict[str, pa.Array]:
    """The assembly columns of ``n`` single-disk, ideal-output samples rows (all null)."""
    schema = file_schema("samples")
    return {c: pa.nulls(n, schema.field(c).type) for c in ("disks", *ASSEMBLY_COLUMNS.values())}


def _list_column(values: np.ndarray) -> pa.ListArray:
    n, width = values.shape
    offsets = pa.array(np.arange(0, n * width + 1, width, dtype=np.int32))
    return pa.ListArray.from_arrays(offsets, pa.array(np.ascontiguousarray(values, dtype=float).ravel()))


def geometry_to_table(geometry: ReducerGeometry, start_index: int = 0, sample_index=None,
                      serials=None) -> pa.Table:
    """Samples rows (file schema, no run_id) of ``geometry``: one row per reducer, per-pin lists.

    ``sample_index`` defaults to ``start_index .. start_index + n - 1``; ``serials`` to null.
    """
    g = geometry
    n = g.n
    idx = np.arange(start_index, start_index + n, dtype=np.int64) if sample_index is None \
        else np.asarray(sample_index, dtype=np.int64)
    cols = {
        "sample_index": pa.array(idx),
        "serial": pa.nulls(n, pa.string()) if serials is None else pa.array(list(serials), pa.string()),
        "nc": pa.array(np.full(n, g.nc, dtype=np.int32)),
    }
    for name in PER_PIN_FIELDS:
        cols[GEOMETRY_COLUMNS[name]] = _list_column(getattr(g, name))
    for name in PER_REDUCER_FIELDS:
        cols[GEOMETRY_COLUMNS[name]] = pa.array(np.asarray(getattr(g, name), dtype=float))
    cols["tooth_angle_rad"] = _list_column(g.tooth_angle_rad)
    cols.update(null_assembly_columns(n))
    return pa.Table.from_pydict(cols, schema=file_schema("samples"))


def _matrix(table: pa.Table, name: str, width: int, what: str) -> np.ndarray:
    col = table.column(name).combine_chunks()
    if col.null_count:
        raise LakeError(f"samples.{name}: null list at row {pc.index(pc.is_null(col), True).as_py()}")
    lengths = pc.list_value_length(col).to_numpy(zero_copy_only=False)
    bad = np.flatnonzero(lengths != width)
    if bad.size:
        i = int(bad[0])
        raise LakeError(f"samples.{name}: row {i} (sample_index "
                        f"{table.column('sample_index')[i].as_py()}) has {lengths[i]} entries, expected {width} ({what})")
    flat = pc.list_flatten(col).to_numpy(zero_copy_only=False)
    return np.ascontiguousarray(flat.reshape(len(col), width), dtype=float)


def table_to_geometry(table) -> ReducerGeometry:
    """ReducerGeometry of the samples rows in ``table`` (pyarrow Table or polars DataFrame)."""
    if not isinstance(table, pa.Table):
        table = table.to_arrow()
    nc_values = pc.unique(table.column("nc")).to_pylist()
    if len(nc_values) != 1:
        raise LakeError(f"samples.nc: one design per batch expected, got nc values {sorted(nc_values)}")
    nc = int(nc_values[0])
    arrays = {name: _matrix(table, GEOMETRY_COLUMNS[name], nc + 1, "one per pin, np = nc + 1")
              for name in PER_PIN_FIELDS}
    for name in PER_REDUCER_FIELDS:
        arrays[name] = np.ascontiguousarray(table.column(GEOMETRY_COLUMNS[name]).to_numpy(), dtype=float)
    arrays["tooth_angle_rad"] = _matrix(table, "tooth_angle_rad", nc, "one per tooth")
    return ReducerGeometry(nc=nc, **arrays)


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
