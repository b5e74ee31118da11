"""Evaluation of reducers whose disk has a measured profile trace (docs/measured-profiles.md).

An ingest run with trace files holds ``disk_traces``; its reducers whose disk has a trace are
evaluated on the trace (engine/measured_numba.py) instead of the parametric profile of the fitted
D_A and pitch — maxima over the evaluation grid, or over the continuous input angle
(``engine.measured_maxima``) when the evaluation's maxima are refined — and the evaluate run records,
per sample, which profile model gave its result (``result_profiles``: ``measured`` or ``parametric``).
"""
from __future__ import annotations

import numpy as np
import polars as pl

from engine.analysis import analyze
from engine.geometry import Design, Modification
from engine.measured_maxima import measured_maxima
from engine.measured_profile import measured_profile

PROFILE_MODELS = ("parametric", "measured")


def _design(lake, run_id: str) -> tuple[Design, Modification]:
    d = lake.read("designs", run_id).row(0, named=True)
    return Design(nc=int(d["nc"]), Rp=d["Rp_mm"], Rrp=d["Rrp_mm"], e=d["e_mm"]), Modification(d["dRp_mm"], d["dRrp_mm"])


def trace_teeth(lake, sample_run_id: str) -> dict:
    """sample_index -> the trace of its disk (nc arrays of points, mm, disk frame) for the run's
    reducers whose disk has one ({} if none)."""
    if not lake.count("disk_traces", sample_run_id):
        return {}
    nc = _design(lake, sample_run_id)[0].nc
    traces = lake.read("disk_traces", sample_run_id).sort(["disk_serial", "tooth", "point"])
    disks = lake.read("assemblies", sample_run_id).filter(pl.col("part_kind") == "disk")
    teeth = {serial: [rows.filter(pl.col("tooth") == k).select("x_mm", "y_mm").to_numpy() for k in range(1, nc + 1)]
             for (serial,), rows in traces.group_by(["disk_serial"], maintain_order=True)}
    return {int(i): teeth[s] for i, s in zip(disks["sample_index"], disks["part_serial"]) if s in teeth}


def measured_profiles(lake, sample_run_id: str) -> dict:
    """sample_index -> MeasuredProfile of the run's reducers whose disk has a trace ({} if none)."""
    by_index = trace_teeth(lake, sample_run_id)
    if not by_index:
        return {}
    design, modification = _design(lake, sample_run_id)
    splines = {}  # one per disk, shared by the reducers that hold it
    out = {}
    for index, teeth in by_index.items():
        key = id(teeth)
        if key not in splines:
            splines[key] = measured_profile(teeth, design, modification)
        out[index] = splines[key]
    return out


def evaluate_measured(out: dict, geometry, sample_index, profiles: dict, grid_deg, solver: str,
                      refined_deg: tuple[float, float] | None = None) -> np.ndarray:
    """Replace, in the batch summaries ``out``, the rows of reducers with a measured profile by their
    evaluation on it; returns each row's profile model (an array of PROFILE_MODELS names).

    ``refined_deg``: (start, stop) — maxima over the continuous input angle on the measured exact
    kernel (``engine.measured_maxima``, as ``[sampling] maxima = "refined"`` does for parametric
    rows); None: maxima over ``grid_deg`` with ``solver``.
    """
    index = np.asarray(sample_index, dtype=np.int64)
    models = np.full(index.size, "parametric", dtype=object)
    if any(int(i) in profiles for i in index):
        for key in ("max_ke_arcsec", "max_backlash_arcsec", "n_interfering_angles", "min_clearance_mm", "is_interfering"):
            out[key] = np.array(out[key])  # writable copies
    for row, i in enumerate(index):
        profile = profiles.get(int(i))
        if profile is None:
            continue
        if refined_deg is not None:
            m = measured_maxima(geometry[row], profile, *refined_deg)
            for key in ("max_ke_arcsec", "max_backlash_arcsec", "n_interfering_angles", "min_clearance_mm",
                        "is_interfering"):
                out[key][row] = m[key]
            models[row] = "measured"
            continue
        a = analyze(geometry[row], grid_deg, solver, profile=profile)
        out["max_ke_arcsec"][row] = np.nan if a.max_ke_arcsec is None else a.max_ke_arcsec
        out["max_backlash_arcsec"][row] = np.nan if a.max_backlash_arcsec is None else a.max_backlash_arcsec
        out["n_interfering_angles"][row] = a.n_interfering_angles
        out["min_clearance_mm"][row] = a.min_clearance_mm
        out["is_interfering"][row] = a.interference
        models[row] = "measured"
    return models


def profile_models_frame(sample_index, models) -> pl.DataFrame:
    """The ``result_profiles`` rows of one batch."""
    return pl.DataFrame({"sample_index": np.asarray(sample_index, dtype=np.int64), "profile_model": list(models)},
                        schema={"sample_index": pl.Int64, "profile_model": pl.String})
