"""``cyclo verify RUN``: re-sample an optimum with fresh draws (thesis §4.5.2, Table 4-10)."""
from __future__ import annotations

import json
from typing import Annotated, Optional

import typer

from ..config import ConfigError
from ..lake import Lake, LakeError
from .common import EXIT_TARGET_NOT_MET, ExecutorOption, LakeOption, SchedulerOption, cli_executor, fail


def _ljust(text: str, width: int) -> str:
    """Left-justify counting East Asian wide characters as two columns."""
    import unicodedata

    cells = sum(2 if unicodedata.east_asian_width(ch) in "WF" else 1 for ch in text)
    return text + " " * max(0, width - cells)


def _pct(v) -> str:
    return "n/a" if v is None else f"{v:.2f} %"


def print_table(s: dict) -> None:
    t, r = s["table_4_10"], s["reliability"]
    o, g = s["optimisation"], s["target"]
    target_label = f"meets Pc = {_pct(100 * g['max_failure_rate'])} (<= {g['allowed_failures']} failed)"
    lines = [
        f"{s['run_id']}: optimum of {s['optimize_run_id']} (f = {s['objective_mm']:.4f} mm) re-sampled with "
        f"{s['samples']} fresh samples (seed {s['seed']}, optimisation seed {s['optimize_seed']}) at "
        f"{s['step_deg']:g}° steps in {s['wall_seconds']:.1f} s",
        "",
        f"  {_ljust('thesis Table 4-10 layout', 36)}{'kinematic error':>20}{'backlash':>20}",
        f"  {_ljust('failures (未達目標數量)', 36)}{t['n_ke_failures']:>20}{t['n_backlash_failures']:>20}",
        f"  {_ljust('reliability (可靠度)', 36)}{_pct(t['ke_reliability_pct']):>20}{_pct(t['backlash_reliability_pct']):>20}",
        f"  {_ljust('failure rate, 95 % Wilson interval', 36)}"
        f"{_interval(r['ke_failure_rate_lower'], r['ke_failure_rate_upper']):>20}"
        f"{_interval(r['backlash_failure_rate_lower'], r['backlash_failure_rate_upper']):>20}",
        f"  {_ljust('largest max value, arcsec', 36)}{_num(t['max_max_ke_arcsec']):>20}{_num(t['max_max_backlash_arcsec']):>20}",
        f"  {_ljust('failures in the optimisation', 36)}{o['n_ke_failures']:>20}{o['n_backlash_failures']:>20}"
        f"   ({o['samples']} samples, {o['step_deg']:g}° steps)",
        f"  {_ljust(target_label, 36)}"
        f"{_met(g['ke_met']):>20}{_met(g['backlash_met']):>20}",
        f"  interfering samples: {t['n_interfering']}",
        "",
        f"results: {s['results_run_id']}   (cyclo query verification --param run_id={s['results_run_id']})",
    ]
    typer.echo("\n".join(lines))


def _met(ok: bool) -> str:
    return "yes" if ok else "NO"


def _interval(lo, hi) -> str:
    return "n/a" if lo is None else f"[{100 * lo:.2f}, {100 * hi:.2f}] %"


def _num(v) -> str:
    return "n/a" if v is None else f"{v:.1f}"


def verify_command(
    run: Annotated[str, typer.Argument(help="Id of a committed `cyclo optimize` run.")],
    samples: Annotated[int, typer.Option(min=1, help="Fresh Monte Carlo samples (thesis: 2000).")] = 2000,
    step_deg: Annotated[float, typer.Option(min=1e-9, help="Input step, deg (thesis: 1; the optimisation used 10).")] = 1.0,
    seed: Annotated[Optional[int], typer.Option(min=0, help="Seed of the fresh draws (default: derived from the optimisation seed, a different stream). Recorded.")] = None,
    threads: Annotated[Optional[int], typer.Option(min=1, help="Worker threads (default: every core).")] = None,
    max_failures: Annotated[Optional[int], typer.Option(min=0, help="Exit 3 if KE or backlash failures exceed this (default: never).")] = None,
    lake: LakeOption = None,
    executor: ExecutorOption = None,
    scheduler: SchedulerOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON summary on stdout; no progress bar.")] = False,
) -> None:
    """Verify an optimum: re-sample its tolerance zones with fresh draws and count failures (thesis Table 4-10).

    Writes a `sample` run, an `evaluate` run and a `verify` run linking them to RUN; the counts come from the verification and reliability queries over the results.
    """
    from ..optimize.verify import verify

    the_lake = Lake(lake)
    try:
        if not the_lake.has_run(run):
            fail(f"RUN {run!r}: no committed run of that id in the lake at {the_lake.root} (see `cyclo query runs`)")
        with cli_executor(None, executor, scheduler, threads) as ex:
            s = verify(the_lake, run, samples=samples, step_deg=step_deg, seed=seed, threads=threads,
                       progress=not as_json, executor=ex)
    except (ConfigError, LakeError, ValueError) as exc:
        fail(str(exc))
    except KeyboardInterrupt:
        fail("interrupted: the verification was not recorded (earlier runs are intact)", code=130)
    if as_json:
        typer.echo(json.dumps(s, default=str))
    else:
        print_table(s)
    if max_failures is not None and max(s["n_ke_failures"], s["n_backlash_failures"]) > max_failures:
        raise typer.Exit(EXIT_TARGET_NOT_MET)
