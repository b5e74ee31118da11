"""``cyclo sensitivity``: thesis §3.3 sweeps and user sweeps into the lake, slopes, contributions, figures."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Optional

import typer

from engine.analysis import SOLVERS

from ..support.jsonable import json_ready
from ..lake import Lake, LakeError
from .common import checked_run_id, ExecutorOption, LakeOption, SchedulerOption, bad_input_exits, cli_executor, fail


def _list_text() -> str:
    from ..jobs.sensitivity.parameters import PARAMETERS
    from ..jobs.sensitivity.thesis import THESIS_DEFINITIONS, thesis_sweep

    lines = ["Built-in sweeps (thesis §3.3; --thesis NAME, or --all for every one):"]
    for name in THESIS_DEFINITIONS:
        s = thesis_sweep(name)
        lines.append(f"  {name:22s} {s.n_points:4d} points  {s.source}")
    lines.append("Parameters a sweep file may vary ([[axis]] parameter = ...):")
    scopes = {"pin": "per pin", "disk": "per disk", "output_pin": "per output pin", "hole": "per hole"}
    for p in PARAMETERS.values():
        lines.append(f"  {p.name:22s} {p.unit:4s} {scopes.get(p.scope, ''):15s}{p.description}")
    lines.append("Per-disk parameters act on every disk of an assembly unless the axis lists disks = [...];"
                 " output pin and hole parameters need an assembly base case with an output section"
                 " (data/examples/sweeps/two_disk_new_errors.toml).")
    return "\n".join(lines)


def _specs(all_: bool, thesis: list[str], sweep_files: list[Path]):
    from ..jobs.sensitivity.spec import load_sweep_files
    from ..jobs.sensitivity.thesis import THESIS_DEFINITIONS, thesis_sweep, thesis_sweeps

    specs = thesis_sweeps() if all_ else []
    for name in thesis:
        if name not in THESIS_DEFINITIONS:
            fail(f"--thesis: unknown sweep {name!r} (known: {', '.join(THESIS_DEFINITIONS)})")
        if not all_:
            specs.append(thesis_sweep(name))
    for p in sweep_files:
        specs.extend(load_sweep_files(p))
    return specs


def _check_override(specs, override) -> None:
    """Input-grid options checked against every sweep, errors naming the option."""
    from engine.analysis import input_grid_deg

    for flag, v in (("--start-deg", override.start_deg), ("--stop-deg", override.stop_deg),
                    ("--step-deg", override.step_deg)):
        if v is not None and not math.isfinite(v):
            fail(f"{flag}: must be finite, got {v}")
    if override.step_deg is not None and override.step_deg <= 0:
        fail(f"--step-deg: must be positive, got {override.step_deg}")
    for s in specs:
        grid, _ = override.apply(s)
        try:
            input_grid_deg(**grid)
        except ValueError as exc:
            fail(f"{s.origin}: input grid with the command-line options: {exc}")


def _print_slopes(fits) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    t = Table(title="Sensitivity: regression slope of max KE and max backlash (queries/sensitivity.sql)")
    for col in ("sweep", "parameter", "side", "range", "n", "KE slope", "R² KE", "BL slope", "R² BL"):
        t.add_column(col, justify="right" if col not in ("sweep", "parameter", "side") else "left")

    def f(v, spec=".4g"):
        return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)

    for r in fits.iter_rows(named=True):
        per, unit = {"mm": ("um", "″/µm"), "rad": ("mrad", "″/mrad")}.get(r["unit"], ("deg", "″/°"))
        t.add_row(r["sweep_name"], escape(r["target"]), r["side"],
                  f"{f(r['value_min'])}…{f(r['value_max'])} {r['unit']}",
                  str(r["n_points"]) + (f" ({r['n_interfering']} interfering, left out)" if r["n_interfering"] else ""),
                  f"{f(r[f'slope_ke_arcsec_per_{per}'])} {unit}", f(r["r2_ke"], ".5f"),
                  f"{f(r[f'slope_backlash_arcsec_per_{per}'])} {unit}", f(r["r2_backlash"], ".5f"))
    Console(width=160).print(t)


def _print_one_disk(rows) -> None:
    """The assembly's slopes beside the same error's on disk 1 alone (queries/sensitivity_one_disk.sql)."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    t = Table(title="Two disks vs disk 1 alone: regression slopes (queries/sensitivity_one_disk.sql); "
                    "cancels: the other disk masks the error, adds: the disks add it")
    for col in ("sweep", "error", "unit", "KE", "KE one disk", "KE verdict", "BL", "BL one disk", "BL verdict"):
        t.add_column(col, justify="right" if col in ("KE", "KE one disk", "BL", "BL one disk") else "left")

    def f(v):
        return "–" if v is None or not math.isfinite(v) else f"{v:+.3f}"

    for r in rows.iter_rows(named=True):
        t.add_row(r["sweep_name"], escape(r["target"]), r["slope_unit"], f(r["slope_ke"]), f(r["slope_ke_one_disk"]),
                  r["verdict_ke"] or "–", f(r["slope_backlash"]), f(r["slope_backlash_one_disk"]),
                  r["verdict_backlash"] or "–")
    Console(width=160).print(t)


