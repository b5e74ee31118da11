"""One reducer's story (``cyclo show``): its parts and their deviations against the zones, its
recorded maxima, its KE / backlash curves recomputed from the stored part dimensions, and the same
reducer as a case file for ``cyclo analyze`` (``cyclo export-case``).

A reducer is named by its serial (the newest run holding it) or ``RUN:INDEX`` (sample index of a
samples or results run).

An assembly (docs/assemblies.md) is analysed as one (``engine.assembly.analyze_assembly``, grid
maxima as its evaluation); its story adds each disk's and the output's parts and which disk, ring
pin and output pin set its max KE and max backlash (:mod:`pipelines.model.assembly_limits`), and its case
file has ``design.disks``, ``errors.disk`` and the ``output`` section.
"""
from __future__ import annotations

import math

import numpy as np
import polars as pl

from engine.analysis import input_grid_deg
from engine.casefile import PITCH_KEY
from engine.suprema import KEYS as SUPREMA_KEYS
from engine.geometry import Design, Modification, geometry_from_errors, nominal_pin_angles, tooth_angles

from .diagnose import Nominal, part_deviations
from ..lake import Lake, LakeError
from ..lake.assembly_convert import is_assembly_table, table_to_assembly
from ..lake.convert import table_to_geometry
from ..support.jsonable import list_with_nulls
from ..model.measured_eval import assembly_profiles, assembly_trace_teeth, measured_profiles, trace_teeth
from ..model.reducer import Reducer


class ReducerNotFound(LakeError):
    """No reducer of that serial or ``RUN:INDEX`` in the lake."""


def locate(lake: Lake, ref: str, lot: str | None = None) -> tuple[str, int, str | None]:
    """(samples run, sample index, serial) of ``ref``: a serial or ``RUN:INDEX``.

    A serial held by several runs (the same reducers in two lots) is that of ``lot`` (a lot name or its
    ingest run id), else of the newest run that was evaluated, else of the newest.
    """
    run, sep, index = ref.rpartition(":")
    if sep and run and index.isdigit() and lake.has_run(run):
        if not lake.count("samples", run):  # a results run: its samples run
            rows = lake.read("results", run, columns=["sample_run_id"])
            if rows.height == 0:
                raise ReducerNotFound(f"{ref}: run {run} holds neither samples nor results")
            run = rows["sample_run_id"][0]
        found = lake.read("samples", run, columns=["sample_index", "serial"]).filter(
            pl.col("sample_index") == int(index))
        if found.height == 0:
            raise ReducerNotFound(f"{ref}: run {run} has no sample index {index}")
        return run, int(index), found["serial"][0]
    rows = holders(lake, ref)
    if not rows:
        raise ReducerNotFound(f"reducer {ref!r}: no reducer of that serial in the lake at {lake.root} "
                              "(give a serial, or RUN:INDEX)")
    if lot is not None:
        chosen = [r for r in rows if lot in (r["lot"], r["run_id"])]
        if not chosen:
            raise ReducerNotFound(f"reducer {ref!r}: not in lot {lot!r}; it is in " + held_text(rows))
        rows = chosen
    if len(rows) > 1:  # several lots hold it: the newest that was evaluated, else the newest
        evaluated = [r for r in rows if newest_results(lake, r["run_id"], r["sample_index"]) is not None]
        rows = evaluated or rows
    return rows[0]["run_id"], rows[0]["sample_index"], ref


def holders(lake: Lake, serial: str) -> list[dict]:
    """Every samples run holding a reducer of this serial, newest first: run_id, sample_index, lot (or None)."""
    con = lake.connect()
    rows = con.execute("SELECT s.run_id, s.sample_index, json_extract_string(m.parameters_json, '$.lot') "
                       "FROM samples AS s JOIN runs AS m ON m.run_id = s.run_id "
                       "WHERE s.serial = $s ORDER BY m.committed_at_utc DESC, s.run_id DESC", {"s": serial}).fetchall()
    return [{"run_id": r[0], "sample_index": int(r[1]), "lot": r[2]} for r in rows]


def held_text(rows: list[dict]) -> str:
    """``lot 'A' (run R), lot 'B' (run S)``: where a serial is held."""
    return ", ".join((f"lot {r['lot']!r}" if r["lot"] else "no lot") + f" (run {r['run_id']})" for r in rows)


