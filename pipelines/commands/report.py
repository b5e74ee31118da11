"""``cyclo report RUN``: histograms of max KE / max backlash and a self-contained HTML page."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from ..lake import Lake, LakeError
from ..lake.queries import QueryError
from ..views.report import build_report
from .common import LakeOption, fail


def report_command(
    run: Annotated[str, typer.Argument(help="A results run (from `cyclo evaluate`), or a samples run: then its newest evaluation is reported.")],
    out: Annotated[str, typer.Option("--out", "-o", help="Directory for the report; files go to OUT/<results run>/.")] = "out/reports",
    bins: Annotated[int, typer.Option(min=1, max=1000, help="Histogram bins per figure.")] = 30,
    lake: LakeOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON object with the written paths.")] = False,
) -> None:
    """Reliability report of one evaluation (thesis §4.5.2, Table 4-10, Fig. 4-3 / 4-4).

    Writes max_ke_hist.png and max_backlash_hist.png (limits marked, bins above the limit in red)
    and report.html (reliability table, design, parameters, figures embedded: one file to mail).

    Exit codes: 0 written, 2 unknown run or a run without results.
    """
    from ..support.outputs import OutputError, check_output_dir

    try:
        check_output_dir(out, "--out")  # text, not a Path: "" must not become "." (the working directory)
        paths = build_report(Lake(lake).require(), run, Path(out), bins=bins, progress=not as_json)
    except (LakeError, QueryError, OutputError) as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"--out {out}: cannot be written ({exc.strerror}): the report is incomplete")
    if as_json:
        typer.echo(json.dumps(paths))
    else:
        typer.echo(f"report of {paths['run_id']}: {paths['html']}")
        for p in paths["figures"].values():
            typer.echo(f"  figure {p}")
