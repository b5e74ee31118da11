"""``cyclo show SERIAL`` and ``cyclo export-case SERIAL``: one reducer's parts, maxima and curves."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..model.reducer import Reducer
from ..views.diagnose import decimals_apart, interference_text
from ..support.jsonable import json_ready
from ..lake import Lake, LakeError
from .common import LakeOption, bad_input_exits, fail


REF_HELP = "Reducer serial (that of --lot, else the newest evaluated run holding it, else the newest), or RUN:INDEX (sample index in a samples or results run)."
LOT_HELP = "The lot (its name, or its ingest run id) whose reducer of this serial to take, when several lots hold it."


def _num(v, fmt=".1f") -> str:
    return "—" if v is None or v != v else format(v, fmt)


@bad_input_exits(LakeError, ValueError)
def show_command(
    reducer: Annotated[str, typer.Argument(help=REF_HELP)],
    plot: Annotated[Optional[Path], typer.Option(help="Write the recomputed KE and backlash curves to this PNG.")] = None,
    step_deg: Annotated[Optional[float], typer.Option(help="Input step of the recomputed curves, deg (default: that of the newest evaluation, else 1).")] = None,
    all_parts: Annotated[bool, typer.Option("--all", help="List every part deviation, not only those outside or nearest their zones.")] = False,
    lot: Annotated[Optional[str], typer.Option("--lot", help=LOT_HELP)] = None,
    lake: LakeOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON object: identity, maxima, deviations and curves.")] = False,
) -> None:
    """One reducer's story: its parts and their deviations against the tolerance zones (±TZ/2),
    its recorded maxima, and its KE / backlash curves recomputed from the stored part dimensions.

    Exit codes: 0 shown, 2 unknown reducer or bad option.
    """
    from ..support.outputs import check_output_file, write_output
    from ..views.reducer_story import recomputed_maxima, refined_marks, story

    if plot is not None:  # before any work; a name without .png would get one appended by matplotlib
        check_output_file(plot, "--plot", suffix=".png", make_folders=True)
    the_lake = Lake(lake).require()
    s = story(the_lake, reducer, step_deg=step_deg, lot=lot)
    loaded = None  # the loaded summary of an evaluation with [loaded] (docs/loaded.md)
    if s["results"] and s["results"].get("loaded_maxima_method"):
        from ..views.loaded_output import lake_summary_lines, loaded_failure_modes, loaded_limits

        limits = loaded_limits(the_lake, s["results"]["run_id"])
        loaded = {"limits": limits, "failure_modes": loaded_failure_modes(s["results"], limits),
                  "lines": lake_summary_lines(s["results"], limits)}
    a, devs = s["analysis"], s["deviations"]
    if plot is not None:
        from ..views.plots import plot_curves

        name, r = s["serial"] or reducer, s["results"] or {}
        maxima = refined_marks(s, name)
        Path(plot).parent.mkdir(parents=True, exist_ok=True)
        write_output(plot, lambda tmp: plot_curves({name: a}, tmp, limits_arcsec=(r.get("ke_limit_arcsec"),
                                                                                 r.get("backlash_limit_arcsec")),
                                                   maxima=maxima), "--plot")
    if as_json:
        out = {k: s[k] for k in ("serial", "sample_run_id", "sample_index", "lot", "solver", "grid_deg", "profile_model",
                                 "zones_source", "held_by")}
        out["results"] = json_ready(s["results"])
        out["recomputed"] = recomputed_maxima(s)
        out["deviations"] = json_ready(devs.drop("sample_index", "serial").to_dicts())
        out |= json_ready(Reducer.summary_json(s.get("assembly")))
        if loaded is not None:
            out["loaded"] = {"limits": loaded["limits"], "failure_modes": loaded["failure_modes"]}
        if plot is not None:
            out["plot"] = str(plot)
        typer.echo(json.dumps(json_ready(out)))
        return
    r = s["results"]
    name = s["serial"] or reducer
    lines = [f"reducer {name}" + (f", lot {s['lot']}" if s["lot"] else "")
             + f" (sample {s['sample_index']} of {s['sample_run_id']})"]
    if len(s["held_by"]) > 1:  # the same serial in several lots: say which one this is, and how to take another
        from ..views.reducer_story import held_text

        lines.append(f"  this serial is in {len(s['held_by'])} runs: {held_text(s['held_by'])}; shown: "
                     + ("the one of --lot" if lot else "the newest evaluated") + " (--lot NAME or --lot RUN to choose)")
    if r:
        lines.append(f"  {s['verdict']} in {r['run_id']}: max KE {_num(r['max_ke_arcsec'])}″ (limit "
                     f"{_num(r['ke_limit_arcsec'], 'g')}), max backlash {_num(r['max_backlash_arcsec'])}″ (limit "
                     f"{_num(r['backlash_limit_arcsec'], 'g')}), "
                     + interference_text(r)
                     + f", min clearance {_num(1e3 * r['min_clearance_mm'])} µm")
    else:
        lines.append("  not evaluated yet (cyclo evaluate " + s["sample_run_id"] + ")")
    if loaded is not None:
        lines += loaded["lines"]
    g = s["grid_deg"]
    on = Reducer.trace_note(s["profile_model"])
    lines.append(f"  recomputed ({s['solver']}, {g[0]:g}..{g[1]:g} step {g[2]:g}°{on}): max KE {_num(a.max_ke_arcsec)}″, "
                 f"max backlash {_num(a.max_backlash_arcsec)}″, "
                 + (f"interfering at {a.n_interfering_angles} of {a.input_deg.size} angles of this grid"
                    if a.interference else "no interference")
                 + f", min clearance {_num(1e3 * a.min_clearance_mm)} µm")
    if s["refined"] is not None:
        ref = s["refined"]
        lines.append(f"  over the continuous input angle (refined): max KE {_num(float(ref['max_ke_arcsec'][0]))}″, "
                     f"max backlash {_num(float(ref['max_backlash_arcsec'][0]))}″, "
                     f"min clearance {_num(1e3 * float(ref['min_clearance_mm'][0]))} µm")
    lines += Reducer.summary_lines(s.get("assembly"))
    outside = devs.filter(devs["is_outside_zone"])
    shown = devs if all_parts else (outside if outside.height else devs.head(3))
    title = "every part deviation" if all_parts else (
        (f"{outside.height} part deviations outside their zones" if outside.height != 1 else
         "1 part deviation outside its zone") if outside.height else
        "no part deviation outside its zone; the nearest")
    lines.append(f"  {title} (µm, zone ±TZ/2; a traced disk's form p-p against its whole [form] zone):")
    lines.append(f"  zones from: {s['zones_source']}")
    for d in shown.iter_rows(named=True):
        where = f" hole {d['position']}" if d["part_kind"] == "pin" else ""
        mark = "OUTSIDE" if d["is_outside_zone"] else "inside"
        k = decimals_apart(d["deviation_um"], d["zone_half_um"], at_least=2)
        zone = (f"p-p in {d['zone_half_um']:.{k}f} wide (form)" if d["error"] == "form"
                else f"±{d['zone_half_um']:.{k}f} ({d['error']})")
        lines.append(f"    {d['part_kind']:5} {d['part_serial'] or '—':10}{where:8} {d['quantity']:34} "
                     f"{d['deviation_um']:+8.{k}f}  {zone}  {mark}")
    if plot is not None:
        lines.append(f"  curves written to {plot}")
    typer.echo("\n".join(lines))


@bad_input_exits(LakeError, ValueError)
def export_case_command(
    reducer: Annotated[str, typer.Argument(help=REF_HELP)],
    out: Annotated[str, typer.Option("--out", "-o", help="Case file to write (JSON, README's case-file layout).")] = "case.json",
    lot: Annotated[Optional[str], typer.Option("--lot", help=LOT_HELP)] = None,
    lake: LakeOption = None,
) -> None:
    """Write one reducer as a case file that `cyclo analyze --case` reads (same geometry to 1e-9 mm).

    A disk whose measured per-tooth pitch the Fp model (Eq. 3.2) cannot express is written as its
    per-tooth pitch (errors.tooth_pitch_deviation_mm).

    Exit codes: 0 written, 2 unknown reducer, or an assembly disk whose per-tooth pitch the Fp model
    cannot express.
    """
    from ..support.outputs import check_output_file, write_output
    from ..views.reducer_story import case_of

    check_output_file(out, "--out", make_folders=True)  # text, not a Path: "" must not become "."
    out = Path(out)
    case, diff = case_of(Lake(lake).require(), reducer, lot=lot)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_output(out, lambda tmp: tmp.write_text(json.dumps(case, indent=1) + "\n", encoding="utf-8"), "--out")
    typer.echo(f"{out}: case of reducer {case['name']} (geometry rebuilt to {diff:.1g} mm); "
               f"next: cyclo analyze --case {out}")