def newest_results(lake: Lake, sample_run: str, index: int) -> dict | None:
    """The results row of the reducer in the newest evaluation of ``sample_run`` (None if never evaluated)."""
    con = lake.connect()
    rows = con.execute("SELECT r.* FROM results AS r JOIN runs AS m ON m.run_id = r.run_id "
                       "WHERE r.sample_run_id = $s AND r.sample_index = $i AND m.kind = 'evaluate' "
                       "ORDER BY m.committed_at_utc DESC, r.run_id DESC LIMIT 1",
                       {"s": sample_run, "i": index})
    names = [d[0] for d in rows.description]
    row = rows.fetchone()
    return dict(zip(names, row)) if row else None


def reducer_geometry(lake: Lake, sample_run: str, index: int):
    """The reducer's geometry: its disk 1 on the pin ring (``ReducerGeometry``; an assembly's disk 1)."""
    table = lake.read("samples", sample_run).filter(pl.col("sample_index") == index)
    return table_to_geometry(table.drop("run_id"))


def reducer_assembly(lake: Lake, sample_run: str, index: int):
    """The reducer's ``AssemblyGeometry`` when it is an assembly, else None."""
    return reducer_of(lake, sample_run, index, profiles=False).assembly


def reducer_of(lake: Lake, sample_run: str, index: int, profiles: bool = True, teeth: bool = False) -> Reducer:
    """The reducer ``index`` of ``sample_run`` as one :class:`pipelines.model.reducer.Reducer`, any kind:
    with its traced disks' profiles as the evaluation used them (``profiles``) and their traces as the
    lake holds them (``teeth``). The one place this module learns which kind the lake holds."""
    table = lake.read("samples", sample_run).filter(pl.col("sample_index") == index).drop("run_id")
    geometry = table_to_geometry(table)
    arrow = table.to_arrow()
    if not is_assembly_table(arrow):
        trace = trace_teeth(lake, sample_run).get(index) if teeth else None
        return Reducer.of(geometry, None, measured_profiles(lake, sample_run).get(index) if profiles else None,
                          {1: trace})
    return Reducer.of(geometry, table_to_assembly(arrow),
                      assembly_profiles(lake, sample_run).get(index) if profiles else None,
                      assembly_trace_teeth(lake, sample_run)[0].get(index, {}) if teeth else {})


def _suprema(method: str, grid, solver: str, reducer: Reducer) -> dict | None:
    """The maxima over the continuous angle (as 1-element arrays) when the evaluation refined them."""
    if method != "refined":
        return None
    values = reducer.suprema(grid[0], grid[1], grid[2], solver)
    return {k: np.array([values[k]]) for k in SUPREMA_KEYS}


def verdict_of(result: dict | None) -> str | None:
    """PASS / FAIL of a reducer's recorded evaluation (its ``is_*_failure`` flags, written by the one
    failure rule ``pipelines.model.failure.is_failure``); None when it was not evaluated."""
    if not result:
        return None
    return "FAIL" if result["is_ke_failure"] or result["is_backlash_failure"] else "PASS"


def _finite(v) -> float | None:
    v = float(v)
    return v if v == v and abs(v) != float("inf") else None


def recomputed_maxima(s: dict) -> dict:
    """The story's recomputed maxima as ``cyclo show --json`` states them: those obtained the way the
    evaluation obtained them (``maxima_method``: over every angle when refined) beside the grid's."""
    a, ref = s["analysis"], s["refined"]
    return {"maxima_method": s["maxima_method"],
            "max_ke_arcsec": a.max_ke_arcsec if ref is None else float(ref["max_ke_arcsec"][0]),
            "max_backlash_arcsec": a.max_backlash_arcsec if ref is None else float(ref["max_backlash_arcsec"][0]),
            "grid_max_ke_arcsec": a.max_ke_arcsec, "grid_max_backlash_arcsec": a.max_backlash_arcsec,
            "interference": a.interference, "n_interfering_angles": a.n_interfering_angles,
            "min_clearance_mm": a.min_clearance_mm, "input_deg": a.input_deg.tolist(),
            "ke_arcsec": list_with_nulls(a.ke_arcsec), "backlash_arcsec": list_with_nulls(a.backlash_arcsec)}


def refined_marks(s: dict, name: str) -> dict | None:
    """The plot's marks of the maxima over every angle (``plot_curves(maxima=...)``), None on a grid."""
    ref = s["refined"]
    if ref is None:
        return None
    return {name: (_finite(ref["max_ke_arcsec"][0]), _finite(ref["max_backlash_arcsec"][0]), "over every angle, refined")}


