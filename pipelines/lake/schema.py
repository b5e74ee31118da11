"""Explicit pyarrow schemas of every lake table, enforced on every write (PUDL-style).

Conventions
-----------
* Column names carry their unit (``_mm``, ``_deg``, ``_rad``, ``_arcsec``); booleans are ``is_``.
* Per-pin and per-tooth values are **list columns** in one row per reducer (``pin_x_mm[i]`` is
  pin i + 1, pin 1 first; ``tooth_angle_rad[k]`` is tooth k). Only ``inspections`` is long
  (one row per measured value), because measured parts have heterogeneous features.
* Every table is hive partitioned on ``run_id``: the column is declared here but is *not* stored
  in the parquet files; it comes from the directory ``runs/run_id=<id>/`` (see ``store.py``).

Tables (``TABLES``)
-------------------
``runs``         the manifest: one row per committed run.
``designs``      one row per run: nominal design, modification, tolerance zones, limits.
``samples``      one row per reducer: its physical part dimensions (engine ``ReducerGeometry``).
``results``      one row per evaluated reducer: max KE, max backlash, interference, failures.
``inspections``  long table of raw measured part features, as ingested (one row per value).
``assemblies``   which measured parts make each reducer (one row per part in a reducer).

Other modules may add tables with :func:`register_table` (without editing this file).
"""
from __future__ import annotations

import pyarrow as pa

PARTITION_COLUMN = "run_id"

_f64 = pa.float64()
_list_f64 = pa.list_(pa.float64())
_ts = pa.timestamp("us", tz="UTC")


def _field(name: str, type_: pa.DataType, nullable: bool, doc: str) -> pa.Field:
    return pa.field(name, type_, nullable=nullable, metadata={"doc": doc})


RUNS = pa.schema([
    _field("run_id", pa.string(), False, "unique, readable run id: <kind>-<UTC yyyymmddTHHMMSS>-<hash>"),
    _field("kind", pa.string(), False, "what produced the run: sample, evaluate, ingest, optimise, ..."),
    _field("status", pa.string(), False, "committed (only committed runs are in the lake)"),
    _field("created_at_utc", _ts, False, "when the run was started"),
    _field("committed_at_utc", _ts, False, "when the run was committed (renamed into place)"),
    _field("seed", pa.int64(), True, "random seed of the run; null if nothing random"),
    _field("parameters_json", pa.string(), False, "every parameter of the run as canonical JSON"),
    _field("code_version", pa.string(), False, "git describe of the code (else the package version)"),
    _field("tables_json", pa.string(), False, "JSON object: table name -> rows written"),
])

DESIGNS = pa.schema([
    _field("run_id", pa.string(), False, "run"),
    _field("nc", pa.int32(), False, "disk teeth"),
    _field("np", pa.int32(), False, "pins, nc + 1"),
    _field("Rp_mm", _f64, False, "pin-circle radius"),
    _field("Rrp_mm", _f64, False, "pin radius"),
    _field("e_mm", _f64, False, "crank eccentricity"),
    _field("dRp_mm", _f64, False, "pin-circle profile modification"),
    _field("dRrp_mm", _f64, False, "equidistant profile modification"),
    _field("tz_A_Rrp_mm", _f64, True, "tolerance zone of the pin radius error (null if measured)"),
    _field("tz_A_Rp_mm", _f64, True, "tolerance zone of the pin radial position error"),
    _field("tz_Re_mm", _f64, True, "tolerance zone of the pin-hole position degree"),
    _field("tz_D_A_mm", _f64, True, "tolerance zone of the profile-form error"),
    _field("tz_Fp_mm", _f64, True, "tolerance zone of the cumulative pitch error"),
    _field("tz_A_A_mm", _f64, True, "tolerance zone of the crank eccentricity error"),
    _field("ke_limit_arcsec", _f64, True, "max KE limit"),
    _field("backlash_limit_arcsec", _f64, True, "max backlash limit"),
])

SAMPLES = pa.schema([
    _field("run_id", pa.string(), False, "run that holds the samples"),
    _field("sample_index", pa.int64(), False, "reducer index in the run, 0-based (Monte Carlo draw index)"),
    _field("serial", pa.string(), True, "reducer serial number (inspected assemblies); null for Monte Carlo"),
    _field("nc", pa.int32(), False, "disk teeth"),
    _field("pin_x_mm", _list_f64, False, "pin centre x, fixed frame, np entries, pin 1 first"),
    _field("pin_y_mm", _list_f64, False, "pin centre y, fixed frame, np entries"),
    _field("pin_radius_mm", _list_f64, False, "pin radii, np entries"),
    _field("profile_Rg_mm", _f64, False, "generating pin-circle radius of the profile, Rp + dRp"),
    _field("profile_rg_mm", _f64, False, "generating pin radius of the profile, Rrp + dRrp"),
    _field("profile_eg_mm", _f64, False, "generating eccentricity of the profile, e + D_A"),
    _field("crank_eccentricity_mm", _f64, False, "assembly eccentricity, e + A_A"),
    _field("tooth_angle_rad", _list_f64, False, "rigid rotation of each tooth, nc entries (pitch error)"),
])

