"""Every lake table, declared in one place (PUDL-style): each column once, tables by column name.

Conventions
-----------
* Column names carry their unit (``_mm``, ``_deg``, ``_rad``, ``_arcsec``, ``_s``); booleans are ``is_``.
* Per-pin and per-tooth values are **list columns** in one row per reducer (``pin_x_mm[i]`` is
  pin i + 1, pin 1 first; ``tooth_angle_rad[k]`` is tooth k). Only ``inspections`` and
  ``sweep_points`` are long, because their rows are heterogeneous.
* Every table is hive partitioned on ``run_id``: the column is declared here but is *not* stored
  in the parquet files; it comes from the directory ``runs/run_id=<id>/`` (see ``store.py``).
* A table lists its columns by name; a trailing ``?`` marks a nullable column of that table.

Adding a table: add its columns to :data:`COLUMNS` (those not already there) and one entry to
:data:`TABLE_COLUMNS`. Adding a column: one :class:`Column` and its name in the tables that hold it.
"""
from __future__ import annotations

from dataclasses import dataclass

import pyarrow as pa

from pipelines.model.sampling import TOLERANCE_NAMES

PARTITION_COLUMN = "run_id"

_str, _f64, _i32, _i64, _bool = pa.string(), pa.float64(), pa.int32(), pa.int64(), pa.bool_()
_list_f64 = pa.list_(pa.float64())
_list2_f64 = pa.list_(_list_f64)
_ts = pa.timestamp("us", tz="UTC")


@dataclass(frozen=True)
class Column:
    """One lake column: name, arrow type, unit ("" if none) and what it holds."""

    name: str
    type: pa.DataType
    unit: str
    doc: str

    def field(self, nullable: bool) -> pa.Field:
        return pa.field(self.name, self.type, nullable=nullable, metadata={"doc": self.doc})


_ZONE_DOCS = {n: f"tolerance zone of the {n} error (null where not known)" for n in TOLERANCE_NAMES}
TZ_COLUMNS = tuple(f"tz_{n}_mm" for n in TOLERANCE_NAMES)

