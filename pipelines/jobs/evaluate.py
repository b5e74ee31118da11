"""Batch evaluation: stream a run's samples through ``engine.batch.evaluate`` into a results run.

Samples are read one row group (≤ ``batch_rows`` reducers) at a time, evaluated on ``threads``
threads (nogil numba kernels) and appended to the results of a new ``evaluate`` run, so memory
stays bounded by one batch whatever the run size. Failures follow DESIGN.md §5 (thesis §4.4.3).
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np
import pyarrow.compute as pc

from engine.analysis import MAXIMA_METHODS, SOLVERS, input_grid_deg
from engine.assembly_batch import REFINE_GRID_STEP_DEG

from ..executor import executor_or_local
from .guards import check_fits, evaluate_need, run_shape
from ..lake import Lake, LakeError
from ..lake.convert import results_to_table, table_to_reducers
from ..lake.store import ROW_GROUP_ROWS
from .form_deviation import registrations_frame
from ..model.reducer_batch import EvaluationJob, relative_cost
from ..model.measured_eval import assembly_profiles, measured_profiles, profile_models, profile_models_frame
from ..support.progress import progress_bar

#: single disks per executor slot (thread or Dask worker) evaluated between two progress-bar updates
#: (assemblies: this over their relative cost, pipelines.model.reducer_batch.relative_cost)
PROGRESS_ROWS = 4096
#: coarse grid of refined assembly maxima (at most): measured against dense scans (docs/assemblies.md)
ASSEMBLY_REFINE_STEP_DEG = REFINE_GRID_STEP_DEG


@dataclass(frozen=True)
class EvaluationSettings:
    """Input grid, solver and limits of an evaluation (recorded in the run's parameters)."""

    solver: str = "exact"
    start_deg: float = 0.0
    stop_deg: float = 360.0
    step_deg: float = 10.0
    ke_limit_arcsec: float | None = 150.0
    backlash_limit_arcsec: float | None = 500.0
    #: "grid": maxima over the grid of step_deg (the thesis; the library default, so explicit grids
    #: keep their meaning); "refined": over the continuous input angle (``engine.maxima``, the
    #: default of ``[sampling] maxima`` and so of ``cyclo evaluate``)
    maxima: str = "grid"
    #: the ``[loaded]`` keys given (``LoadedSection.recorded()``): the loaded summary columns per reducer
    #: over the ``[loaded] step_deg`` grid of the same range (docs/loaded.md); None: no loaded analysis
    loaded: dict | None = None

    def __post_init__(self):
        if self.maxima not in MAXIMA_METHODS:
            raise ValueError(f"maxima: must be {' or '.join(MAXIMA_METHODS)}, got {self.maxima!r}")
        if self.solver not in SOLVERS:
            raise ValueError(f"solver: must be one of {', '.join(SOLVERS)}, got {self.solver!r}")
        input_grid_deg(self.start_deg, self.stop_deg, self.step_deg)  # raises naming the field
        if self.loaded is not None:
            self.loaded_grid_deg()  # raises naming the key

    def _loaded_section(self):
        from ..settings.sections import LoadedSection

        return LoadedSection(**self.loaded)

    def loaded_spec(self):
        """The ``engine.loaded.LoadedSpec`` of ``loaded`` (None without it)."""
        return None if self.loaded is None else self._loaded_section().spec()

    def loaded_grid_deg(self) -> np.ndarray:
        """The loaded grid: the evaluation's range at ``[loaded] step_deg``."""
        return input_grid_deg(self.start_deg, self.stop_deg, self._loaded_section().step_deg)

    @property
    def loaded_maxima_method(self) -> str:
        return f"grid {self._loaded_section().step_deg:g}°"

    def recorded(self) -> dict:
        """The run parameters of the settings (``loaded`` only when given: runs without it are unchanged)."""
        return {k: v for k, v in self.__dict__.items() if not (k == "loaded" and v is None)}

    @classmethod
    def from_config(cls, config) -> "EvaluationSettings":
        s, lim = config.sampling, config.limits
        return cls(s.solver, s.start_deg, s.stop_deg, s.step_deg, lim.ke_arcsec, lim.backlash_arcsec, s.maxima,
                   config.loaded.recorded())

    @property
    def maxima_method(self) -> str:
        """What ``results.maxima_method`` records: ``refined`` or e.g. ``grid 10°``."""
        return "refined" if self.maxima == "refined" else f"grid {self.step_deg:g}°"

    def grid_deg(self) -> np.ndarray:
        return input_grid_deg(self.start_deg, self.stop_deg, self.step_deg)


def assembly_grid_deg(settings: EvaluationSettings) -> np.ndarray:
    """Input angles of assembly maxima: the settings' grid, or for refined maxima a grid over the
    same range at most ASSEMBLY_REFINE_STEP_DEG apart, whose candidates are refined."""
    if settings.maxima != "refined" or settings.step_deg <= ASSEMBLY_REFINE_STEP_DEG:
        return settings.grid_deg()
    return input_grid_deg(settings.start_deg, settings.stop_deg, ASSEMBLY_REFINE_STEP_DEG)


def _carried(by_index: dict, index) -> list | None:
    """What a batch's partitions carry: per row its measured profile (per assembly, per disk; None:
    parametric), or None when no row of the batch has one (the parametric tasks' arguments)."""
    rows = [by_index.get(int(i)) for i in index]
    return rows if any(p is not None for p in rows) else None


def _cut(carried: list | None, lo: int, count: int) -> list | None:
    return carried[lo:lo + count] if carried else carried


def _loaded_job(settings: EvaluationSettings, designs, sample_run_id: str) -> tuple | None:
    """(loaded grid, spec, Rp) of an evaluation with ``[loaded]`` (Rp, the cap on Johnson's log radii, from
    the samples' designs row), else None."""
    if settings.loaded is None:
        return None
    if not designs.height:
        raise LakeError(f"run {sample_run_id!r} has no designs row: the loaded analysis needs its Rp")
    return settings.loaded_grid_deg(), settings.loaded_spec(), float(designs["Rp_mm"][0])


def evaluate_run(lake: Lake, sample_run_id: str, settings: EvaluationSettings, *, threads: int | None = None,
                 batch_rows: int = ROW_GROUP_ROWS, run_id: str | None = None, progress: bool = False,
                 executor=None, zones_run: str | None = None) -> dict:
    """Evaluate every sample of ``sample_run_id``; returns a summary with the new ``run_id``.

    ``zones_run``: an optimize run whose recommended zones judge the parts (recorded as the run's
    ``zones_run`` parameter; ``pipelines.views.diagnose.Nominal.of_run`` reads it), instead of the lot's own.

    The results do not depend on ``threads``, ``batch_rows`` or ``executor`` (a
    ``pipelines.executor.Executor``, e.g. Dask workers; None: a local one of ``threads`` threads), so
    they are not parameters of the run; re-running with the same ``run_id`` gives identical files.
    """
    if not lake.has_run(sample_run_id):
        raise LakeError(f"run {sample_run_id!r} is not in the lake at {lake.root}")
    total = lake.count("samples", sample_run_id)
    if total == 0:
        hint = ""
        if lake.count("results", sample_run_id):
            sources = sorted(set(lake.read("results", sample_run_id, columns=["sample_run_id"])["sample_run_id"]))
            hint = f": it is a results run (of {', '.join(sources)}); evaluate the samples run instead"
        raise LakeError(f"run {sample_run_id!r} has no samples to evaluate{hint}")
    grid = settings.grid_deg()
    parameters = {"sample_run_id": sample_run_id, **settings.recorded(), "input_angles": int(grid.size)}
    if zones_run:
        parameters["zones_run"] = zones_run
    refine = settings.maxima == "refined"
    assembly_grid = assembly_grid_deg(settings)
    if "assembly" in lake.run_info(sample_run_id)["parameters"].get("config", {}):
        parameters["maxima_method"] = settings.maxima_method  # recorded so since assemblies came (run ids keep)
    designs = lake.read("designs", sample_run_id)
    slots = executor.slots if executor is not None else (threads or os.cpu_count() or 1)
    nc = int((designs if designs.height else lake.read("samples", sample_run_id, columns=["nc"]))["nc"][0])
    check_fits(evaluate_need(total, nc, int(grid.size), batch_rows, slots,
                             **run_shape(lake.run_info(sample_run_id)["parameters"])), lake.root)  # before any writing
    loaded = _loaded_job(settings, designs, sample_run_id)
    # sample_index -> what the reducer references: its disk's measured profile, or per disk of an
    # assembly its measured profile or None (a run holds one kind); {} without traces
    profiles = measured_profiles(lake, sample_run_id) | assembly_profiles(lake, sample_run_id)
    started = time.perf_counter()
    counts = {"n_samples": 0, "n_interfering": 0, "n_ke_failures": 0, "n_backlash_failures": 0}
    with executor_or_local(executor, threads) as executor, \
            lake.run("evaluate", parameters, seed=None, run_id=run_id) as run, \
            progress_bar(progress, f"evaluate {sample_run_id}", total) as advance:
        if designs.height:
            run.write("designs", designs.drop("run_id").with_columns(
                ke_limit_arcsec=settings.ke_limit_arcsec, backlash_limit_arcsec=settings.backlash_limit_arcsec))
        if profiles:  # each traced disk's registration: its residual form deviation per tooth
            run.write("disk_form_deviations", registrations_frame(lake, sample_run_id))
        def write_results(out, batch, method):
            if loaded:
                out["loaded_maxima_method"] = settings.loaded_maxima_method
            table = results_to_table(
                out, sample_run_id=sample_run_id, sample_index=batch.column("sample_index"),
                serial=batch.column("serial"), solver=settings.solver, start_deg=settings.start_deg,
                stop_deg=settings.stop_deg, step_deg=settings.step_deg,
                ke_limit_arcsec=settings.ke_limit_arcsec, backlash_limit_arcsec=settings.backlash_limit_arcsec,
                maxima_method=method)
            run.write("results", table)
            counts["n_samples"] += table.num_rows
            counts["n_interfering"] += int(np.count_nonzero(out["is_interfering"]))
            for key, col in (("n_ke_failures", "is_ke_failure"), ("n_backlash_failures", "is_backlash_failure")):
                counts[key] += int(pc.sum(table.column(col).cast("int64")).as_py() or 0)
        # one partition type and one task for every reducer kind (pipelines.model.reducer_batch): each
        # partition carries the measured profiles its rows reference, so each reducer, traced or not,
        # is evaluated once, on its own profiles, by the same task on threads and on Dask
        job = EvaluationJob(settings.solver, grid, refined=refine, start_deg=settings.start_deg,
                            stop_deg=settings.stop_deg, refine_grid_deg=assembly_grid, loaded=loaded)
        for batch in lake.iter_batches("samples", sample_run_id, batch_rows):
            index = np.asarray(batch.column("sample_index"), dtype=np.int64)
            reducers = table_to_reducers(batch)
            carried = _carried(profiles, index)
            # the progress bar advances every `step` reducers, not once per (up to 65,536-row) batch;
            # results are per reducer, so they do not depend on the step
            step = max(1, PROGRESS_ROWS // relative_cost(reducers)) * executor.slots
            parts = []
            for lo in range(0, reducers.n, step):
                part = reducers[lo:lo + step] if reducers.n > step else reducers
                parts.append(executor.evaluate_reducers(part, job, profiles=_cut(carried, lo, step)))
                advance(part.n)
            out = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
            if profiles:  # which rows ran on a measured profile
                run.write("result_profiles", profile_models_frame(index, profile_models(carried or [None] * len(index))))
            write_results(out, batch, settings.maxima_method)
    elapsed = time.perf_counter() - started
    return {"run_id": run.run_id, "sample_run_id": sample_run_id, **counts, "solver": settings.solver,
            "input_angles": int(grid.size), "maxima_method": settings.maxima_method, "elapsed_s": elapsed, "reducers_per_s": counts["n_samples"] / elapsed}