RESULTS = pa.schema([
    _field("run_id", pa.string(), False, "run that computed the results (an evaluate run)"),
    _field("sample_run_id", pa.string(), False, "run that holds the evaluated samples"),
    _field("sample_index", pa.int64(), False, "samples.sample_index of the reducer"),
    _field("serial", pa.string(), True, "samples.serial of the reducer"),
    _field("max_ke_arcsec", _f64, True, "peak-to-peak KE over non-interfering angles; null if all interfere"),
    _field("max_backlash_arcsec", _f64, True, "largest backlash over non-interfering angles; null if all interfere"),
    _field("is_interfering", pa.bool_(), False, "some input angle interferes (a failure, DESIGN.md §5)"),
    _field("n_interfering_angles", pa.int32(), False, "interfering input angles"),
    _field("min_clearance_mm", _f64, False, "smallest signed pin clearance over the grid (< 0: overlap)"),
    _field("solver", pa.string(), False, "exact or tpdpm"),
    _field("start_deg", _f64, False, "first input angle"),
    _field("stop_deg", _f64, False, "last input angle (inclusive)"),
    _field("step_deg", _f64, False, "input step"),
    _field("ke_limit_arcsec", _f64, True, "KE limit used for is_ke_failure"),
    _field("backlash_limit_arcsec", _f64, True, "backlash limit used for is_backlash_failure"),
    _field("is_ke_failure", pa.bool_(), True, "is_interfering or max_ke_arcsec > ke_limit_arcsec; null if no limit"),
    _field("is_backlash_failure", pa.bool_(), True, "is_interfering or max_backlash_arcsec > limit; null if no limit"),
])

INSPECTIONS = pa.schema([
    _field("run_id", pa.string(), False, "ingest run"),
    _field("part_kind", pa.string(), False, "ring | pin | disk | crank (or another part kind)"),
    _field("part_serial", pa.string(), False, "serial number of the measured part"),
    _field("feature", pa.string(), False, "measured feature, e.g. hole_x, hole_y, pin_diameter, "
           "profile_form_deviation, cumulative_pitch_deviation, eccentricity"),
    _field("feature_index", pa.int32(), True, "1-based position of the feature on the part (hole/pin/tooth); null if one"),
    _field("value", _f64, False, "measured value in the canonical unit of `unit`"),
    _field("unit", pa.string(), False, "unit of value after conversion: mm or deg"),
    _field("nominal", _f64, True, "nominal value, same unit, if the file states one"),
    _field("measured_at_utc", _ts, True, "measurement time, if known"),
    _field("source_file", pa.string(), False, "file the value was read from"),
    _field("source_line", pa.int64(), True, "1-based line (or row) of the value in the file"),
    _field("source_sha256", pa.string(), False, "sha256 of the source file (makes re-ingest a no-op)"),
])

ASSEMBLIES = pa.schema([
    _field("run_id", pa.string(), False, "ingest run"),
    _field("serial", pa.string(), False, "reducer serial number (samples.serial)"),
    _field("sample_index", pa.int64(), False, "samples.sample_index of the reducer in this run"),
    _field("part_kind", pa.string(), False, "ring | pin | disk | crank"),
    _field("part_serial", pa.string(), False, "inspections.part_serial"),
    _field("position", pa.int32(), True, "1-based slot of the part (pin number); null for single parts"),
])

TABLES: dict[str, pa.Schema] = {
    "runs": RUNS,
    "designs": DESIGNS,
    "samples": SAMPLES,
    "results": RESULTS,
    "inspections": INSPECTIONS,
    "assemblies": ASSEMBLIES,
}


def register_table(name: str, schema: pa.Schema) -> None:
    """Add a table (schema with a non-null ``run_id`` string first); re-registering must match."""
    if not name.isidentifier():
        raise ValueError(f"table name {name!r}: must be an identifier")
    if schema.names[:1] != [PARTITION_COLUMN] or schema.field(PARTITION_COLUMN).type != pa.string():
        raise ValueError(f"table {name}: the first column must be run_id (string)")
    if name in TABLES and not TABLES[name].equals(schema):
        raise ValueError(f"table {name}: already registered with another schema")
    TABLES[name] = schema


def table_schema(name: str) -> pa.Schema:
    """Declared schema of ``name`` (including ``run_id``); unknown names are an error."""
    try:
        return TABLES[name]
    except KeyError:
        raise ValueError(f"unknown lake table {name!r}; tables: {', '.join(sorted(TABLES))}") from None


def file_schema(name: str) -> pa.Schema:
    """Schema of the parquet files of ``name``: the declared one without the partition column."""
    s = table_schema(name)
    return s.remove(s.get_field_index(PARTITION_COLUMN))