_COLUMNS = [
    # identity and provenance
    Column("run_id", _str, "", "run that holds the row (runs: <kind>-<UTC yyyymmddTHHMMSS>-<hash>)"),
    Column("kind", _str, "", "what produced the run: sample, evaluate, ingest, optimize, ..."),
    Column("status", _str, "", "runs: committed; nightly_stages: ran | skipped (inputs unchanged) | failed"),
    Column("created_at_utc", _ts, "", "when the run was started"),
    Column("committed_at_utc", _ts, "", "when the run was committed (renamed into place)"),
    Column("seed", _i64, "", "random seed (of the run, or of the verification's fresh draws)"),
    Column("parameters_json", _str, "", "every parameter of the run as canonical JSON"),
    Column("code_version", _str, "", "git describe of the code (else the package version)"),
    Column("tables_json", _str, "", "JSON object: table name -> rows written"),
    Column("sample_run_id", _str, "", "run that holds the evaluated samples"),
    Column("results_run_id", _str, "", "run holding the results of the samples"),
    Column("source_run_id", _str, "", "Monte Carlo (or ingest) run whose samples were analysed"),
    Column("optimize_run_id", _str, "", "optimize run whose optimum is verified"),
    Column("output_run_id", _str, "", "lake run the stage wrote or reused"),
    # design
    Column("nc", _i32, "", "disk teeth"),
    Column("np", _i32, "", "pins, nc + 1"),
    Column("Rp_mm", _f64, "mm", "pin-circle radius"),
    Column("Rrp_mm", _f64, "mm", "pin radius"),
    Column("e_mm", _f64, "mm", "crank eccentricity"),
    Column("dRp_mm", _f64, "mm", "pin-circle profile modification"),
    Column("dRrp_mm", _f64, "mm", "equidistant profile modification"),
    *[Column(c, _f64, "mm", _ZONE_DOCS[n]) for c, n in zip(TZ_COLUMNS, TOLERANCE_NAMES)],
    Column("ke_limit_arcsec", _f64, "arcsec", "max KE limit (of is_ke_failure)"),
    Column("backlash_limit_arcsec", _f64, "arcsec", "max backlash limit (of is_backlash_failure)"),
    # samples
    Column("sample_index", _i64, "", "reducer index in its samples run, 0-based (Monte Carlo draw index)"),
    Column("serial", _str, "", "reducer serial number (inspected assemblies); null for Monte Carlo"),
    Column("pin_x_mm", _list_f64, "mm", "pin centre x, fixed frame, np entries, pin 1 first"),
    Column("pin_y_mm", _list_f64, "mm", "pin centre y, fixed frame, np entries"),
    Column("pin_radius_mm", _list_f64, "mm", "pin radii, np entries"),
    Column("profile_generating_radius_mm", _f64, "mm", "pin-circle radius the disk profile was generated with, "
           "Rg = Rp + dRp"),
    Column("profile_generating_pin_radius_mm", _f64, "mm", "pin radius the disk profile was generated with, "
           "rg = Rrp + dRrp"),
    Column("profile_generating_eccentricity_mm", _f64, "mm", "eccentricity the disk profile was generated with, "
           "eg = e + D_A"),
    Column("crank_eccentricity_mm", _f64, "mm", "assembly eccentricity, e + A_A"),
    Column("tooth_angle_rad", _list_f64, "rad", "rigid rotation of each tooth, nc entries (pitch error)"),
    # samples of assemblies (docs/assemblies.md): null for one disk with the ideal output
    Column("disks", _i32, "", "disks N of the reducer, 1 for the single disk (the disk_* lists have N entries; "
           "null only in lakes written before, where a single disk's columns were scalars)"),
    Column("disk_profile_generating_radius_mm", _list_f64, "mm", "Rg of each disk, N entries, disk 1 first"),
    Column("disk_profile_generating_pin_radius_mm", _list_f64, "mm", "rg of each disk, N entries"),
    Column("disk_profile_generating_eccentricity_mm", _list_f64, "mm", "eg = e + D_A of each disk, N entries"),
    Column("disk_crank_eccentricity_mm", _list_f64, "mm", "ea = e + A_A of each disk's eccentric, N entries"),
    Column("disk_tooth_angle_rad", _list2_f64, "rad", "tooth rotations of each disk, N lists of nc"),
    Column("disk_crank_offset_rad", _list_f64, "rad", "eccentric of disk d ahead of the crank, 2π(d−1)/N + ε_d"),
    Column("disk_output_shift_rad", _list_f64, "rad", "disk d's interval in output coordinates, ε_d/nc"),
    Column("output_pin_x_mm", _list_f64, "mm", "output pin centre x, flange frame, nw entries (null: ideal output)"),
    Column("output_pin_y_mm", _list_f64, "mm", "output pin centre y, flange frame, nw entries"),
    Column("output_pin_radius_mm", _list_f64, "mm", "output pin radii, nw entries"),
    Column("hole_x_mm", _list2_f64, "mm", "hole centre x of each disk (disk frame), N lists of nw"),
    Column("hole_y_mm", _list2_f64, "mm", "hole centre y of each disk (disk frame), N lists of nw"),
    Column("hole_radius_mm", _list2_f64, "mm", "hole radii of each disk, N lists of nw"),
    # results
    Column("max_ke_arcsec", _f64, "arcsec", "peak-to-peak KE over non-interfering angles; null if all interfere"),
    Column("max_backlash_arcsec", _f64, "arcsec", "largest backlash over non-interfering angles; null if all interfere"),
    Column("is_interfering", _bool, "", "some input angle interferes (a failure, DESIGN.md §5)"),
    Column("n_interfering_angles", _i32, "", "interfering input angles"),
    Column("min_clearance_mm", _f64, "mm", "smallest signed pin clearance over the grid (< 0: overlap)"),
    Column("solver", _str, "", "exact or tpdpm"),
    Column("start_deg", _f64, "deg", "first input angle"),
    Column("stop_deg", _f64, "deg", "last input angle (inclusive)"),
    Column("step_deg", _f64, "deg", "input step"),
    Column("is_ke_failure", _bool, "", "is_interfering or is_binding or max_ke_arcsec > ke_limit_arcsec; "
           "null if no limit"),
    Column("is_backlash_failure", _bool, "", "is_interfering or is_binding or max_backlash_arcsec > limit; "
           "null if no limit"),
    Column("is_binding", _bool, "", "the disks preload each other at some angle (a failure of both limits); "
           "null for one disk"),
    Column("max_binding_overlap_arcsec", _f64, "arcsec", "largest lag − lead where the disks bind; null if none"),
    # the loaded analysis of an evaluation with [loaded] (docs/loaded.md); null without one (and in older lakes)
    Column("max_lost_motion_arcmin", _f64, "arcmin", "largest lost motion θ(−x·T_r) − θ(+x·T_r) over the loaded "
           "grid (loaded_maxima_method); null if no angle solved"),
    Column("min_rigidity_Nm_per_arcmin", _f64, "N·m/arcmin", "smallest torsional rigidity K = (K₊ + K₋)/2 over the "
           "loaded grid; null if no angle solved"),
    Column("max_hertz_pressure_MPa", _f64, "MPa", "largest Hertz pressure p0 of any pin at ±T_r over the loaded grid"),
    Column("max_contact_force_N", _f64, "N", "largest pin contact force at ±T_r over the loaded grid"),
    Column("min_loaded_pins", _i32, "", "fewest pins with F > 0 at ±T_r (all disks) over the loaded grid; "
           "-1 if no angle solved"),
    Column("is_preloaded", _bool, "", "some pin carries load at T = 0 at some loaded grid angle"),
    Column("preload_N", _f64, "N", "largest pin force at T = 0 over the loaded grid (0: free)"),
    Column("n_loaded_unsolved_angles", _i32, "", "loaded grid angles where a torque level was not solved "
           "(a reducer with one fails every loaded mode)"),
    Column("loaded_maxima_method", _str, "", "how the loaded extrema were obtained: grid <step>° (the [loaded] "
           "step_deg grid over the evaluation's range)"),
    # inspections and assemblies
    Column("part_kind", _str, "", "ring | pin | disk | crank (or another part kind)"),
    Column("part_serial", _str, "", "serial number of the measured part"),
    Column("feature", _str, "", "measured feature, e.g. hole_x, hole_y, pin_diameter, "
           "profile_form_deviation, cumulative_pitch_deviation, eccentricity"),
    Column("feature_index", _i32, "", "1-based position of the feature on the part (hole/pin/tooth); null if one"),
    Column("value", _f64, "", "measured or swept value, in the unit of `unit`"),
    Column("unit", _str, "", "unit of value: mm or deg"),
    Column("nominal", _f64, "", "nominal value, same unit, if the file states one"),
    Column("measured_at_utc", _ts, "", "measurement time, if known"),
    Column("source_file", _str, "", "file the value was read from"),
    Column("source_line", _i64, "", "1-based line (or row) of the value in the file"),
    Column("source_sha256", _str, "", "sha256 of the source file (makes re-ingest a no-op)"),
    Column("position", _i32, "", "1-based slot of the part (pin number); null for single parts"),
    # measured disk profile traces (docs/measured-profiles.md)
    Column("disk_serial", _str, "", "serial number of the measured disk"),
    Column("tooth", _i32, "", "1-based tooth of the disk (tooth 1 from the valley on +x, along increasing φ)"),
    Column("point", _i32, "", "1-based point of the tooth's trace, in order along increasing φ"),
    Column("x_mm", _f64, "mm", "point of the trace in the disk frame (origin on the bore centre)"),
    Column("y_mm", _f64, "mm", "point of the trace in the disk frame (origin on the bore centre)"),
    # registration of each trace on the nominal profile (engine/registration.py)
    Column("form_pv_mm", _f64, "mm", "residual form deviation of the tooth after registration, peak-to-valley"),
    Column("form_rms_mm", _f64, "mm", "residual form deviation of the tooth after registration, RMS"),
    Column("pitch_deviation_mm", _f64, "mm", "registered pitch deviation of the tooth, (Rp − Rrp)·θ_k (Eq. 3.2)"),
    Column("registered_D_A_mm", _f64, "mm", "registered profile form deviation of the disk, eg − e"),
    Column("centre_x_mm", _f64, "mm", "registered centre of the trace's profile in the disk frame (bore offset), x"),
    Column("centre_y_mm", _f64, "mm", "registered centre of the trace's profile in the disk frame (bore offset), y"),
    # end-of-line tests of assembled reducers (pipelines/jobs/eol.py)
    Column("measured_max_ke_arcsec", _f64, "arcsec", "transmission error peak-to-peak measured on the test rig"),
    Column("measured_max_backlash_arcsec", _f64, "arcsec", "lost motion or backlash measured on the test rig"),
    Column("test_rig", _str, "", "test rig that measured the reducer"),
    Column("tested_at_utc", _ts, "", "when the reducer was tested"),
    Column("profile_model", _str, "", "disk profile a result was computed on: parametric (eg, tooth angles) "
                                      "or measured (the disk's trace)"),
    # sensitivity
    Column("sweep_name", _str, "", "sweep identifier, e.g. pin_radius, position_degree_1"),
    Column("sweep_title", _str, "", "what the sweep varies, with its thesis table"),
    Column("axis", _i32, "", "1 or 2: the sweep axis the target belongs to"),
    Column("axis_name", _str, "", "axis label, e.g. 'angle step'"),
    Column("step_index", _i32, "", "0-based position of the point along the axis"),
    Column("parameter", _str, "", "swept parameter (pipelines/jobs/sensitivity/parameters.py)"),
    Column("target", _str, "", "parameter with its pins, e.g. 'Re_theta_deg[pin 1]'"),
    Column("pins", pa.list_(pa.int32()), "", "1-based pins the parameter was set on; null if per reducer"),
    Column("base_value", _f64, "", "value of the parameter in the base case (null if it differs by pin)"),
    Column("target_disks", pa.list_(pa.int32()), "", "1-based disks of an assembly the parameter was set on; "
           "null: every disk, or not per disk"),
    Column("one_disk_of", _str, "", "sweep of an assembly this one mirrors on disk 1 alone (null: not a twin)"),
    Column("response", _str, "", "max_ke_arcsec or max_backlash_arcsec"),
    Column("error", _str, "", "manufacturing error name, or 'interactions' (the rest)"),
    Column("description", _str, "", "what the error is and how it was recovered"),
    Column("share_of_variance", _f64, "", "fraction of Var(response) explained by the error alone"),
    Column("n_samples", _i64, "", "non-interfering samples used"),
    Column("n_interfering_excluded", _i64, "", "interfering samples left out (no max KE/BL)"),
    Column("response_std_arcsec", _f64, "arcsec", "standard deviation of the response over the samples"),
    Column("method", _str, "", "estimator (see pipelines/jobs/sensitivity/contribution.py)"),
    # optimisation
    Column("evaluation_index", _i64, "", "0-based order in which the driver asked for the point"),
    Column("design_vector", _list_f64, "", "x exactly as the driver gave it (variable order in the manifest)"),
    Column("objective_mm", _f64, "mm", "f = Σ w·TZ (maximised; the thesis prints −f)"),
    Column("merit", _f64, "", "value returned to the driver (−f, penalised or replaced when infeasible)"),
    Column("is_feasible", _bool, "", "N_fKE ≤ Pc·Ns and N_fBL ≤ Pc·Ns (exact even when counts are partial)"),
    Column("n_samples_evaluated", _i64, "", "Monte Carlo samples computed (at this point, or over the run)"),
    Column("is_count_partial", _bool, "", "the pass stopped early: n_* count only the evaluated samples"),
    Column("n_ke_failures", _i64, "", "KE failures (interference or max KE > limit)"),
    Column("n_backlash_failures", _i64, "", "backlash failures (interference or max backlash > limit)"),
    Column("n_interfering", _i64, "", "interfering samples"),
    Column("ke_failure_rate", _f64, "", "N_fKE/Ns (estimated as N/n when partial)"),
    Column("backlash_failure_rate", _f64, "", "N_fBL/Ns (estimated as N/n when partial)"),
    Column("ke_constraint", _f64, "", "g_KE = rate − Pc (≤ 0 feasible, Eq. 4.1)"),
    Column("backlash_constraint", _f64, "", "g_BL = rate − Pc (≤ 0 feasible, Eq. 4.2)"),
    Column("worst_max_ke_arcsec", _f64, "arcsec", "largest max KE among evaluated non-interfering samples"),
    Column("worst_max_backlash_arcsec", _f64, "arcsec", "largest max backlash among evaluated non-interfering samples"),
    Column("failed_sample_indices", pa.list_(pa.int64()), "", "sample indices of the failures found"),
    Column("seconds", _f64, "s", "wall time (of the Monte Carlo pass, or of the stage)"),
    Column("is_hot_start", _bool, "", "taken from the journal of an interrupted run, not recomputed now"),
    Column("problem_class", _i32, "", "1: fixed modification, 2: modification optimised"),
    Column("driver", _str, "", "DIRECT backend"),
    Column("best_evaluation_index", _i64, "", "optimize_evaluations row of the optimum; null if none feasible"),
    Column("samples", _i64, "", "Monte Carlo samples (Ns per evaluation, or of the verification)"),
    Column("n_evaluations", _i64, "", "evaluations done"),
    Column("n_feasible", _i64, "", "feasible evaluations"),
    Column("n_hot_start", _i64, "", "evaluations taken from an interrupted run's journal"),
    Column("compute_seconds", _f64, "s", "Σ seconds of all evaluations (including those of an interrupted process)"),
    Column("wall_seconds", _f64, "s", "wall time of the run"),
    Column("driver_message", _str, "", "why the driver stopped"),
    Column("maxima_method", _str, "", "how each maximum was obtained: refined (continuous input angle) or grid <step>°"),
    Column("decision", _str, "", "FEASIBLE or INFEASIBLE: each mode's one-sided Clopper–Pearson bound ≤ Pc"),
    Column("n_refined", _i64, "", "reducers whose maxima were refined (the rest were decided by proven bounds)"),
    Column("ke_failure_bound", _f64, "", "one-sided upper Clopper–Pearson bound of the KE failure rate"),
    Column("backlash_failure_bound", _f64, "", "one-sided upper Clopper–Pearson bound of the backlash failure rate"),
    Column("confidence", _f64, "", "one-sided confidence level of the bounds"),
    Column("max_failure_rate", _f64, "", "Pc, the target failure rate of each mode"),
    Column("verdict", _str, "", "PASS (each mode's upper bound ≤ Pc on fresh reducers) or FAIL"),
    Column("recommended_zones", _list_f64, "", "the recommendation's zones in the run's zone order (each in its "
           "error's unit); written for assembly runs, whose zones beyond tz_* have no column of their own"),
    Column("optimum_objective_mm", _f64, "mm", "f of the driver's best feasible point, before repair and rounding"),
    Column("repair_steps", _i64, "", "back-off steps from the driver's optimum to the recommendation"),
    Column("verify_seed", _i64, "", "seed of the fresh draws that passed (or last failed) the recommendation"),
    Column("verify_samples", _i64, "", "fresh reducers of the recommendation's verification"),
    Column("verify_ke_failures", _i64, "", "KE failures (interference counted) among the fresh reducers"),
    Column("verify_backlash_failures", _i64, "", "backlash failures among the fresh reducers"),
    Column("verify_verdict", _str, "", "PASS or FAIL of the recommendation's fresh verification"),
    Column("ke_failure_lower", _f64, "", "lower end of the two-sided Clopper–Pearson interval (level 2c − 1)"),
    Column("backlash_failure_lower", _f64, "", "lower end of the two-sided Clopper–Pearson interval (level 2c − 1)"),
    Column("attempt", _i64, "", "index of the fresh verification stream of an optimize run"),
    Column("optimize_seed", _i64, "", "seed of the optimisation's draws"),
    Column("plan_samples", _i64, "", "n of the verification's acceptance-sampling plan (samples < n: curtailed)"),
    Column("acceptance_number", _i64, "", "c of the plan: a mode is accepted with at most c failures of n"),
    Column("aql", _f64, "", "the plan's AQL (margin·LTPD): P(accept) ≥ 1 − producer_risk at this rate"),
    Column("ltpd", _f64, "", "the plan's LTPD (Pc): P(accept) ≤ consumer_risk at this rate"),
    Column("producer_risk", _f64, "", "α of the plan"),
    Column("consumer_risk", _f64, "", "β of one attempt (the declared β / max_attempts)"),
    Column("max_attempts", _i64, "", "declared maximum number of verification attempts of one optimisation"),
    Column("is_curtailed", _bool, "", "the verification stopped FAIL once a mode exceeded c"),
    # nightly
    Column("stage_index", _i32, "", "order of the stage in this nightly run"),
    Column("stage", _str, "", "ingest | evaluate | reliability | optimize | verify | report"),
    Column("lot", _str, "", "inspection lot name (cyclo ingest --lot; nightly: the lot as configured); "
           "null for design stages"),
    Column("input_key", _str, "", "sha256 of the stage inputs (null if it failed before)"),
    Column("message", _str, "", "what happened, or the error"),
    Column("summary_json", _str, "", "stage summary (counts, rates, paths) as JSON"),
]

