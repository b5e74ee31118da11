"""``cyclo analyze``: KE and backlash curves of one or more reducers from case files."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from engine.analysis import MAXIMA_METHODS, SOLVERS, input_grid_deg
from engine.casefile import CaseFileError, case_paths, load_cases
from .common import fail

from ..views.case_output import case_record, json_line, summary_lines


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
    if solver not in SOLVERS:
        fail(f"--solver: must be {' or '.join(SOLVERS)}, got {solver!r}")
    if maxima not in MAXIMA_METHODS:
        fail(f"--maxima: must be {' or '.join(MAXIMA_METHODS)}, got {maxima!r}")
    if plot is not None:
        from ..support.outputs import OutputError, check_output_file

        try:  # before any work; a name without .png would get one appended by matplotlib
            check_output_file(plot, "--plot", suffix=".png", make_folders=True)
        except OutputError as exc:
            fail(str(exc))
    paths, missing = [], None
    for path in case:  # the files of every --case in order; one that names no case file stops the list there
        try:
            paths += case_paths(path)
        except CaseFileError as exc:
            missing = exc
            break
    try:
        cases = load_cases(paths)  # a bad file before the stop is named first, as when read one by one
    except CaseFileError as exc:
        fail(str(exc))
    if missing is not None:
        fail(str(missing))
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
            record = case_record(c.name, a, refined, c.profile_fields)
            if loaded is not None:
                from ..views.loaded_output import loaded_record

                record["loaded"] = loaded_record(*loaded_results[c.name])
            typer.echo(json_line(record), color=True)  # JSON escapes control characters: no ANSI scan of 30 kB
        else:
            typer.echo("\n".join(summary_lines(c.name, c.path, a, refined)))
            if loaded is not None:
                from ..views.loaded_output import summary_lines as loaded_lines

                typer.echo("\n".join(loaded_lines(loaded)))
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

