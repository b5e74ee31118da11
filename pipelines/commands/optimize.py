"""``cyclo optimize``: reliability-based tolerance optimisation with DIRECT (thesis Ch. 4)."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..support.jsonable import json_ready
from ..settings.config import ConfigError
from ..lake import Lake, LakeError
from ..support.progress import optimize_progress
from .recommendation_text import drawing_lines, plan_lines
from .common import checked_run_id, EXIT_TARGET_NOT_MET, ExecutorOption, LakeOption, SchedulerOption, cli_executor, fail


def result_summary(result) -> dict:
    """The JSON summary of a run (also what the text summary prints)."""
    from ..jobs.optimize.problem import maxima_method, split_design_vector
    from ..model.bounds import max_allowed_failures

    c, best = result.config, result.best
    out = {
        "run_id": result.run_id, "problem_class": c.problem_class, "driver": c.driver,
        "samples": c.samples, "seed": c.seed, "step_deg": c.input.step_deg,
        "evaluations": len(result.records), "n_feasible": result.n_feasible, "n_hot_start": result.n_hot_start,
        "n_samples_evaluated": sum(e.n_samples_evaluated for e, _, _ in result.records),
        "wall_seconds": result.wall_seconds,
        "compute_seconds": math.fsum(e.seconds for e, _, _ in result.records),
        "driver_message": result.driver_message, "committed": result.committed, "optimum": None,
        "maxima_method": maxima_method(c).label, "max_failure_rate": c.max_failure_rate,
        "confidence": c.confidence, "allowed_failures": max_allowed_failures(c.samples, c.max_failure_rate, c.confidence),
        "n_refined": sum(e.n_refined for e, _, _ in result.records), "recommendation": None,
        "stream": result.stream_note,
    }
    if (summary := c.reducer.summary()) is not None:
        out["assembly"] = summary
    if best is not None:
        tol, mod = split_design_vector(c, best.x)
        out["optimum"] = {
            "evaluation_index": result.best_index, "objective_mm": best.objective_mm,
            "tolerance_zones_mm": tol.as_dict(), "dRp_mm": mod.dRp, "dRrp_mm": mod.dRrp,
            "n_ke_failures": best.n_ke_failures, "n_backlash_failures": best.n_backlash_failures,
            "worst_max_ke_arcsec": json_ready(best.worst_ke_arcsec),
            "worst_max_backlash_arcsec": json_ready(best.worst_backlash_arcsec),
        }
    if getattr(result, "plan", None) is not None:
        out["plan"] = result.plan.as_dict()
        out["attempts"], out["stream_allowance"] = result.attempts, result.stream_allowance
    rec = result.recommendation
    if rec is not None:
        v = rec.verification
        out["recommendation"] = {
            "objective_mm": rec.objective_mm, "tolerance_zones_mm": rec.tolerances.as_dict(),
            "dRp_mm": rec.modification.dRp, "dRrp_mm": rec.modification.dRrp, "zone_step_mm": c.zone_step_mm,
            "it_grades": it_grades(c, rec.tolerances), "drawing": drawing_form(c, rec.tolerances),
            "repair_steps": rec.steps, "rounded_objective_mm": rec.rounded_objective_mm,
            "objective_path": rec.objective_path(None if best is None else best.objective_mm, c.zone_step_mm),
            "verdict": rec.verdict, "verifications": [w.as_dict() for w in rec.verifications],
            "plan": None if v is None or v.plan is None else v.plan.as_dict(),
            "claims": [] if v is None else [v.mode_text(v.ke), v.mode_text(v.backlash)],
        }
    return out


def it_grades(c, tol) -> dict:
    """ISO 286-1 grade of each size-type zone (a radius: the diameter tolerance 2·TZ at the nominal 2·R)."""
    return {d["zone"]: d["it_grade"] for d in drawing_form(c, tol) if d["kind"] == "size"}


def drawing_form(c, tol) -> list[dict]:
    """Every zone of ``tol`` as a drawing states it (``pipelines.jobs.reliability.drawing``)."""
    from ..jobs.reliability.drawing import drawing_callouts

    return [d.as_dict() for d in drawing_callouts(tol.as_dict(), c.design, c.registry, c.assembly)]


def _arcsec(v) -> str:
    return "n/a" if v is None else f"{v:.1f}″"


def print_summary(s: dict, lake_opt: str) -> None:
    a = s.get("assembly")
    lines = [f"{s['run_id']}: class {s['problem_class']}, {s['driver']}, {s['evaluations']} evaluations "
             f"x N = {s['samples']} reducers ({s['maxima_method']} maxima, seed {s['seed']}) in {s['wall_seconds']:.1f} s"
             + (f" ({s['n_hot_start']} from the journal of an interrupted run)" if s["n_hot_start"] else "")]
    if a is not None:
        lines.append(f"  assembly: {a['disks']} disk(s), " + (f"{a['nw']} output pins" if a["nw"] else "ideal output"))
    if s.get("plan") is None:
        lines.append(f"  feasible = each mode's {100 * s['confidence']:g} % Clopper–Pearson bound ≤ Pc = "
                     f"{s['max_failure_rate']:g} (≤ {s['allowed_failures']} failures of {s['samples']})")
    lines.append(f"  {s['stream']}")
    lines.append(f"  feasible points {s['n_feasible']}, reducers evaluated {s['n_samples_evaluated']} "
                 f"(of {s['evaluations'] * s['samples']} in full passes), refined {s['n_refined']}")
    if s.get("plan") is not None:
        p = s["plan"]
        lines.append(f"  verification plan per attempt: n = {p['n']}, c = {p['c']} (AQL {p['aql']:g}, LTPD {p['ltpd']:g}, "
                     f"α {p['producer_risk']:g}, β {p['consumer_risk']:.3g} = 5 % over {s['attempts']} attempts); "
                     f"accepted on the stream: ≤ {s['stream_allowance']} failures per mode")
    o = s["optimum"]
    if o is None and s["driver"] == "margin":
        lines.append("  no feasible point found: not even the lower corner of the box meets the stream allowance; "
                     "nothing to recommend")
    elif o is None:
        lines.append("  no feasible point found on the N reducers (exit 3): the repair starts from the least "
                     "infeasible point, for information only")
    else:
        lines.append(f"  driver's optimum (evaluation {o['evaluation_index']}): f = Σ w·TZ = {o['objective_mm']:.4f} mm "
                     f"(thesis prints −f)")
    r = s["recommendation"]
    if r is not None:
        lines.append(f"  recommendation f = {r['objective_mm']:.4f} mm ({r['objective_path']})")
        units = s.get("assembly", {}).get("zone_units", {})
        lines.append("  tolerance zones, mm: " + ", ".join(f"{k} {v:.4f}" for k, v in r["tolerance_zones_mm"].items()
                                                           if units.get(k, "mm") == "mm"))
        if any(u != "mm" for u in units.values()):
            lines.append("  angle zones, rad: " + ", ".join(f"{k} {r['tolerance_zones_mm'][k]:.6f}"
                                                           for k, u in units.items() if u != "mm"))
        lines += drawing_lines(r["drawing"])
        lines.append(f"  modification: dRp {r['dRp_mm']:.4f} mm, dRrp {r['dRrp_mm']:.4f} mm")
        if r.get("plan"):

            lines += plan_lines(r["plan"])
        for v in r["verifications"]:
            curtailed = f", curtailed after {v['n']:,}" if v.get("is_curtailed") else ""
            lines.append(f"  fresh verification {v['attempt']} (f = {v['objective_mm']:.4f} mm, seed {v['seed']}"
                         f"{curtailed}): KE {v['ke']['failures']}, backlash {v['backlash']['failures']} failures: "
                         f"{v['verdict']}")
        lines += [f"    {c}" for c in r["claims"]]
        lines.append(f"next: cyclo verify {s['run_id']}{lake_opt}   (another fresh stream, recorded with these)")
        if r["verdict"] is not None:
            lines.append(f"verdict: {r['verdict']}")
    typer.echo("\n".join(lines))


def _replay(the_lake: Lake, replay_run: str, as_json: bool) -> None:
    """``--replay RUN``: re-drive over RUN's recorded evaluations; exit 1 unless the optimum is the same."""
    from ..jobs.optimize.runner import HotStartMismatch, replay

    try:
        original = the_lake.read("optimize_results", replay_run).to_dicts()
        if not original:
            fail(f"--replay {replay_run}: no committed optimize run of that id in the lake at {the_lake.root}")
        result = replay(the_lake, replay_run)
    except (LakeError, ValueError, HotStartMismatch) as exc:
        fail(f"--replay {replay_run}: {exc}")
    same = result.best_index == original[0]["best_evaluation_index"]
    s = result_summary(result) | {"replay_matches": same}
    typer.echo(json.dumps(s) if as_json else
               f"replayed {replay_run}: {len(result.records)} recorded evaluations, no computing; optimum "
               f"{'identical' if same else 'DIFFERENT'} (evaluation {result.best_index})")
    if not same:
        raise typer.Exit(1)


