"""``cyclo verify RUN``: re-sample an optimum with fresh draws (thesis §4.5.2, Table 4-10)."""
from __future__ import annotations

import json
from typing import Annotated, Optional

import typer

from ..settings.config import ConfigError
from ..support.jsonable import json_ready
from ..lake import Lake, LakeError
from .recommendation_text import drawing_lines, history_lines, plan_lines
from .common import EXIT_TARGET_NOT_MET, ExecutorOption, LakeOption, SchedulerOption, cli_executor, fail


def _num(v) -> str:
    return "n/a" if v is None or v != v else f"{v:.1f}"


def print_table(s: dict) -> None:
    v = s["verification"]
    o = s["optimisation"]
    lines = [
        f"{s['run_id']}: recommendation of {s['optimize_run_id']} (f = {s['objective_mm']:.4f} mm) on "
        f"fresh reducers (seed {s['seed']}, stream attempt {s['attempt']}; optimisation seed "
        f"{s['optimize_seed']}), {v['method']} maxima, in {s['wall_seconds']:.1f} s",
        *drawing_lines(s["drawing"]),
        *plan_lines(s["plan"]),
        "",
        *(f"  {c}" for c in s["claims"]),
        f"  largest max KE {_num(v['worst_ke_arcsec'])}″, largest max backlash {_num(v['worst_backlash_arcsec'])}″ "
        f"of the non-interfering reducers judged; interfering reducers: {v['n_interfering']}",
    ]
    if o.get("verify_verdict"):
        lines.append(f"  the optimisation's own verification: {o['verify_verdict']}, {o['repair_steps']} repair steps")
    lines += ["", *history_lines(s["history"], s["pooled"]), "",
              f"verdict: {v['verdict']}"]
    typer.echo("\n".join(lines))


def verify_command(
    run: Annotated[str, typer.Argument(help="Id of a committed `cyclo optimize` run.")],
    samples: Annotated[Optional[int], typer.Option(min=1, help="Fresh reducers (default: the run's plan n, 254 989 for Pc = 1e-4 with the default risks). Fewer cannot demonstrate the claim: exit 2; more keep the LTPD and risks with their own c.")] = None,
    maxima: Annotated[Optional[str], typer.Option(help="refined (default: the supremum over the continuous input angle) or grid (the thesis's grid of --step-deg).")] = None,
    step_deg: Annotated[Optional[float], typer.Option(min=1e-9, help="Input step of the grid method, deg (thesis: 1).")] = None,
    method: Annotated[str, typer.Option(help="mc (plain Monte Carlo, default) or subset (subset simulation, for rare rates 1e-5…1e-6).")] = "mc",
    seed: Annotated[Optional[int], typer.Option(min=0, help="Seed of the fresh draws (default: derived from the optimisation seed, the recommendation (design, modification, zones) and the attempt: a new stream at every verification, none shared with another recommendation's). A seed already verified with the same n and maxima is refused (exit 2). Recorded.")] = None,
    threads: Annotated[Optional[int], typer.Option(min=1, help="Worker threads (default: every core).")] = None,
    lake: LakeOption = None,
    executor: ExecutorOption = None,
    scheduler: SchedulerOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON summary on stdout; no progress bar.")] = False,
) -> None:
    """Verify a recommendation on fresh reducers by its acceptance-sampling plan: failures, interval, PASS/FAIL.

    Checks exactly RUN's optimize_results row (the recommendation after repair and rounding) on a stream disjoint from the optimisation's (a new one at every call) and records a `verify` run. The plan (n, c) comes from the run's [verify] section: LTPD = Pc (a design at Pc passes with probability ≤ β), AQL = margin·Pc (a design there passes with probability ≥ 1 − α). PASS: each mode (KE counting interference; backlash) has at most c failures of n. The check stops FAIL as soon as a mode exceeds c (curtailed).

    Every verification is recorded and listed (the run's own repair attempts and every earlier `cyclo verify`), with the count pooled over them as information: re-running until one passes is visible, and is not a verdict.

    Exit codes: 0 PASS; 3 FAIL (the target is not demonstrated); 2 bad input; 130 interrupted.
    """
    from ..jobs.optimize.verify import verify

    the_lake = Lake(lake)
    try:
        if not the_lake.has_run(run):
            fail(f"RUN {run!r}: no committed run of that id in the lake at {the_lake.root} (see `cyclo query runs`)")
        with cli_executor(None, executor, scheduler, threads) as ex:
            if method == "subset":
                from ..jobs.optimize.rare import subset_verify

                s = subset_verify(the_lake, run, seed=seed, maxima=maxima, step_deg=step_deg, executor=ex)
            elif method == "mc":
                s = verify(the_lake, run, samples=samples, maxima=maxima, step_deg=step_deg, seed=seed,
                           threads=threads, progress=not as_json, executor=ex)
            else:
                fail(f"--method: must be mc or subset, got {method!r}")
    except (ConfigError, LakeError, ValueError) as exc:
        msg = str(exc)
        fail(f"--samples {samples}{msg[len('samples'):]}" if msg.startswith("samples:") else msg)
    except KeyboardInterrupt:
        fail("interrupted: the verification was not recorded (earlier runs are intact)", code=130)
    if as_json:
        typer.echo(json.dumps(json_ready(s), default=str))
    elif method == "subset":
        typer.echo("\n".join(s["lines"]))
    else:
        print_table(s)
    if s["verdict"] != "PASS":
        raise typer.Exit(EXIT_TARGET_NOT_MET)
