"""``cyclo export RUN``: a lot's workbook, its Pareto of out-of-zone features, its predictions as AQDEF."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..views.export import write_aqdef, write_pareto_csv, write_workbook
from ..lake import Lake, LakeError
from ..lake.queries import QueryError
from .common import LakeOption, bad_input_exits, fail


@bad_input_exits(LakeError, QueryError, ValueError)
def export_command(
    run: Annotated[str, typer.Argument(help="An evaluate run (cyclo evaluate; cyclo query runs lists them).")],
    xlsx: Annotated[Optional[Path], typer.Option("--xlsx", help="Excel workbook to write: Summary, Failing (with causes), Out of zone (highlighted), Pareto.")] = None,
    pareto: Annotated[Optional[Path], typer.Option("--pareto", help="CSV of the out-of-zone features by feature type, most frequent first.")] = None,
    aqdef: Annotated[Optional[Path], typer.Option("--aqdef", help="Q-DAS AQDEF .dfq of the predictions (max KE, max backlash per serial) for qs-STAT.")] = None,
    lake: LakeOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON object with the written paths.")] = False,
) -> None:
    """Files for use outside cyclo from one evaluation of a lot (or of Monte Carlo samples).

    Each file is written under a temporary name and renamed into place (nothing half-written).
    Give at least one of --xlsx, --pareto, --aqdef.

    Exit codes: 0 written, 2 unknown run, not an evaluate run, or a path that cannot be written.
    """
    if xlsx is None and pareto is None and aqdef is None:
        fail("give at least one of --xlsx, --pareto, --aqdef")
    the_lake = Lake(lake).require()
    if not the_lake.has_run(run):
        fail(f"run {run!r} is not in the lake at {the_lake.root} (see `cyclo query runs`)")
    written = {}
    if xlsx is not None:
        written["xlsx"] = str(write_workbook(the_lake, run, xlsx))
    if pareto is not None:
        written["pareto"] = str(write_pareto_csv(the_lake, run, pareto))
    if aqdef is not None:
        written["aqdef"] = str(write_aqdef(the_lake, run, aqdef))
    if as_json:
        typer.echo(json.dumps({"run_id": run, **written}))
    else:
        for kind, path in written.items():
            typer.echo(f"{kind}: {path}")
