"""``cyclo analyze``: KE and backlash curves of one or more reducers from case files."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import numpy as np
import orjson
import typer

from engine.analysis import Analysis, input_grid_deg
from engine.assembly import AssemblyAnalysis
from engine.casefile import CaseFileError, case_paths, load_case
from .common import fail

from ..support.jsonable import list_with_nulls, null_if_nan


def json_line(record: dict) -> str:
    """One ``--json`` line: compact JSON (orjson: about 30x faster than ``json.dumps`` on the curves,
    which dominated the time per case of a directory), NaN and numpy scalars as the records hold them."""
    return orjson.dumps(record, option=orjson.OPT_SERIALIZE_NUMPY).decode()


def analysis_record(name: str, a: Analysis) -> dict:
    """The ``--json`` object of one case (NaN written as null)."""
    return {
        "case": name,
        "solver": a.solver,
        "max_ke_arcsec": a.max_ke_arcsec,
        "max_backlash_arcsec": a.max_backlash_arcsec,
        "interference": a.interference,
        "n_interfering_angles": a.n_interfering_angles,
        "min_clearance_mm": null_if_nan(a.min_clearance_mm),
        "input_deg": a.input_deg.tolist(),
        "ke_arcsec": list_with_nulls(a.ke_arcsec),
        "lag_arcsec": list_with_nulls(a.lag_arcsec),
        "lead_arcsec": list_with_nulls(a.lead_arcsec),
        "backlash_arcsec": list_with_nulls(a.backlash_arcsec),
        "contact_pin_lag": a.contact_pin_lag.tolist(),
        "contact_pin_lead": a.contact_pin_lead.tolist(),
    }


def assembly_record(name: str, a: AssemblyAnalysis) -> dict:
    """The ``--json`` object of an assembly: today's keys for the output, then the assembly's own."""
    record = analysis_record(name, a)
    record.update({
        "disks": a.disks,
        "is_binding": a.is_binding,
        "n_binding_angles": a.n_binding_angles,
        "max_binding_overlap_arcsec": a.max_binding_overlap_arcsec,
        "n_hole_interfering_angles": a.n_hole_interfering_angles,
        "binding_overlap_arcsec": list_with_nulls(a.binding_overlap_arcsec),
        "contact_disk_lag": a.contact_disk_lag.tolist(),
        "contact_disk_lead": a.contact_disk_lead.tolist(),
        "disk_curves": [
            {
                "disk": d + 1,
                "lag_arcsec": list_with_nulls(a.disk_lag_arcsec[d]),
                "lead_arcsec": list_with_nulls(a.disk_lead_arcsec[d]),
                "contact_pin_lag": a.disk_contact_pin_lag[d].tolist(),
                "contact_pin_lead": a.disk_contact_pin_lead[d].tolist(),
                "min_clearance_mm": null_if_nan(float(a.disk_clearance_mm[d].min())),
                "hole_play_arcsec": list_with_nulls(a.hole_play_arcsec[d]),
            }
            for d in range(a.disks)
        ],
    })
    return record


def analyze_command(
    case: Annotated[list[Path], typer.Option("--case", help="Case file (JSON, the layout in README, 'Analyse one reducer') or a directory of them; repeatable.")],
    solver: Annotated[str, typer.Option(help="exact (clearance roots, 1e-13 rad) or tpdpm (thesis discrete method, 0.1″ steps).")] = "exact",
    start_deg: Annotated[Optional[float], typer.Option(help="First input crank angle, deg (default: the case's input block).")] = None,
    stop_deg: Annotated[Optional[float], typer.Option(help="Last input angle, deg, inclusive.")] = None,
    step_deg: Annotated[Optional[float], typer.Option(help="Input step, deg.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object per case per line on stdout, nothing else.")] = False,
    plot: Annotated[Optional[Path], typer.Option(help="Write the KE and backlash curves to this PNG.")] = None,
    maxima: Annotated[str, typer.Option(help="refined (default): also the maxima over the continuous input angle between the grid's ends (JSON key 'refined'); grid: the grid's maxima only (the thesis, faster).")] = "refined",
) -> None:
    """Kinematic error and backlash of reducers described by case files.

    Max KE is the peak-to-peak lag over the input range, max backlash the largest lead − lag, both
    in arcsec, on the input grid (the case's input block or the options); any interfering angle flags
    the reducer. With --maxima refined (the default) the suprema over the continuous input angle
    between the grid's ends are printed beside them: a grid samples the curves and can miss a peak.

    Exit codes: 0 analysed, 2 bad case file or option (the file and field named).
    """
    if solver not in ("exact", "tpdpm"):
        fail(f"--solver: must be exact or tpdpm, got {solver!r}")
    if maxima not in ("refined", "grid"):
        fail(f"--maxima: must be refined or grid, got {maxima!r}")
    if plot is not None:
        from ..support.outputs import OutputError, check_output_file

        try:  # before any work; a name without .png would get one appended by matplotlib
            check_output_file(plot, "--plot", suffix=".png", make_folders=True)
        except OutputError as exc:
            fail(str(exc))
    try:
        cases = [load_case(p) for path in case for p in case_paths(path)]
    except CaseFileError as exc:
        fail(str(exc))
    results, loaded_results = {}, {}
    for c in cases:
        grid = dict(c.input)
        for key, value in (("start_deg", start_deg), ("stop_deg", stop_deg), ("step_deg", step_deg)):
            if value is not None:
                grid[key] = value
        try:
            angles = input_grid_deg(**grid)
        except ValueError as exc:
            fail(f"{c.path}: {exc}")
        a = c.analyze(angles, solver)
        if plot is not None:  # only the plot needs every case's curves at once
            results[c.name] = a
        refined = None
        if maxima == "refined":
            refined = c.suprema(float(angles[0]), float(angles[-1]), grid.get("step_deg", 1.0), solver)
        loaded = None
        if c.loaded is not None:  # the case's "loaded" block: the loaded analysis beside the kinematic one
            loaded = c.analyze_loaded(angles, refine=maxima == "refined")
            loaded_results[c.name] = (loaded, c.hysteresis(float(angles[0])))
        if as_json:
            record = assembly_record(c.name, a) if isinstance(a, AssemblyAnalysis) else analysis_record(c.name, a)
            if refined is not None:
                record["refined"] = {k: (null_if_nan(v) if isinstance(v, float) else v) for k, v in refined.items()}
            record.update(c.profile_fields)
            if loaded is not None:
                from ..views.loaded_output import loaded_record

                record["loaded"] = loaded_record(*loaded_results[c.name])
            typer.echo(json_line(record))
        else:
            _print_summary(c.name, c.path, a, refined)
            if loaded is not None:
                from ..views.loaded_output import summary_lines

                typer.echo("\n".join(summary_lines(loaded)))
    if plot is not None:
        from ..views.plots import plot_curves

        from ..support.outputs import OutputError, write_output

        try:
            Path(plot).parent.mkdir(parents=True, exist_ok=True)
            path = write_output(plot, lambda tmp: plot_curves(results, tmp), "--plot")
            if loaded_results:
                from ..views.loaded_output import loaded_plot_path, plot_loaded

                loaded_path = write_output(loaded_plot_path(Path(plot)), lambda tmp: plot_loaded(loaded_results, tmp),
                                           "--plot")
        except OutputError as exc:
            fail(str(exc))
        if not as_json:
            typer.echo(f"plot written to {path}")
            if loaded_results:
                typer.echo(f"loaded plot written to {loaded_path}")


def _print_summary(name: str, path: Path, a: Analysis, refined: dict | None = None) -> None:
    def f(v):
        return "n/a (every angle interferes)" if v is None or v != v else f"{v:.3f} arcsec"

    lines = [
        f"{name}  ({path}, solver {a.solver}, {a.input_deg[0]:g}..{a.input_deg[-1]:g} deg, {a.input_deg.size} angles)",
        f"  max kinematic error : {f(a.max_ke_arcsec)}",
        f"  max backlash        : {f(a.max_backlash_arcsec)}",
        f"  min clearance       : {a.min_clearance_mm * 1000:.3f} µm",
        f"  interference        : {'YES at ' + str(a.n_interfering_angles) + ' angles' if a.interference else 'no'}",
    ]
    if refined is not None:
        lines.insert(3, f"  over every angle    : max KE {f(refined['max_ke_arcsec'])}, max backlash "
                        f"{f(refined['max_backlash_arcsec'])} (refined between {a.input_deg[0]:g} and "
                        f"{a.input_deg[-1]:g} deg, {refined['solver']})")
    if isinstance(a, AssemblyAnalysis):
        play = a.hole_play_arcsec[~np.isnan(a.hole_play_arcsec)]
        lines += [
            f"  disks               : {a.disks}",
            f"  binding             : {'YES at ' + str(a.n_binding_angles) + f' angles, overlap up to {a.max_binding_overlap_arcsec:.3f} arcsec' if a.is_binding else 'no'}",
        ]
        if play.size:
            lines.append(f"  hole play           : {play.min():.3f}..{play.max():.3f} arcsec")
    typer.echo("\n".join(lines))
