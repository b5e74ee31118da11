"""``cyclo verify RUN``: re-sample an optimum with fresh draws (thesis §4.5.2, Table 4-10)."""
from __future__ import annotations

import json
from typing import Annotated, Optional

import typer

from ..config import ConfigError
from ..jsonable import json_ready
from ..lake import Lake, LakeError
from .common import EXIT_TARGET_NOT_MET, ExecutorOption, LakeOption, SchedulerOption, cli_executor, fail


def _ljust(text: str, width: int) -> str:
    """Left-justify counting East Asian wide characters as two columns."""
    import unicodedata

    cells = sum(2 if unicodedata.east_asian_width(ch) in "WF" else 1 for ch in text)
    return text + " " * max(0, width - cells)


def _pct(v) -> str:
    return "n/a" if v is None else f"{v:.2f} %"


def _pct(v) -> str:
    return "n/a" if v is None else f"{v:.4f} %"


def print_table(s: dict) -> None:
    v = s["verification"]
    ke, bl = v["ke"], v["backlash"]
    o = s["optimisation"]
    lines = [
        f"{s['run_id']}: recommendation of {s['optimize_run_id']} (f = {s['objective_mm']:.4f} mm) on "
        f"{v['n']} fresh reducers (seed {s['seed']}, stream attempt {s['attempt']}; optimisation seed "
        f"{s['optimize_seed']}), {v['method']} maxima, in {s['wall_seconds']:.1f} s",
        "",
        f"  {_ljust('thesis Table 4-10 layout', 36)}{'kinematic error':>20}{'backlash':>20}",
        f"  {_ljust('failures (未達目標數量)', 36)}{ke['failures']:>20}{bl['failures']:>20}",
        f"  {_ljust('reliability (可靠度)', 36)}{_pct(100 * (1 - ke['estimate'])):>20}"
        f"{_pct(100 * (1 - bl['estimate'])):>20}",
        f"  {_ljust('largest max value, arcsec', 36)}{_num(v['worst_ke_arcsec']):>20}{_num(v['worst_backlash_arcsec']):>20}",
        f"  interfering reducers: {v['n_interfering']}",
        "",
        *(f"  {c}" for c in s["claims"]),
        "",
        f"verdict: {v['verdict']} — meets Pc = {ke['target']:g} at {100 * ke['confidence']:g} % confidence: "
        f"{'yes' if v['verdict'] == 'PASS' else 'NO'}"
        + (f"   (the optimisation's own verification: {o['verify_verdict']}, {o['repair_steps']} repair steps)"
           if o.get("verify_verdict") else ""),
    ]
    typer.echo("\n".join(lines))


def _num(v) -> str:
    return "n/a" if v is None or v != v else f"{v:.1f}"


def verify_command(
    run: Annotated[str, typer.Argument(help="Id of a committed `cyclo optimize` run.")],
    samples: Annotated[Optional[int], typer.Option(min=1, help="Fresh reducers (default: the fewest that can demonstrate Pc at the run's confidence, 29 956 for Pc = 1e-4; the thesis used 2000).")] = None,
    maxima: Annotated[Optional[str], typer.Option(help="refined (default: the supremum over the continuous input angle) or grid (the thesis's grid of --step-deg).")] = None,
    step_deg: Annotated[Optional[float], typer.Option(min=1e-9, help="Input step of the grid method, deg (thesis: 1).")] = None,
    method: Annotated[str, typer.Option(help="mc (plain Monte Carlo, default) or subset (subset simulation, for rare rates 1e-5…1e-6).")] = "mc",
    seed: Annotated[Optional[int], typer.Option(min=0, help="Seed of the fresh draws (default: derived from the optimisation seed, a new stream at every verification). Recorded.")] = None,
    threads: Annotated[Optional[int], typer.Option(min=1, help="Worker threads (default: every core).")] = None,
    lake: LakeOption = None,
    executor: ExecutorOption = None,
    scheduler: SchedulerOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON summary on stdout; no progress bar.")] = False,
) -> None:
    """Verify a recommendation on fresh reducers: failures, Clopper–Pearson interval, PASS/FAIL against Pc.

    Checks exactly RUN's optimize_results row (the recommendation after repair and rounding) on a stream disjoint from the optimisation's (a new one at every call) and records a `verify` run. PASS: each mode's one-sided upper bound (KE counting interference; backlash) ≤ Pc.

    A zero-failure demonstration is strict: a design whose true rate p is just inside Pc passes another one only with probability (1 − p)^N, so a FAIL on a new stream after the optimisation's PASS says the recommendation has little margin.

    Exit codes: 0 PASS; 3 FAIL (the target is not demonstrated); 2 bad input; 130 interrupted.
    """
    from ..optimize.verify import verify

    the_lake = Lake(lake)
    try:
        if not the_lake.has_run(run):
            fail(f"RUN {run!r}: no committed run of that id in the lake at {the_lake.root} (see `cyclo query runs`)")
        with cli_executor(None, executor, scheduler, threads) as ex:
            if method == "subset":
                from ..optimize.rare import subset_verify

                s = subset_verify(the_lake, run, seed=seed, maxima=maxima, step_deg=step_deg, executor=ex)
            elif method == "mc":
                s = verify(the_lake, run, samples=samples, maxima=maxima, step_deg=step_deg, seed=seed,
                           threads=threads, progress=not as_json, executor=ex)
            else:
                fail(f"--method: must be mc or subset, got {method!r}")
    except (ConfigError, LakeError, ValueError) as exc:
        fail(str(exc))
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
