"""``cyclo nightly``: ingest → evaluate → reliability → optimise → verify → report, skipping what is unchanged."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..settings.config import ConfigError, load_config
from ..lake import Lake, LakeError
from .common import ExecutorOption, LakeOption, SchedulerOption, fail


def nightly_command(
    config: Annotated[Path, typer.Option("--config", "-c", help="TOML file: the shared sections (design, modification, limits, sampling), optimize*, verify and nightly (inspection lots, report_dir). Example: data/examples/nightly.toml.")],
    set_: Annotated[Optional[list[str]], typer.Option("--set", help="Override a config key, e.g. --set optimize.evaluations=50 (repeatable).")] = None,
    lake: LakeOption = None,
    executor: ExecutorOption = None,
    scheduler: SchedulerOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON summary on stdout; no progress display.")] = False,
) -> None:
    """Run the nightly chain over the lake: ingest new inspection files, evaluate and rate each lot, re-optimise the tolerances, verify the optimum, write the reports.

    A stage whose inputs (file contents, upstream runs, settings) are unchanged since the last committed nightly run is skipped and its output reused. Every stage is recorded (table nightly_stages of a `nightly` run). A failed stage stops the chain with a message naming it; runs committed by earlier stages stay. --executor/--scheduler (or the config's \\[executor] section) run the evaluate, optimize and verify stages on Dask; the cluster is contacted only if one of them runs. The last line is `verdict: PASS|FAIL`: the verify stage's fresh verification of the recommendation, a `verify` run of its own judged by the [verify] acceptance-sampling plan. Exit codes: 0 ok (verdict PASS, or [nightly] optimize = false); 3 no feasible optimum, or the recommendation FAILs its fresh verification; 2 bad input; 1 other failure; 130 interrupted.
    """
    from contextlib import ExitStack

    from ..executor.settings import open_executor, resolve
    from ..flows.nightly import StageFailed, run_nightly

    try:
        cfg = load_config(config, assignments=set_ or [])
        from ..jobs.optimize.config import optimize_config

        optimize_config(cfg)  # every section checked before any stage runs
        ex_settings = resolve(cfg.get("executor"), executor, scheduler)
    except (ConfigError, ValueError) as exc:
        fail(str(exc))
    stack = ExitStack()

    def open_dask():  # the evaluate / optimize / verify stages on Dask; connected only if one runs
        return stack.enter_context(open_executor(ex_settings)) if ex_settings.kind == "dask" else None

    echo = (lambda msg: None) if as_json else (lambda msg: typer.echo(msg, err=True))
    try:
        with stack:
            summary = run_nightly(Lake(lake), cfg, progress=not as_json, echo=echo, executor=open_dask)
    except StageFailed as exc:
        s = getattr(exc, "summary", {})
        done = [f"{r['stage']}{' ' + r['lot'] if r['lot'] else ''}" for r in s.get("stages", []) if r["status"] != "failed"]
        if as_json:
            typer.echo(json.dumps(s, default=str))
        typer.echo(f"error: {exc}. Earlier stages are committed ({', '.join(done) or 'none'}); nightly record "
                   f"{s.get('run_id')}", err=True)
        if not as_json and s.get("verdict"):
            typer.echo(f"verdict: {s['verdict']}")  # the last line: the fresh verification's verdict
        raise typer.Exit(exc.exit_code)
    except LakeError as exc:
        fail(str(exc))
    except KeyboardInterrupt:
        fail("interrupted: stages committed so far stay; an interrupted optimisation resumes on the next run", code=130)
    if as_json:
        typer.echo(json.dumps(summary, default=str))
        return
    lines = [f"{summary['run_id']}: nightly done in {summary['seconds']:.1f} s"]
    for r in summary["stages"]:
        name = r["stage"] + (f" {r['lot']}" if r["lot"] else "")
        lines.append(f"  {name:<34} {r['status']:<8} {r['seconds']:7.1f} s  {r['message']}")
    if summary.get("verdict"):
        lines.append(f"verdict: {summary['verdict']}")  # the recommendation's own fresh verification, last
    typer.echo("\n".join(lines))