def story(lake: Lake, ref: str, step_deg: float | None = None, solver: str | None = None,
          lot: str | None = None) -> dict:
    """Everything ``cyclo show`` prints: identity, maxima, part deviations, recomputed curves.

    The curves use the grid and solver of the newest evaluation (1° steps if there is none),
    ``step_deg`` / ``solver`` override them, and the disk's measured trace where it has one. The maxima are recomputed the way the evaluation
    obtained them (``maxima_method``): over the continuous input angle when it was ``refined``.
    """
    sample_run, index, serial = locate(lake, ref, lot)
    held = holders(lake, serial) if serial else []
    result = newest_results(lake, sample_run, index)
    grid = (result["start_deg"], result["stop_deg"], result["step_deg"]) if result else (0.0, 360.0, 1.0)
    if step_deg is not None:
        grid = (grid[0], grid[1], step_deg)
    solver = solver or (result["solver"] if result else "exact")
    reducer = reducer_of(lake, sample_run, index)  # its traced disks as the evaluation used them
    analysis = reducer.analyze(input_grid_deg(*grid), solver)  # maxima obtained as its evaluation obtained them
    method = (result or {}).get("maxima_method") or ("refined" if result is None else f"grid {grid[2]:g}°")
    refined = _suprema(method, grid, solver, reducer)
    params = lake.run_info(sample_run)["parameters"]
    deviations = part_deviations(lake, sample_run, [index], results_run=(result or {}).get("run_id")) \
        .sort("zone_ratio", descending=True)
    return {"serial": serial, "sample_run_id": sample_run, "sample_index": index, "lot": params.get("lot"),
            "held_by": held,
            "results": result, "verdict": verdict_of(result), "analysis": analysis, "solver": solver, "grid_deg": grid,
            "maxima_method": method, "refined": refined,
            "profile_model": reducer.profile_model,
            "deviations": deviations, "zones_source": Nominal.of_run(lake, sample_run, (result or {}).get("run_id")).zones_source,
            "assembly": reducer.summary(reducer.limits(analysis))}


def _case_errors(geometry, design: Design, modification: Modification) -> dict:
    """The case-file errors that rebuild ``geometry`` exactly (one reducer)."""
    psi = nominal_pin_angles(design.np)
    x, y = geometry.pin_x_mm[0], geometry.pin_y_mm[0]
    radial = x * np.cos(psi) + y * np.sin(psi) - design.Rp
    tangential = -x * np.sin(psi) + y * np.cos(psi)
    multiple = tooth_angles(design.nc, 1.0, design.Rp, design.Rrp)[0]
    teeth = geometry.tooth_angle_rad[0]
    Fp = float(teeth @ multiple / (multiple @ multiple)) if multiple.any() else 0.0
    return {"A_Rrp": (geometry.pin_radius_mm[0] - design.Rrp).tolist(), "A_Rp": radial.tolist(),
            "Re": np.abs(tangential).tolist(), "Re_theta": np.where(tangential < 0, math.pi, 0.0).tolist(),
            "D_A": float(geometry.profile_eg_mm[0] - design.e), "Fp": Fp,
            "A_A": float(geometry.crank_eccentricity_mm[0] - design.e)}