def _print_contribution(contrib) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    t = Table(title=f"Share of the variance (queries/contribution.sql), samples of {contrib['source_run_id'][0]}")
    for col in ("response", "rank", "error", "share", "cumulative", "what"):
        t.add_column(col)
    for r in contrib.iter_rows(named=True):
        t.add_row(r["response"], str(r["pareto_rank"]), escape(r["error"]), f"{r['share_pct']:.1f} %",
                  f"{r['cumulative_share_pct']:.1f} %", escape(r["description"]))
    Console(width=160).print(t)


def _show_run(lake: Lake, rid: str, as_json: bool) -> dict:
    """The summary entry of a sensitivity or contribution run (printed unless ``as_json``)."""
    from ..jobs.sensitivity.queries import run_query

    kind = lake.run_info(rid)["kind"]
    entry = {"run_id": rid, "kind": kind}
    if kind == "sensitivity":
        fits = run_query(lake, "sensitivity", run_id=rid)
        entry["slopes"] = fits.to_dicts()
        one_disk = run_query(lake, "sensitivity_one_disk", run_id=rid)
        if one_disk.height:
            entry["one_disk"] = one_disk.to_dicts()
        if not as_json:
            typer.echo(f"sensitivity run {rid}")
            _print_slopes(fits)
            if one_disk.height:
                _print_one_disk(one_disk)
    elif kind == "contribution":
        contrib = run_query(lake, "contribution", run_id=rid)
        entry["contributions"] = contrib.to_dicts()
        if not as_json:
            typer.echo(f"contribution run {rid}")
            _print_contribution(contrib)
    else:
        from ..views.diagnose import with_article

        fail(f"--run: {rid!r} is {with_article(kind)} run; give a sensitivity or contribution run "
             f"(for a Monte Carlo run use --contribution {rid})")
    return entry


