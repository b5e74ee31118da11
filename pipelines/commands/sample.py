"""``cyclo sample``: Monte Carlo part dimensions of a design into a new lake run."""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated, Optional

import typer

from engine.geometry import GeometryError, geometry_from_errors

from ..config import Config, ConfigError, load_config
from ..errors import fail
from ..evaluate import progress_bar
from ..executor.cli import ExecutorOption, SchedulerOption, cli_executor
from ..lake import Lake, LakeError
from ..lake.convert import design_to_table, geometry_to_table
from ..lake.store import ROW_GROUP_ROWS
from ..sampling import sample_geometry

GENERATOR = "pipelines.sampling: PCG64 stream per (seed, variable), common random numbers"


def write_samples(lake: Lake, config: Config, *, run_id: str | None = None, chunk_rows: int = ROW_GROUP_ROWS,
                  progress: bool = False, executor=None) -> dict:
    """Sample ``config.sampling.samples`` reducers (seed ``config.sampling.seed``) into a ``sample`` run.

    Errors follow DESIGN.md §5 (σ = TZ/6, Re half-normal, Re_theta uniform); the standard draws of
    sample i depend only on (seed, i, variable), so chunking does not change the numbers. The run
    holds one ``designs`` row and ``samples`` rows; its parameters are the whole config. ``executor``
    (a ``pipelines.executor.Executor``, e.g. Dask workers) changes where samples are drawn, not them.
    """
    design, modification = config.design.engine(), config.modification.engine()
    tolerances = config.tolerances.engine()
    geometry_from_errors(design, modification).validate()  # undercut nominal profile: fail before work
    s = config.sampling
    parameters = {"config": config.as_dict(), "generator": GENERATOR}
    started = time.perf_counter()
    with lake.run("sample", parameters, seed=s.seed, run_id=run_id) as run, \
            progress_bar(progress, "sample", s.samples) as advance:
        run.write("designs", design_to_table(design, modification, tolerances,
                                             config.limits.ke_arcsec, config.limits.backlash_arcsec))
        for start in range(0, s.samples, chunk_rows):
            count = min(chunk_rows, s.samples - start)
            g = sample_geometry(design, modification, tolerances, s.seed, start=start, count=count) \
                if executor is None else executor.sample_geometry(design, modification, tolerances, s.seed, start, count)
            run.write("samples", geometry_to_table(g, start_index=start))
            advance(count)
    return {"run_id": run.run_id, "samples": s.samples, "seed": s.seed, "lake": str(lake.root),
            "elapsed_s": time.perf_counter() - started}


def sample_command(
    config: Annotated[Optional[Path], typer.Option("--config", "-c", help="TOML file with \\[design] \\[modification] \\[tolerances] \\[limits] \\[sampling] (see data/examples/). Missing keys take the thesis defaults.")] = None,
    samples: Annotated[Optional[int], typer.Option(help="Number of Monte Carlo reducers (overrides \\[sampling] samples; default 1000).")] = None,
    seed: Annotated[Optional[int], typer.Option(help="Random seed (overrides \\[sampling] seed; default 0). Same seed, same draws; recorded in the run.")] = None,
    set_: Annotated[Optional[list[str]], typer.Option("--set", help="Override any config key, e.g. --set tolerances.A_Rrp=0.003 (repeatable; wins over the file).")] = None,
    run_id: Annotated[Optional[str], typer.Option(help="Run id to write (default <kind>-<UTC time>-<hash of config>); an existing sample run of that id that no run was derived from is replaced.")] = None,
    replace: Annotated[bool, typer.Option("--replace", help="Let --run-id replace a run of another kind, or one other runs were derived from.")] = False,
    lake: Annotated[Optional[Path], typer.Option(help="Lake root directory (default $CYCLO_LAKE, else data/lake).")] = None,
    executor: ExecutorOption = None,
    scheduler: SchedulerOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON summary on stdout; no progress bar.")] = False,
) -> None:
    """Monte Carlo part dimensions (thesis §4.2–4.4) for a design, a modification and tolerance zones.

    Every error is Normal(0, TZ/6) (Re half-normal, its direction uniform), with common random
    numbers: the draws depend only on (seed, sample index, variable) and the tolerances only scale
    them. Writes a new `sample` run (tables designs, samples); prints its run id for `cyclo evaluate`.
    """
    try:
        cfg = load_config(config, {"sampling.samples": samples, "sampling.seed": seed}, set_ or [])
        with cli_executor(cfg, executor, scheduler) as ex:
            summary = write_samples(Lake(lake, allow_replace=replace), cfg, run_id=run_id, progress=not as_json, executor=ex)
            summary["executor"] = ex.describe()
    except (ConfigError, LakeError, GeometryError) as exc:
        fail(str(exc))
    except KeyboardInterrupt:
        fail("interrupted: nothing was written to the lake", code=130)
    if as_json:
        typer.echo(json.dumps(summary))
    else:
        typer.echo(f"{summary['run_id']}: {summary['samples']} samples (seed {summary['seed']}) "
                   f"in {summary['elapsed_s']:.1f} s -> {summary['lake']}")
        typer.echo(f"next: cyclo evaluate {summary['run_id']}" + (f" --lake {lake}" if lake else ""))
