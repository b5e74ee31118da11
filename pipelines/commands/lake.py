"""``cyclo lake check`` and ``cyclo lake repair``: damaged or inconsistent runs and leftovers."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from .common import fail
from ..lake import Lake, LakeError
from ..lake.check import check_lake, repair_lake

app = typer.Typer(help="Check the lake's files, and quarantine damaged runs.", no_args_is_help=True)

_LAKE_HELP = "Lake root directory (default $CYCLO_LAKE, else data/lake)."
_QUICK_HELP = "Read only each file's footer, not every row group (fast; misses damage inside a file)."


@app.command("check")
def check_command(
    lake: Annotated[Optional[Path], typer.Option(help=_LAKE_HELP)] = None,
    quick: Annotated[bool, typer.Option("--quick", help=_QUICK_HELP)] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON array of the problems.")] = False,
) -> None:
    """List damaged runs (unreadable files), inconsistent ones (manifest vs row counts) and leftovers in
    _staging and _trash; exit 1 if there is any (then `cyclo lake repair` quarantines them).

    Exit codes: 0 all well, 1 something listed, 2 no lake there.
    """
    try:
        findings = check_lake(Lake(lake), quick=quick)
    except LakeError as exc:
        fail(str(exc))
    if as_json:
        typer.echo(json.dumps([{"kind": f.kind, "run_id": f.run_id, "path": str(f.path), "message": f.message}
                               for f in findings]))
    elif findings:
        for f in findings:
            typer.echo(str(f))
        typer.echo(f"{len(findings)} problem(s); `cyclo lake repair` moves them into the quarantine "
                   "(nothing is deleted)")
        if any(f.kind == "old-schema" for f in findings):
            typer.echo("old-schema runs are left in place: read them with the SQL of docs/ARCHITECTURE.md "
                       "(\"Lakes written before a column rename\"), or re-run the command that wrote them")
    else:
        typer.echo(f"lake {Lake(lake).root}: every run readable and consistent, no leftovers")
    if findings:
        raise typer.Exit(1)


@app.command("repair")
def repair_command(
    lake: Annotated[Optional[Path], typer.Option(help=_LAKE_HELP)] = None,
    quick: Annotated[bool, typer.Option("--quick", help=_QUICK_HELP)] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON array of the moves.")] = False,
) -> None:
    """Move every run and leftover that `cyclo lake check` lists into <lake>/_quarantine/<UTC time>/
    (moved, never deleted; the lake's tables no longer show them).

    Exit codes: 0 done (or nothing to do), 2 no lake there.
    """
    try:
        moves = repair_lake(Lake(lake), quick=quick)
    except LakeError as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"{getattr(exc, 'filename', None) or Lake(lake).root}: cannot move into the quarantine "
             f"({exc.strerror or exc})")
    if as_json:
        typer.echo(json.dumps([{"from": str(a), "to": str(b)} for a, b in moves]))
        return
    for a, b in moves:
        typer.echo(f"moved {a} -> {b}")
    typer.echo(f"{len(moves)} path(s) quarantined" if moves else "nothing to repair")
