"""`cyclo evaluate` of assembly samples: through the executor chunk by chunk, grid or refined maxima."""
from __future__ import annotations

from contextlib import contextmanager

import numpy as np

import pipelines.jobs.evaluate as evaluate_module
from engine.assembly_batch import evaluate_assemblies
from pipelines.settings.config import load_config
from pipelines.jobs.evaluate import EvaluationSettings, assembly_grid_deg, evaluate_run
from pipelines.executor import LocalExecutor
from pipelines.lake import Lake
from pipelines.lake.assembly_convert import table_to_assembly
from pipelines.jobs.sample import write_samples
from pipelines.model.reducer_batch import ASSEMBLY_RELATIVE_COST

CONFIG = ["sampling.samples=20", "sampling.step_deg=10.0", "assembly.disks=2", "assembly.nw=8", "assembly.Rw=18.0",
          "assembly.rw=3.0", "assembly.rh=4.11"]


def _samples(tmp_path, *extra):
    lake = Lake(tmp_path / "lake")
    c = load_config(assignments=[*CONFIG, *extra])
    return lake, c, write_samples(lake, c)["run_id"]


def test_grid_maxima_are_the_engine_grid_and_recorded_as_grid(tmp_path):
    lake, c, run = _samples(tmp_path, "sampling.maxima=grid")
    settings = EvaluationSettings.from_config(c)
    summary = evaluate_run(lake, run, settings, threads=1)
    results = lake.read("results", summary["run_id"]).sort("sample_index")
    out = evaluate_assemblies(table_to_assembly(lake.read("samples", run).to_arrow()), settings.grid_deg(), "exact")
    np.testing.assert_array_equal(results["max_backlash_arcsec"].to_numpy(), out["max_backlash_arcsec"])
    assert set(results["maxima_method"]) == {"grid 10°"}
    assert lake.run_info(summary["run_id"])["parameters"]["maxima_method"] == "grid 10°"
    assert np.array_equal(assembly_grid_deg(settings), settings.grid_deg())


def test_assemblies_go_through_the_executor_and_advance_the_progress_per_chunk(tmp_path, monkeypatch):
    lake, c, run = _samples(tmp_path)
    settings = EvaluationSettings.from_config(c)
    steps = []

    @contextmanager
    def recorder(enabled, description, total):
        yield steps.append

    monkeypatch.setattr(evaluate_module, "progress_bar", recorder)
    monkeypatch.setattr(evaluate_module, "PROGRESS_ROWS", 3 * ASSEMBLY_RELATIVE_COST)  # 3 assemblies
    chunks = []
    with LocalExecutor(2, partition_rows=2) as ex:
        task = ex.reducer_task
        ex.reducer_task = lambda g, job, *args: chunks.append((g.n, job.refined)) or task(g, job, *args)
        summary = evaluate_run(lake, run, settings, executor=ex, progress=True)
    assert steps == [6, 6, 6, 2]  # 3 assemblies per slot and chunk, 2 slots
    assert sorted(n for n, _ in chunks) == [2] * 10 and all(refine for _, refine in chunks)
    refined = lake.read("results", summary["run_id"]).sort("sample_index")
    alone = evaluate_run(lake, run, settings, threads=1)
    np.testing.assert_array_equal(refined["max_ke_arcsec"].to_numpy(),
                                  lake.read("results", alone["run_id"]).sort("sample_index")["max_ke_arcsec"].to_numpy())
    assert set(refined["maxima_method"]) == {"refined"}
    assert np.diff(assembly_grid_deg(settings)).max() <= 1.0 + 1e-12