def case_of(lake: Lake, ref: str, tolerance_mm: float = 1e-9, lot: str | None = None) -> tuple[dict, float]:
    """The case file (a dict) of one reducer and the largest difference (mm) of its rebuilt geometry.

    Per-tooth pitch deviations that do not follow the thesis's Fp model (Eq. 3.2) are written as they
    are (``errors.tooth_pitch_deviation_mm``, Fp 0; an assembly's disk in its ``errors.disk`` entry).
    A reducer whose disk has a measured trace gets it as ``profile.teeth`` (D_A and Fp 0: the trace
    holds them), so the case analyses as the evaluation did.
    """
    sample_run, index, serial = locate(lake, ref, lot)
    d = lake.read("designs", sample_run).row(0, named=True)
    design = Design(d["nc"], d["Rp_mm"], d["Rrp_mm"], d["e_mm"])
    modification = Modification(d["dRp_mm"], d["dRrp_mm"])
    reducer = reducer_of(lake, sample_run, index, profiles=False, teeth=True)
    diff = pitch = 0.0
    per_disk = []
    for k, geometry in enumerate(reducer.disk_geometries()):
        errors = _case_errors(geometry, design, modification)
        rebuilt = geometry_from_errors(design, modification, **errors)
        diff = max(diff, *(float(np.max(np.abs(np.asarray(getattr(rebuilt, f)) - np.asarray(getattr(geometry, f)))))
                           for f in ("pin_x_mm", "pin_y_mm", "pin_radius_mm", "profile_eg_mm", "crank_eccentricity_mm")))
        if reducer.trace_of(k + 1) is None:  # a traced disk's trace holds its form and pitch (below)
            off = float(np.max(np.abs(rebuilt.tooth_angle_rad - geometry.tooth_angle_rad))) * (design.Rp - design.Rrp)
            if off > tolerance_mm:  # measured per-tooth pitch (a CMM's output): as it is, one disk or each of N
                errors["Fp"] = 0.0
                errors[PITCH_KEY] = [float(v) for v in geometry.tooth_angle_rad[0] * (design.Rp - design.Rrp)]
            else:
                pitch = max(pitch, off)
        per_disk.append(errors)
    errors = per_disk[0]
    result = newest_results(lake, sample_run, index)
    grid = {"start_deg": 0.0, "stop_deg": 360.0, "step_deg": 1.0}
    if result:
        grid = {k: result[k] for k in grid}
    case = {"name": serial or f"{sample_run}:{index}",
            "description": f"reducer {serial or index} of run {sample_run} (cyclo export-case)",
            "design": {"nc": design.nc, "np": design.np, "Rp": design.Rp, "Rrp": design.Rrp, "e": design.e},
            "modification": {"dRp": modification.dRp, "dRrp": modification.dRrp},
            "errors": errors, "input": grid}
    if not reducer.is_one_disk:  # the case file's layout of N disks and output pins
        case, more = _assembly_case(case, reducer.assembly, per_disk, design, modification, lake, sample_run)
        diff = max(diff, more)
    for d, disk_errors in enumerate(reducer.case_disk_errors(case), 1):
        if reducer.trace_of(d) is not None:  # traced disks: their traces, D_A and Fp 0 (docs/measured-profiles.md)
            disk_errors.update(D_A=0.0, Fp=0.0)
    case.update(reducer.case_profiles())
    return case, max(diff, pitch)


def _assembly_case(case: dict, g, per_disk: list[dict], design: Design, modification: Modification, lake: Lake,
                   sample_run: str) -> tuple[dict, float]:
    """The case file of an assembly (``design.disks``, ``errors.disk``, ``output``) and the largest
    difference (mm) of the geometry it rebuilds."""
    from engine.assembly import assembly_from_errors

    from ..model.assembly_errors import errors_from_assembly
    from .diagnose import Nominal

    output = Nominal.of_run(lake, sample_run).output
    e = errors_from_assembly(g, design, output)
    if g.has_output and output is None:
        from ..model.assembly_errors import nominal_output

        output = nominal_output(g)
    from engine.assembly_case import PITCH_KEY as pitch_key, with_disk_tooth_pitch

    errors = {k: v for k, v in per_disk[0].items() if k not in ("D_A", "Fp", "A_A", pitch_key)}
    errors["disk"] = [{"D_A": p["D_A"], "Fp": p["Fp"], "A_A": p["A_A"],
                       "crank_phase_error_rad": float(e["crank_phase_error_rad"][0, k]),
                       **({pitch_key: p[pitch_key]} if pitch_key in p else {})} for k, p in enumerate(per_disk)]
    case = {**case, "design": {**case["design"], "disks": g.disks}, "errors": errors}
    output_errors = None
    if g.has_output:
        output_errors = {k: e[k][0].tolist() for k in ("A_Rw", "A_Tw", "A_rw", "A_Rh", "A_Th", "A_rh")}
        case["output"] = {"nw": output.nw, "Rw": output.Rw, "rw": output.rw, "rh": output.rh, "errors": output_errors}
    ring = {k: v for k, v in errors.items() if k != "disk"}
    disk_errors = [{k: v for k, v in d.items() if k != pitch_key} for d in errors["disk"]]
    rebuilt = with_disk_tooth_pitch(assembly_from_errors(
        design, modification, disks=g.disks, disk_errors=disk_errors, output=output if g.has_output else None,
        output_errors=output_errors, **ring),
        [None if pitch_key not in d else np.asarray(d[pitch_key]) / (design.Rp - design.Rrp) for d in errors["disk"]])
    fields = ["pin_x_mm", "pin_y_mm", "pin_radius_mm", "profile_eg_mm", "crank_eccentricity_mm", "crank_offset_rad",
              "tooth_angle_rad"]
    if g.has_output:
        fields += ["output_pin_x_mm", "output_pin_y_mm", "output_pin_radius_mm", "hole_x_mm", "hole_y_mm",
                   "hole_radius_mm"]
    diff = max(float(np.max(np.abs(getattr(rebuilt, f) - getattr(g, f)))) for f in fields)
    return case, diff
