"""``cyclo evaluate RUN``: KE / backlash of every sample of a run, streamed into a results run."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..settings.config import ConfigError, load_config
from ..jobs.evaluate import EvaluationSettings, evaluate_run
from ..lake import Lake, LakeError
from ..lake.store import ROW_GROUP_ROWS
from .common import checked_run_id, ExecutorOption, LakeOption, ReplaceOption, SchedulerOption, bad_input_exits, cli_executor, fail


@bad_input_exits(ConfigError, LakeError, ValueError, interrupted="interrupted: no results were written to the lake")
def evaluate_command(
    run: Annotated[str, typer.Argument(help="Id of the run holding the samples (a `cyclo sample` or `cyclo ingest` run).")],
    config: Annotated[Optional[Path], typer.Option("--config", "-c", help="TOML file whose \\[sampling] grid/solver and \\[limits] override those recorded with the samples.")] = None,
    solver: Annotated[Optional[str], typer.Option(help="exact (clearance roots) or tpdpm (thesis discrete method).")] = None,
    start_deg: Annotated[Optional[float], typer.Option(help="First input crank angle, deg.")] = None,
    stop_deg: Annotated[Optional[float], typer.Option(help="Last input angle, deg (inclusive).")] = None,
    step_deg: Annotated[Optional[float], typer.Option(help="Input step of the grid, deg (thesis: 10 in optimisation, 1 in verification).")] = None,
    maxima: Annotated[Optional[str], typer.Option(help="refined (default: max KE / backlash / min clearance over the continuous input angle) or grid (over the grid of --step-deg, the thesis's). Recorded in results.maxima_method.")] = None,
    ke_limit_arcsec: Annotated[Optional[float], typer.Option(help="Max KE limit, arcsec (a sample fails if it interferes or exceeds it).")] = None,
    backlash_limit_arcsec: Annotated[Optional[float], typer.Option(help="Max backlash limit, arcsec.")] = None,
    set_: Annotated[Optional[list[str]], typer.Option("--set", help="Override a config key, e.g. --set sampling.step_deg=1 (repeatable).")] = None,
    threads: Annotated[Optional[int], typer.Option(min=1, help="Worker threads (default: every core this process may use).")] = None,
    executor: ExecutorOption = None,
    scheduler: SchedulerOption = None,
    batch_rows: Annotated[int, typer.Option(min=1, help="Reducers per streamed batch (memory bound; results do not depend on it).")] = ROW_GROUP_ROWS,
    zones: Annotated[Optional[str], typer.Option("--zones", help="Judge the parts (causes, out-of-zone counts, Pareto) against the zones recommended by this optimize run instead of the lot's own \\[tolerances]; recorded with the evaluation, so `cyclo show` and `cyclo report` of it use them too and say so. The maxima do not depend on it.")] = None,
    run_id: Annotated[Optional[str], typer.Option(callback=checked_run_id, help="Id of the results run (default evaluate-<UTC time>-<hash>); an existing evaluate run of that id that no run was derived from is replaced (never RUN itself).")] = None,
    replace: ReplaceOption = False,
    lake: LakeOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON summary on stdout; no progress bar.")] = False,
) -> None:
    """Evaluate max KE, max backlash and interference of every reducer of RUN (thesis §4.4.3).

    Defaults for the input grid, solver and limits are those recorded with the samples (their
    \\[sampling] and \\[limits]); --config, --set and the options override them, in that order. The
    results go to a new `evaluate` run, committed only when every sample is done. It ends with the
    verdict and the failing and near-limit reducers (serial, maxima, interference, clearance) and,
    for measured reducers, the parts outside their tolerance zones. Exit codes: 0 done (whatever
    the verdict), 2 bad input (run, config, option), 1 unexpected failure, 130 interrupted.
    """
    the_lake = Lake(lake, allow_replace=replace)
    if not the_lake.has_run(run):
        try:
            the_lake.require()
        except LakeError as exc:
            fail(f"RUN {run!r}: {exc}")
        fail(f"RUN {run!r}: no committed run of that id in the lake at {the_lake.root} (see `cyclo query runs`)")
    recorded = the_lake.run_info(run)["parameters"].get("config", {})
    overrides = {"sampling.solver": solver, "sampling.start_deg": start_deg, "sampling.stop_deg": stop_deg,
                 "sampling.step_deg": step_deg, "limits.ke_arcsec": ke_limit_arcsec,
                 "limits.backlash_arcsec": backlash_limit_arcsec, "sampling.maxima": maxima}
    cfg = load_config(config, overrides, set_ or [], base=recorded)
    settings = EvaluationSettings.from_config(cfg)
    if zones is not None:  # before any work: a run that recommends zones for this design
        from ..views.diagnose import recommended_zones

        designs = the_lake.read("designs", run)
        recommended_zones(the_lake, zones, designs.row(0, named=True) if designs.height else None)
    with cli_executor(cfg, executor, scheduler, threads) as ex:
        summary = evaluate_run(the_lake, run, settings, threads=threads, batch_rows=batch_rows, run_id=run_id,
                               progress=not as_json, executor=ex, zones_run=zones)
        summary["executor"] = ex.describe()
    from ..views.diagnose import Nominal, explain, summary_lines

    explained = explain(the_lake, summary["run_id"])
    summary["zones_source"] = Nominal.of_run(the_lake, run, summary["run_id"]).zones_source
    if as_json:
        from ..support.jsonable import json_ready

        summary["failing"] = [json_ready({k: v for k, v in i.items() if k != "sample_run_id"}) for i in explained]
        if settings.loaded is not None:  # the loaded modes' rates (queries/loaded_reliability.sql)
            from ..views.loaded_output import loaded_rates_record

            summary["loaded"] = loaded_rates_record(the_lake, summary["run_id"])
        typer.echo(json.dumps(summary))
        return
    n = summary["n_samples"]
    typer.echo(f"{summary['run_id']}: {n} reducers of {run} ({summary['solver']}, {summary['maxima_method']} maxima) "
               f"in {summary['elapsed_s']:.1f} s, {summary['reducers_per_s']:.3g} reducers/s")
    typer.echo(f"  KE failures {summary['n_ke_failures']}, backlash failures {summary['n_backlash_failures']}, "
               f"interfering {summary['n_interfering']}")
    typer.echo(f"  parts judged against the tolerance zones of: {summary['zones_source']}")
    if settings.loaded is not None:  # [loaded]: the loaded modes' rates (docs/loaded.md)
        from ..views.loaded_output import evaluate_lines

        typer.echo("\n".join(evaluate_lines(the_lake, summary["run_id"])))
    typer.echo("\n".join(summary_lines(explained, n, summary["run_id"])))
    typer.echo(f"next: cyclo query reliability --param run_id={summary['run_id']}   or   "
               f"cyclo report {summary['run_id']}")