#: every column of the lake, by name (each defined once)
COLUMNS: dict[str, Column] = {c.name: c for c in _COLUMNS}
assert len(COLUMNS) == len(_COLUMNS), "a lake column is defined twice"

#: ReducerGeometry field -> samples column (the engine keeps the thesis symbols Rg, rg, eg; SQL
#: folds case, so ``profile_Rg_mm`` and ``profile_rg_mm`` would be one column there)
GEOMETRY_COLUMNS: dict[str, str] = {
    "pin_x_mm": "pin_x_mm",
    "pin_y_mm": "pin_y_mm",
    "pin_radius_mm": "pin_radius_mm",
    "profile_Rg_mm": "profile_generating_radius_mm",
    "profile_rg_mm": "profile_generating_pin_radius_mm",
    "profile_eg_mm": "profile_generating_eccentricity_mm",
    "crank_eccentricity_mm": "crank_eccentricity_mm",
    "tooth_angle_rad": "tooth_angle_rad",
}

#: table -> {column name in lakes written before the rename: its name now} (see docs/ARCHITECTURE.md)
LEGACY_COLUMNS: dict[str, dict[str, str]] = {
    "samples": {k: v for k, v in GEOMETRY_COLUMNS.items() if k != v},
}

#: AssemblyGeometry field -> samples column (per disk, output pin or hole)
ASSEMBLY_COLUMNS: dict[str, str] = {
    "profile_Rg_mm": "disk_profile_generating_radius_mm",
    "profile_rg_mm": "disk_profile_generating_pin_radius_mm",
    "profile_eg_mm": "disk_profile_generating_eccentricity_mm",
    "crank_eccentricity_mm": "disk_crank_eccentricity_mm",
    "tooth_angle_rad": "disk_tooth_angle_rad",
    "crank_offset_rad": "disk_crank_offset_rad",
    "output_shift_rad": "disk_output_shift_rad",
    "output_pin_x_mm": "output_pin_x_mm",
    "output_pin_y_mm": "output_pin_y_mm",
    "output_pin_radius_mm": "output_pin_radius_mm",
    "hole_x_mm": "hole_x_mm",
    "hole_y_mm": "hole_y_mm",
    "hole_radius_mm": "hole_radius_mm",
}
#: the samples columns of the disks (``disks`` = N and the per-disk lists, non-null for every reducer)
#: and of the output (output pins and holes; null: the ideal output)
SAMPLES_DISK_COLUMNS = ("disks", *(ASSEMBLY_COLUMNS[f] for f in (
    "profile_Rg_mm", "profile_rg_mm", "profile_eg_mm", "crank_eccentricity_mm", "tooth_angle_rad", "crank_offset_rad",
    "output_shift_rad")))
