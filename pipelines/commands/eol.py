"""``cyclo eol FILE...``: end-of-line test results into the lake, and the predicted-vs-measured page."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..jobs.ingest import IngestError
from ..lake import Lake, LakeError
from ..support.jsonable import json_ready
from .common import LakeOption, fail


def eol_command(
    paths: Annotated[Optional[list[Path]], typer.Argument(help="End-of-line CSV files: reducer_serial, max_ke_<ang>, max_backlash_<ang>, test_rig, tested_at (docs/measured-profiles.md).", show_default=False)] = None,
    report: Annotated[Optional[str], typer.Option(help="Write the predicted-vs-measured HTML page (scatter with the 1:1 line, bias, spread) here.")] = None,
    results: Annotated[Optional[str], typer.Option(help="Results run of the predictions (default: each serial's latest).")] = None,
    lake: LakeOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON summary on stdout.")] = False,
) -> None:
    """Store end-of-line test results (an eol run) and compare them with cyclo's predictions.

    The same results stored again are a no-op naming the earlier run. --report writes the
    predicted-vs-measured page (bias and spread of KE and backlash, per reducer).

    --json keys (as ingest's and evaluate's): status ("stored", "already_stored" or, with --report
    alone, "compared"), run_id (the eol run, null with --report alone), reducers (tested reducers
    in the files), and with --report: n_compared (tested reducers with a prediction),
    max_ke_bias_arcsec, max_ke_spread_arcsec, max_backlash_bias_arcsec, max_backlash_spread_arcsec
    (bias = mean measured − predicted, spread = its sample standard deviation), report (the page).

    Exit codes: 0 stored, already stored or page written; 2 bad file, value or option, or no tested reducer with a
    prediction (nothing written); 1 unexpected failure.
    """
    from ..jobs.eol import AlreadyStored, comparison_page, comparison_stats, read_eol_csv, write_eol
    from ..support.outputs import OutputError, check_output_file
    from ..lake.queries import QueryError, run_query

    if not paths and report is None:
        fail("give end-of-line CSV files, --report PAGE.html, or both")
    summary: dict = {"status": "compared", "run_id": None}
    try:
        if report is not None:
            check_output_file(report, "--report")
        store = Lake(lake)
        if paths:
            frame = read_eol_csv(paths)
            try:
                summary.update(status="stored", run_id=write_eol(store, frame, [str(p) for p in paths]))
            except AlreadyStored as exc:
                summary.update(status="already_stored", run_id=exc.run_id)
            summary["reducers"] = frame.height
        if report is not None:
            rows = run_query(store, "predicted_vs_measured", {"results_run_id": results})
            if rows.height == 0:
                fail("no tested reducer has a prediction: evaluate its ingest run first (cyclo evaluate RUN)")
            stats = comparison_stats(rows)
            summary["n_compared"] = stats.pop("n")
            summary.update(stats)
            summary["report"] = str(comparison_page(rows, Path(report)))
            if (Path(report).parent / "index.html").is_file():  # a reports folder: its index links the page
                from ..views.report_index import write_index

                write_index(Path(report).parent)
    except (IngestError, LakeError, QueryError, OutputError) as exc:
        fail(str(exc))
    if as_json:
        typer.echo(json.dumps(json_ready(summary)))
        return
    text = {"stored": "stored as run {run_id}", "already_stored": "already stored as run {run_id} (nothing written)",
            "compared": "compared with the predictions"}[summary["status"]].format(**summary)
    typer.echo("\n".join([f"eol: {text}", *(f"{k}: {v}" for k, v in summary.items() if k not in ("status", "run_id"))]))
