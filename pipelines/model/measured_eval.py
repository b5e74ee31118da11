"""Evaluation of reducers whose disk has a measured profile trace (docs/measured-profiles.md).

An ingest run with trace files holds ``disk_traces``; its reducers whose disk has a trace are
evaluated on the trace (a traced profile record of the engine's one solver, engine/contact_numba.py)
instead of the parametric profile of the fitted D_A and pitch — maxima over the evaluation grid, or
over the continuous input angle (``engine.measured_maxima``) when the evaluation's maxima are refined.
Here: the profiles per sample; the evaluation (pipelines/jobs/evaluate.py) hands them to the executor with
the partitions that reference them, so each reducer is evaluated once, through the executor. The
evaluate run records, per sample, which profile model gave its result (``result_profiles``:
``measured`` or ``parametric``). An assembly's traced disks are each evaluated on their trace, the
others on their parametric profile; its ``result_profiles`` row says ``measured`` if any disk was.
"""
from __future__ import annotations

import numpy as np
import polars as pl

from engine.geometry import Design, Modification
from engine.measured_profile import measured_profile

PROFILE_MODELS = ("parametric", "measured")


def _design(lake, run_id: str) -> tuple[Design, Modification]:
    d = lake.read("designs", run_id).row(0, named=True)
    return Design(nc=int(d["nc"]), Rp=d["Rp_mm"], Rrp=d["Rrp_mm"], e=d["e_mm"]), Modification(d["dRp_mm"], d["dRrp_mm"])


def _traced_disks(lake, sample_run_id: str) -> tuple[dict, pl.DataFrame]:
    """(disk serial -> its trace (nc arrays of points, mm, disk frame), the run's disk rows of
    ``assemblies``); ({}, empty) without traces."""
    if not lake.count("disk_traces", sample_run_id):
        return {}, pl.DataFrame()
    nc = _design(lake, sample_run_id)[0].nc
    traces = lake.read("disk_traces", sample_run_id).sort(["disk_serial", "tooth", "point"])
    disks = lake.read("assemblies", sample_run_id).filter(pl.col("part_kind") == "disk")
    if "position" not in disks.columns:
        disks = disks.with_columns(position=pl.lit(None, pl.Int32))
    teeth = {serial: [rows.filter(pl.col("tooth") == k).select("x_mm", "y_mm").to_numpy() for k in range(1, nc + 1)]
             for (serial,), rows in traces.group_by(["disk_serial"], maintain_order=True)}
    return teeth, disks


def trace_teeth(lake, sample_run_id: str) -> dict:
    """sample_index -> the trace of its disk (nc arrays of points, mm, disk frame) for the run's
    one-disk reducers whose disk has one ({} if none; assemblies: :func:`assembly_trace_teeth`)."""
    teeth, disks = _traced_disks(lake, sample_run_id)
    if not teeth:
        return {}
    disks = disks.filter(pl.col("position").is_null())
    return {int(i): teeth[s] for i, s in zip(disks["sample_index"], disks["part_serial"]) if s in teeth}


def assembly_trace_teeth(lake, sample_run_id: str) -> tuple[dict, int]:
    """(sample_index -> {disk d (1-based): its trace} for the run's assemblies with a traced disk,
    the number of disks N)."""
    teeth, disks = _traced_disks(lake, sample_run_id)
    out: dict = {}
    if not teeth:
        return out, 0
    disks = disks.filter(pl.col("position").is_not_null())
    for i, s, d in zip(disks["sample_index"], disks["part_serial"], disks["position"]):
        if s in teeth:
            out.setdefault(int(i), {})[int(d)] = teeth[s]
    return out, int(disks["position"].max() or 0)


def assembly_profiles(lake, sample_run_id: str) -> dict:
    """sample_index -> per disk its MeasuredProfile or None, for the run's assemblies with a traced disk."""
    by_index, disks = assembly_trace_teeth(lake, sample_run_id)
    if not by_index:
        return {}
    design, modification = _design(lake, sample_run_id)
    splines = {}  # one per disk serial's trace, shared by the reducers that hold it
    out = {}
    for index, per_disk in by_index.items():
        row = [None] * disks
        for d, teeth in per_disk.items():
            if id(teeth) not in splines:
                splines[id(teeth)] = measured_profile(teeth, design, modification)
            row[d - 1] = splines[id(teeth)]
        out[index] = tuple(row)
    return out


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
        if key not in splines:  # one disk, ideal output: its trace's angular datum is arbitrary
            splines[key] = measured_profile(teeth, design, modification, registered=True)
        out[index] = splines[key]
    return out


def profile_models(row_profiles) -> np.ndarray:
    """Each row's profile model (PROFILE_MODELS names) from what its partition carried: per reducer its
    disk's measured profile or None, per assembly a list per disk (``measured`` if any disk is traced)."""
    def model(p) -> str:
        if p is None:
            return "parametric"
        if isinstance(p, (list, tuple)):
            return "measured" if any(q is not None for q in p) else "parametric"
        return "measured"

    return np.array([model(p) for p in row_profiles], dtype=object)


def profile_models_frame(sample_index, models) -> pl.DataFrame:
    """The ``result_profiles`` rows of one batch."""
    return pl.DataFrame({"sample_index": np.asarray(sample_index, dtype=np.int64), "profile_model": list(models)},
                        schema={"sample_index": pl.Int64, "profile_model": pl.String})
