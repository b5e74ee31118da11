"""``cyclo sample``: Monte Carlo part dimensions of a design into a new lake run."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from engine.geometry import GeometryError

from ..settings.config import ConfigError, load_config
from ..lake import Lake, LakeError
from ..jobs.sample import write_samples
from .common import checked_run_id, ExecutorOption, LakeOption, ReplaceOption, SchedulerOption, cli_executor, fail

def sample_command(
    config: Annotated[Optional[Path], typer.Option("--config", "-c", help="TOML file with \\[design] \\[modification] \\[tolerances] \\[limits] \\[sampling] (see data/examples/). Missing keys take the thesis defaults.")] = None,
    samples: Annotated[Optional[int], typer.Option(help="Number of Monte Carlo reducers (overrides \\[sampling] samples; default 1000).")] = None,
    seed: Annotated[Optional[int], typer.Option(help="Random seed (overrides \\[sampling] seed; default 0). Same seed, same draws; recorded in the run.")] = None,
    set_: Annotated[Optional[list[str]], typer.Option("--set", help="Override any config key, e.g. --set tolerances.A_Rrp=0.003 (repeatable; wins over the file).")] = None,
    run_id: Annotated[Optional[str], typer.Option(callback=checked_run_id, help="Run id to write (default <kind>-<UTC time>-<hash of config>); an existing sample run of that id that no run was derived from is replaced.")] = None,
    replace: ReplaceOption = False,
    lake: LakeOption = None,
    executor: ExecutorOption = None,
    scheduler: SchedulerOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON summary on stdout; no progress bar.")] = False,
) -> None:
    """Monte Carlo part dimensions (thesis §4.2–4.4) for a design, a modification and tolerance zones.

    Every error is Normal(0, TZ/6) (Re half-normal, its direction uniform), with common random
    numbers: the draws depend only on (seed, sample index, variable) and the tolerances only scale
    them. Writes a new `sample` run (tables designs, samples); prints its run id for `cyclo evaluate`.

    Exit codes: 0 written, 2 bad config or option, 1 unexpected failure, 130 interrupted (nothing written).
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