SAMPLES_OUTPUT_COLUMNS = tuple(ASSEMBLY_COLUMNS[f] for f in ("output_pin_x_mm", "output_pin_y_mm", "output_pin_radius_mm",
                                                            "hole_x_mm", "hole_y_mm", "hole_radius_mm"))

_TZ = list(TZ_COLUMNS)
#: the loaded summary columns of results (docs/loaded.md), all nullable: an evaluation without [loaded]
#: and the results of older lakes have none (read as null)
LOADED_RESULT_COLUMNS = ("max_lost_motion_arcmin", "min_rigidity_Nm_per_arcmin", "max_hertz_pressure_MPa",
                         "max_contact_force_N", "min_loaded_pins", "is_preloaded", "preload_N",
                         "n_loaded_unsolved_angles", "loaded_maxima_method")
LOADED_RESULT_NULL = [f"{c}?" for c in LOADED_RESULT_COLUMNS]
_TZ_NULL = [f"{c}?" for c in TZ_COLUMNS]

#: table -> its columns in order (``name?``: nullable in that table)
TABLE_COLUMNS: dict[str, list[str]] = {
    "runs": ["run_id", "kind", "status", "created_at_utc", "committed_at_utc", "seed?", "parameters_json",
             "code_version", "tables_json"],
    "designs": ["run_id", "nc", "np", "Rp_mm", "Rrp_mm", "e_mm", "dRp_mm", "dRrp_mm", *_TZ_NULL,
                "ke_limit_arcsec?", "backlash_limit_arcsec?"],
    # one layout for every reducer (pipelines/lake/layout.py): the pin ring, N >= 1 disks (N = 1 included),
    # the output (null: ideal); disk 1's scalar columns are the view samples_one_disk
    "samples": ["run_id", "sample_index", "serial?", "nc", "pin_x_mm", "pin_y_mm", "pin_radius_mm", *SAMPLES_DISK_COLUMNS,
                *(f"{c}?" for c in SAMPLES_OUTPUT_COLUMNS)],
    "results": ["run_id", "sample_run_id", "sample_index", "serial?", "max_ke_arcsec?", "max_backlash_arcsec?",
                "is_interfering", "n_interfering_angles", "min_clearance_mm", "solver", "start_deg", "stop_deg",
                "step_deg", "ke_limit_arcsec?", "backlash_limit_arcsec?", "is_ke_failure?", "is_backlash_failure?",
                "is_binding?", "max_binding_overlap_arcsec?", "maxima_method?", *LOADED_RESULT_NULL],
    "inspections": ["run_id", "part_kind", "part_serial", "feature", "feature_index?", "value", "unit", "nominal?",
                    "measured_at_utc?", "source_file", "source_line?", "source_sha256"],
    "assemblies": ["run_id", "serial", "sample_index", "part_kind", "part_serial", "position?"],
    "disk_traces": ["run_id", "disk_serial", "tooth", "point", "x_mm", "y_mm"],
    "result_profiles": ["run_id", "sample_index", "profile_model"],
    "disk_form_deviations": ["run_id", "disk_serial", "tooth", "form_pv_mm", "form_rms_mm", "pitch_deviation_mm",
                             "registered_D_A_mm", "centre_x_mm", "centre_y_mm"],
    "eol_tests": ["run_id", "serial", "measured_max_ke_arcsec", "measured_max_backlash_arcsec", "test_rig",
                  "tested_at_utc"],
    "lots": ["run_id", "lot"],
    "sweep_points": ["run_id", "sample_index", "sweep_name", "sweep_title", "axis", "axis_name", "step_index",
                     "parameter", "target", "pins?", "value", "unit", "base_value?", "target_disks?",
                     "one_disk_of?"],
    "contributions": ["run_id", "source_run_id", "results_run_id", "response", "error", "description",
                      "share_of_variance", "n_samples", "n_interfering_excluded", "response_std_arcsec", "method"],
    "optimize_evaluations": ["run_id", "evaluation_index", "design_vector", *_TZ, "dRp_mm", "dRrp_mm",
                             "objective_mm", "merit", "is_feasible", "n_samples_evaluated", "is_count_partial",
                             "n_ke_failures", "n_backlash_failures", "n_interfering", "ke_failure_rate",
                             "backlash_failure_rate", "ke_constraint", "backlash_constraint",
                             "worst_max_ke_arcsec?", "worst_max_backlash_arcsec?", "failed_sample_indices",
                             "seconds", "is_hot_start", "decision?", "n_refined?", "ke_failure_bound?",
                             "backlash_failure_bound?"],
    "optimize_results": ["run_id", "problem_class", "driver", "best_evaluation_index?", *_TZ_NULL, "dRp_mm?",
                         "dRrp_mm?", "objective_mm?", "n_ke_failures?", "n_backlash_failures?", "samples",
                         "n_evaluations", "n_feasible", "n_hot_start", "n_samples_evaluated", "compute_seconds",
                         "wall_seconds", "driver_message", "maxima_method?", "confidence?", "max_failure_rate?",
                         "optimum_objective_mm?", "repair_steps?", "verify_seed?", "verify_samples?",
                         "verify_ke_failures?", "verify_backlash_failures?", "ke_failure_bound?",
                         "backlash_failure_bound?", "verify_verdict?", "recommended_zones?"],
    "optimize_verifications": ["run_id", "optimize_run_id", "sample_run_id?", "results_run_id?", "seed",
                               "optimize_seed", "samples", "step_deg", "objective_mm", "n_ke_failures",
                               "n_backlash_failures", "n_interfering", "wall_seconds", "maxima_method?",
                               "attempt?", "max_failure_rate?", "confidence?", "ke_failure_lower?",
                               "ke_failure_bound?", "backlash_failure_lower?", "backlash_failure_bound?",
                               "verdict?", "plan_samples?", "acceptance_number?", "aql?", "ltpd?",
                               "producer_risk?", "consumer_risk?", "max_attempts?", "is_curtailed?",
                               "recommended_zones?", "dRp_mm?", "dRrp_mm?"],
    "nightly_stages": ["run_id", "stage_index", "stage", "lot?", "status", "input_key?", "output_run_id?",
                       "seconds", "message", "summary_json"],
}


def _schema(names: list[str]) -> pa.Schema:
    return pa.schema([COLUMNS[n.rstrip("?")].field(n.endswith("?")) for n in names])


#: table -> declared pyarrow schema (``run_id`` first)
TABLES: dict[str, pa.Schema] = {name: _schema(cols) for name, cols in TABLE_COLUMNS.items()}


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