def optimize_command(
    config: Annotated[Optional[Path], typer.Option("--config", "-c", help="TOML file with sections design, modification, limits, sampling, optimize, optimize_bounds, optimize_weights (see data/examples/optimize_*.toml). Missing keys take the thesis values (class 1 set 1, Ns 1000, 10° steps, 500 evaluations).")] = None,
    set_: Annotated[Optional[list[str]], typer.Option("--set", help="Override a config key, e.g. --set optimize.evaluations=100 (repeatable; wins over the file).")] = None,
    evaluations: Annotated[Optional[int], typer.Option(min=1, help="DIRECT budget: Monte Carlo passes (overrides optimize.evaluations).")] = None,
    samples: Annotated[Optional[int], typer.Option(min=1, help="N, reducers per point (overrides optimize.samples; must be able to demonstrate Pc).")] = None,
    maxima: Annotated[Optional[str], typer.Option(help="refined (default) or grid (the thesis's, of sampling.step_deg) (overrides sampling.maxima).")] = None,
    seed: Annotated[Optional[int], typer.Option(min=0, help="Seed of the common random numbers (overrides sampling.seed). Same config + seed = same optimum.")] = None,
    driver: Annotated[Optional[str], typer.Option(help="margin (margin-guided search on the zone grid, verified under a sampling plan; the bundled class 1/2 examples), scipy-direct (default), scipy-direct-l or nlopt-orig-direct.")] = None,
    fresh: Annotated[bool, typer.Option("--fresh", help="Ignore the journal of an interrupted run of this problem and start over (default: resume it without recomputing).")] = False,
    replay_run: Annotated[Optional[str], typer.Option("--replay", help="Re-run the driver over a committed run's recorded evaluations, computing nothing, and check the same optimum comes out.")] = None,
    run_id: Annotated[Optional[str], typer.Option(callback=checked_run_id, help="Id of the run to write (default optimize-<UTC time>-<hash>); an existing run of that id is replaced.")] = None,
    lake: LakeOption = None,
    executor: ExecutorOption = None,
    scheduler: SchedulerOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON summary on stdout; no progress display.")] = False,
    replace: Annotated[bool, typer.Option("--replace", help="Run again even when a committed optimize run has the same config and seed (default: a no-op naming it).")] = False,
) -> None:
    """Cheapest tolerance zones (class 2: and profile modification) keeping KE and backlash failures ≤ Pc.

    Maximises f = Σ w·TZ (thesis Eq. 4.3/4.5) subject to N_fKE/Ns ≤ Pc and N_fBL/Ns ≤ Pc (Eq. 4.1–4.2) with DIRECT. Every Monte Carlo pass reuses the same standard draws (common random numbers), so the constraints are deterministic.

    A point is feasible only when the one-sided Clopper–Pearson upper bound of each failure rate (KE counting interference; backlash) over N common-random-number reducers is ≤ Pc ([optimize] samples = "auto": N = 29 956 for Pc = 1e-4); the pass stops as soon as a point is decided. The optimum is rounded down to [optimize] zone_step_mm, verified on fresh reducers and backed off until it passes; the run's optimize_results row is that recommendation (`cyclo verify RUN` checks it again).

    driver = "margin": the stream has at least the verification plan's n reducers (n, c from Pc, margin 0.5, α 10 %, β 5 % split over 3 attempts: n = 355 674, c = 23 at Pc = 1e-4); a point is accepted when each mode has at most the failures with which the stream alone shows p ≤ AQL at 95 % (room for the selection bias). The search steers with per-reducer margin models (min clearance, KE and backlash margins, linear in the zones) and judges with exact decisions, most critical reducers first. Each verification attempt draws its own fresh stream; a FAIL backs off along the failing reducers' margin gradient per unit weight (docs: pipelines/jobs/optimize/margin.py). Journalled: an interrupted run resumes from its last completed exact pass (--fresh: start over).

    Each evaluation is journalled as it completes: after a crash or Ctrl-C, the same command resumes without recomputing. The run is committed to the lake at the end; --json prints its run id.

    Exit codes: 0 recommendation passed; 3 no feasible point found (said so, whatever a back-off from the least infeasible point gives), or no recommendation passed fresh verification; 2 bad input; 130 interrupted.
    """
    from ..jobs.optimize.config import load_optimize_config
    from ..jobs.optimize.recorder import JournalBusy
    from ..jobs.optimize.runner import HotStartMismatch, optimize, progress_budget

    the_lake = Lake(lake)
    lake_opt = f" --lake {lake}" if lake else ""
    if replay_run is not None:
        _replay(the_lake, replay_run, as_json)
        return
    overrides = [f"optimize.evaluations={evaluations}"] if evaluations is not None else []
    overrides += [f"optimize.samples={samples}"] if samples is not None else []
    overrides += [f'sampling.maxima="{maxima}"'] if maxima is not None else []
    overrides += [f"sampling.seed={seed}"] if seed is not None else []
    overrides += [f'optimize.driver="{driver}"'] if driver is not None else []
    try:
        cfg, problem = load_optimize_config(config, [*(set_ or []), *overrides])
    except (ConfigError, ValueError) as exc:
        fail(str(exc))
    if not replace and not fresh:
        try:
            earlier = _identical_run(the_lake, problem)
        except LakeError as exc:
            fail(str(exc))
        if earlier is not None:
            _report_identical(the_lake, earlier, as_json, lake_opt)
            return
    label = f"optimize class {problem.problem_class}"
    budget, unit = progress_budget(problem)
    try:
        with cli_executor(cfg, executor, scheduler, problem.threads) as ex, \
                optimize_progress(not as_json, budget, label, unit) as update:
            result = optimize(problem, the_lake, on_progress=update, fresh=fresh, run_id=run_id, executor=ex)
    except JournalBusy as exc:
        fail(str(exc))
    except HotStartMismatch as exc:
        fail(f"cannot resume the interrupted run: {exc}; rerun with --fresh")
    except LakeError as exc:
        fail(str(exc))
    except KeyboardInterrupt:
        fail("interrupted: every finished evaluation is journalled; run the same command again to resume "
             "(--fresh to start over)", code=130)
    s = result_summary(result)
    if as_json:
        typer.echo(json.dumps(s))
    else:
        print_summary(s, lake_opt)
    rec = result.recommendation
    if rec is None or rec.verdict == "FAIL" or result.best is None:
        raise typer.Exit(EXIT_TARGET_NOT_MET)


def _identical_run(lake: Lake, problem) -> str | None:
    """The committed optimize run of exactly this config and seed (its rerun would write the same rows)."""
    from ..jobs.optimize.runner import RUN_KIND

    if not lake.runs_dir.is_dir():
        return None
    return lake.identical_run(RUN_KIND, {**problem.as_dict(), "fingerprint": problem.fingerprint()}, problem.seed)


def _report_identical(lake: Lake, run_id: str, as_json: bool, lake_opt: str) -> None:
    """A rerun of a committed optimisation: name the run, write nothing; exit as its verdict did."""
    row = lake.read("optimize_results", run_id).to_dicts()
    verdict = row[0].get("verify_verdict") if row else None
    if as_json:
        typer.echo(json.dumps({"run_id": run_id, "status": "already_committed", "verify_verdict": verdict}))
    else:
        typer.echo(f"{run_id}: already in the lake with the same config and seed; nothing was run or written "
                   f"(`cyclo query optimize_summary{lake_opt}`; --replace runs it again)")
    if verdict != "PASS":
        raise typer.Exit(EXIT_TARGET_NOT_MET)
