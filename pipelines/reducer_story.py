"""One reducer's story (``cyclo show``): its parts and their deviations against the zones, its
recorded maxima, its KE / backlash curves recomputed from the stored part dimensions, and the same
reducer as a case file for ``cyclo analyze`` (``cyclo export-case``).

A reducer is named by its serial (the newest run holding it) or ``RUN:INDEX`` (sample index of a
samples or results run).
"""
from __future__ import annotations

import math

import numpy as np
import polars as pl

from engine.analysis import analyze, input_grid_deg
from engine.maxima import maxima
from engine.measured_maxima import measured_maxima
from engine.geometry import Design, Modification, geometry_from_errors, nominal_pin_angles, tooth_angles

from .diagnose import part_deviations
from .lake import Lake, LakeError
from .lake.convert import table_to_geometry
from .measured_eval import measured_profiles, trace_teeth


class ReducerNotFound(LakeError):
    """No reducer of that serial or ``RUN:INDEX`` in the lake."""


def locate(lake: Lake, ref: str) -> tuple[str, int, str | None]:
    """(samples run, sample index, serial) of ``ref``: a serial or ``RUN:INDEX``."""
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
    con = lake.connect()
    rows = con.execute("SELECT s.run_id, s.sample_index FROM samples AS s JOIN runs AS m ON m.run_id = s.run_id "
                       "WHERE s.serial = $s ORDER BY m.committed_at_utc DESC, s.run_id DESC", {"s": ref}).fetchall()
    if not rows:
        raise ReducerNotFound(f"reducer {ref!r}: no reducer of that serial in the lake at {lake.root} "
                              "(give a serial, or RUN:INDEX)")
    return rows[0][0], int(rows[0][1]), ref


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
    table = lake.read("samples", sample_run).filter(pl.col("sample_index") == index)
    return table_to_geometry(table.drop("run_id"))


def story(lake: Lake, ref: str, step_deg: float | None = None, solver: str | None = None) -> dict:
    """Everything ``cyclo show`` prints: identity, maxima, part deviations, recomputed curves.

    The curves use the grid and solver of the newest evaluation (1° steps if there is none),
    ``step_deg`` / ``solver`` override them, and the disk's measured trace where it has one. The maxima are recomputed the way the evaluation
    obtained them (``maxima_method``): over the continuous input angle when it was ``refined``.
    """
    sample_run, index, serial = locate(lake, ref)
    result = newest_results(lake, sample_run, index)
    grid = (result["start_deg"], result["stop_deg"], result["step_deg"]) if result else (0.0, 360.0, 1.0)
    if step_deg is not None:
        grid = (grid[0], grid[1], step_deg)
    solver = solver or (result["solver"] if result else "exact")
    geometry = reducer_geometry(lake, sample_run, index)
    profile = measured_profiles(lake, sample_run).get(index)  # its disk's trace, as the evaluation used it
    analysis = analyze(geometry, input_grid_deg(*grid), solver, profile=profile)
    method = (result or {}).get("maxima_method") or ("refined" if result is None else f"grid {grid[2]:g}°")
    refined = None
    if method == "refined":
        refined = maxima(geometry, grid[0], grid[1]) if profile is None else {
            k: np.array([v]) for k, v in measured_maxima(geometry, profile, grid[0], grid[1]).items() if k != "method"}
    params = lake.run_info(sample_run)["parameters"]
    deviations = part_deviations(lake, sample_run, [index]).sort("zone_ratio", descending=True)
    return {"serial": serial, "sample_run_id": sample_run, "sample_index": index, "lot": params.get("lot"),
            "results": result, "analysis": analysis, "solver": solver, "grid_deg": grid,
            "maxima_method": method, "refined": refined,
            "profile_model": "parametric" if profile is None else "measured",
            "deviations": deviations}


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


def case_of(lake: Lake, ref: str, tolerance_mm: float = 1e-9) -> tuple[dict, float]:
    """The case file (a dict) of one reducer and the largest difference (mm) of its rebuilt geometry.

    Per-tooth pitch deviations that do not follow the thesis's Fp model (Eq. 3.2) cannot be written
    as a case file; the difference then exceeds ``tolerance_mm`` and :class:`ValueError` names it.
    A reducer whose disk has a measured trace gets it as ``profile.teeth`` (D_A and Fp 0: the trace
    holds them), so the case analyses as the evaluation did.
    """
    sample_run, index, serial = locate(lake, ref)
    d = lake.read("designs", sample_run).row(0, named=True)
    design = Design(d["nc"], d["Rp_mm"], d["Rrp_mm"], d["e_mm"])
    modification = Modification(d["dRp_mm"], d["dRrp_mm"])
    geometry = reducer_geometry(lake, sample_run, index)
    errors = _case_errors(geometry, design, modification)
    rebuilt = geometry_from_errors(design, modification, **errors)
    diff = max(float(np.max(np.abs(np.asarray(getattr(rebuilt, f)) - np.asarray(getattr(geometry, f)))))
               for f in ("pin_x_mm", "pin_y_mm", "pin_radius_mm", "profile_eg_mm", "crank_eccentricity_mm"))
    pitch = float(np.max(np.abs(rebuilt.tooth_angle_rad - geometry.tooth_angle_rad))) * (design.Rp - design.Rrp)
    teeth = trace_teeth(lake, sample_run).get(index)
    if teeth is not None:  # the disk's measured trace holds its form and pitch (docs/measured-profiles.md)
        errors.update(D_A=0.0, Fp=0.0)
        pitch = 0.0
    if pitch > tolerance_mm:
        raise ValueError(f"reducer {serial or ref}: its disk's per-tooth pitch deviations do not follow the Fp "
                         f"model of a case file (Eq. 3.2; differ by {pitch * 1e3:.2f} µm at Rp − Rrp)")
    result = newest_results(lake, sample_run, index)
    grid = {"start_deg": 0.0, "stop_deg": 360.0, "step_deg": 1.0}
    if result:
        grid = {k: result[k] for k in grid}
    case = {"name": serial or f"{sample_run}:{index}",
            "description": f"reducer {serial or index} of run {sample_run} (cyclo export-case)",
            "design": {"nc": design.nc, "np": design.np, "Rp": design.Rp, "Rrp": design.Rrp, "e": design.e},
            "modification": {"dRp": modification.dRp, "dRrp": modification.dRrp},
            "errors": errors, "input": grid}
    if teeth is not None:
        case["profile"] = {"teeth": [t.tolist() for t in teeth]}
    return case, max(diff, pitch)