@bad_input_exits(LakeError, ValueError, FileNotFoundError)
def sensitivity_command(
    all_: Annotated[bool, typer.Option("--all", help="Run every sweep of thesis §3.3 (Tables 3-5 … 3-10, the four position-degree classes of Fig. 3-26) in one run.")] = False,
    thesis: Annotated[Optional[list[str]], typer.Option("--thesis", help="One built-in sweep by name (repeatable; see --list).")] = None,
    sweep: Annotated[Optional[list[Path]], typer.Option("--sweep", help="A sweep TOML file: one or two parameters, range, step, base case, or several [[sweep]] tables (repeatable; examples in data/examples/sweeps/).")] = None,
    contribution: Annotated[Optional[list[str]], typer.Option("--contribution", help="A sample or evaluate run: write each error's share of the variance of max KE / max BL as a new contribution run (repeatable).")] = None,
    run: Annotated[Optional[list[str]], typer.Option("--run", help="An existing sensitivity or contribution run to print and report (repeatable).")] = None,
    form_deviation: Annotated[Optional[str], typer.Option("--form-deviation", help="An evaluate run of a measured lot (or its ingest run): each reducer evaluated on its disk's trace, its residual form deviation beside its max KE, max backlash and failures (queries/form_deviation.sql).")] = None,
    report: Annotated[Optional[Path], typer.Option("--report", help="Write sensitivity.html and the PNG figures of the runs to this directory.")] = None,
    solver: Annotated[Optional[str], typer.Option(help="exact or tpdpm for every sweep (default: each sweep's own, exact).")] = None,
    start_deg: Annotated[Optional[float], typer.Option(help="First input crank angle, deg, for every sweep (default: the sweep's base case, 0).")] = None,
    stop_deg: Annotated[Optional[float], typer.Option(help="Last input angle, deg, inclusive (default 360).")] = None,
    step_deg: Annotated[Optional[float], typer.Option(help="Input step, deg (default 1, the thesis's analysis step).")] = None,
    threads: Annotated[Optional[int], typer.Option(help="Evaluation threads (default: all cores).")] = None,
    executor: ExecutorOption = None,
    scheduler: SchedulerOption = None,
    run_id: Annotated[Optional[str], typer.Option(callback=checked_run_id, help="Id of the new sensitivity run (default <kind>-<UTC time>-<hash>); an existing run of that id is replaced.")] = None,
    lake: LakeOption = None,
    list_: Annotated[bool, typer.Option("--list", help="List the built-in sweeps and the parameters a sweep file may vary, then exit.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print only one JSON object on stdout (run ids, slopes, contributions); no progress bar.")] = False,
) -> None:
    """Sensitivity of max kinematic error and max backlash to each manufacturing error (thesis §3.3).

    Each sweep point is a reducer evaluated by the exact solver over 0–360° in 1° steps (the thesis's grid).

    All sweeps of one call become one `sensitivity` lake run (tables samples, results, sweep_points).

    Printed: slopes of queries/sensitivity.sql in arcsec per µm (per degree for angles, per mrad for the eccentric phase) with R², over the sweep and on each side of the base value; for assembly sweeps with compare_one_disk, each slope beside disk 1 alone's (queries/sensitivity_one_disk.sql).

    --contribution RUN ranks the errors of a Monte Carlo run by their share of the variance (queries/contribution.sql).

    Examples: cyclo sensitivity --all --report reports/sensitivity; cyclo sensitivity --sweep data/examples/sweeps/fp_vs_crank_eccentricity.toml; cyclo sensitivity --contribution RUN; cyclo query sensitivity.

    Exit codes: 0 done, 2 bad sweep, config or option, 130 interrupted.
    """
    from ..jobs.sensitivity.contribution import contribution_run
    from ..views.sensitivity_report import write_report
    from ..jobs.sensitivity.run import InputOverride, run_sweeps

    if list_:
        typer.echo(_list_text())
        return
    thesis, sweep, contribution, run = thesis or [], sweep or [], contribution or [], run or []
    if solver is not None and solver not in SOLVERS:
        fail(f"--solver: must be {' or '.join(SOLVERS)}, got {solver!r}")
    if threads is not None and threads < 1:
        fail(f"--threads: must be >= 1, got {threads}")
    if not (all_ or thesis or sweep or contribution or run or form_deviation):
        fail("nothing to do: give --all, --thesis NAME, --sweep FILE, --contribution RUN, --run RUN or --form-deviation RUN "
             "(see cyclo sensitivity --help and --list)")
    the_lake = Lake(lake)
    specs = _specs(all_, thesis, sweep)
    override = InputOverride(start_deg, stop_deg, step_deg, solver)
    _check_override(specs, override)
    for rid in run:
        if not the_lake.has_run(rid):
            fail(f"--run: run {rid!r} is not in the lake at {the_lake.root}")
    new_runs = []
    if specs:
        with cli_executor(None, executor, scheduler, threads) as ex:
            new_runs.append(run_sweeps(the_lake, specs, run_id=run_id, override=override, threads=threads,
                                       progress=not as_json, executor=ex))
    new_runs.extend(contribution_run(the_lake, source) for source in contribution)
    summary: dict = {"lake": str(the_lake.root),
                     "runs": [_show_run(the_lake, rid, as_json) for rid in [*new_runs, *run]]}
    if form_deviation is not None:
        from ..jobs.form_deviation import form_deviation_summary, form_deviation_text
        from ..views.report import resolve_results_run

        if not the_lake.has_run(form_deviation):
            fail(f"--form-deviation: run {form_deviation!r} is not in the lake at {the_lake.root}")
        summary["form_deviation"] = form_deviation_summary(the_lake, resolve_results_run(the_lake, form_deviation))
        if not as_json:
            typer.echo(form_deviation_text(summary["form_deviation"]))
    if report is not None:
        page = write_report(the_lake, [e["run_id"] for e in summary["runs"]], report)
        summary["report"] = str(page)
        if not as_json:
            typer.echo(f"report written to {page}")
    if as_json:
        typer.echo(json.dumps(json_ready(summary), default=str, allow_nan=False))
