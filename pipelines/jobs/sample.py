"""A ``sample`` run: Monte Carlo part dimensions of a config's design into the lake."""
from __future__ import annotations

import time

from engine.geometry import geometry_from_errors

from ..settings.config import Config
from ..executor import executor_or_local
from .guards import check_fits, sample_need
from ..lake import Lake
from ..lake.convert import design_to_table, reducers_to_table
from ..lake.store import ROW_GROUP_ROWS
from ..support.progress import progress_bar

GENERATOR = "pipelines.model.sampling: PCG64 stream per (seed, variable), common random numbers"


def write_samples(lake: Lake, config: Config, *, run_id: str | None = None, chunk_rows: int = ROW_GROUP_ROWS,
                  progress: bool = False, executor=None) -> dict:
    """Sample ``config.sampling.samples`` reducers (seed ``config.sampling.seed``) into a ``sample`` run.

    Errors follow DESIGN.md §5 (σ = TZ/6, Re half-normal, Re_theta uniform); the standard draws of
    sample i depend only on (seed, i, variable), so chunking does not change the numbers. The run
    holds one ``designs`` row and ``samples`` rows; its parameters are the whole config. ``executor``
    (a ``pipelines.executor.Executor``, e.g. Dask workers; None: local threads) changes where samples
    are drawn, not them.
    """
    design, modification = config.design.engine(), config.modification.engine()
    tolerances = config.tolerances.engine()
    geometry_from_errors(design, modification).validate()  # undercut nominal profile: fail before work
    s = config.sampling
    a = config.assembly
    shape = {"disks": a.disks, "nw": 0 if a.output() is None else int(a.output().nw)}
    check_fits(sample_need(s.samples, design.nc, chunk_rows, **shape), lake.root)  # before any writing
    parameters = {"config": config.as_dict(), "generator": GENERATOR}
    started = time.perf_counter()
    with executor_or_local(executor) as executor, \
            lake.run("sample", parameters, seed=s.seed, run_id=run_id) as run, \
            progress_bar(progress, "sample", s.samples) as advance:
        run.write("designs", design_to_table(design, modification, tolerances,
                                             config.limits.ke_arcsec, config.limits.backlash_arcsec))
        for start in range(0, s.samples, chunk_rows):
            count = min(chunk_rows, s.samples - start)
            # one layout and one converter for every reducer kind (pipelines/lake/layout.py)
            reducers = _sample_assemblies(config, start, count) if config.assembly.is_assembly else \
                executor.sample_geometry(design, modification, tolerances, s.seed, start, count)
            run.write("samples", reducers_to_table(reducers, start_index=start))
            advance(count)
    return {"run_id": run.run_id, "samples": s.samples, "seed": s.seed, "lake": str(lake.root),
            "elapsed_s": time.perf_counter() - started}


def _sample_assemblies(config: Config, start: int, count: int):
    """Assemblies start..start+count−1 of ``config`` (``[assembly]``; disk 1 as the single-disk sampler)."""
    from ..model.assembly_sampling import sample_assemblies

    a = config.assembly
    zones = {**config.tolerances.engine().as_dict(), **a.zones()}
    return sample_assemblies(config.design.engine(), config.modification.engine(), a.disks, a.output(), zones,
                             config.sampling.seed, start, count)
