"""``cyclo eol FILE...``: end-of-line test results into the lake, and the predicted-vs-measured page."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..ingest import IngestError
from ..lake import Lake, LakeError
from .common import LakeOption, fail


def eol_command(
    paths: Annotated[Optional[list[Path]], typer.Argument(help="End-of-line CSV files: reducer_serial, max_ke_<ang>, max_backlash_<ang>, test_rig, tested_at (docs/measured-profiles.md).", show_default=False)] = None,
    report: Annotated[Optional[Path], typer.Option(help="Write the predicted-vs-measured HTML page (scatter with the 1:1 line, bias, spread) here.")] = None,
    results: Annotated[Optional[str], typer.Option(help="Results run of the predictions (default: each serial's latest).")] = None,
    lake: LakeOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON summary on stdout.")] = False,
) -> None:
    """Store end-of-line test results (an ``eol`` run) and compare them with cyclo's predictions."""
    from ..eol import comparison_page, comparison_stats, read_eol_csv, write_eol
    from ..queries import QueryError, run_query

    if not paths and report is None:
        fail("give end-of-line CSV files, --report PAGE.html, or both")
    summary: dict = {}
    try:
        store = Lake(lake)
        if paths:
            frame = read_eol_csv(paths)
            summary["eol_run_id"] = write_eol(store, frame, [str(p) for p in paths])
            summary["reducers"] = frame.height
        if report is not None:
            rows = run_query(store, "predicted_vs_measured", {"results_run_id": results})
            if rows.height == 0:
                fail("no tested reducer has a prediction: evaluate its ingest run first (cyclo evaluate RUN)")
            summary.update(comparison_stats(rows))
            summary["report"] = str(comparison_page(rows, report))
    except (IngestError, LakeError, QueryError) as exc:
        fail(str(exc))
    typer.echo(json.dumps(summary) if as_json else "\n".join(f"{k}: {v}" for k, v in summary.items()))
