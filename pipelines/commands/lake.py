"""``cyclo lake check``, ``repair``, ``restore`` and ``gc``: damaged runs, leftovers, replaced runs."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from .common import fail
from ..lake import Lake, LakeError
from ..lake.check import check_lake, repair_lake

app = typer.Typer(help="Check the lake's files, quarantine damaged runs, restore or delete replaced runs.",
                  no_args_is_help=True)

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


@app.command("restore")
def restore_command(
    run_id: Annotated[str, typer.Argument(help="Run id of a replaced run kept in the lake's _history (see `cyclo query runs --history`).")],
    replaced_at: Annotated[Optional[str], typer.Option("--replaced-at", help="Which kept version: its _history stamp (yyyymmddTHHMMSSffffffZ); default the newest.")] = None,
    lake: Annotated[Optional[Path], typer.Option(help=_LAKE_HELP)] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON object of what was done.")] = False,
) -> None:
    """Put a replaced run back in place; the run of that id now in the lake (if any) is kept in _history
    in its turn, so a restore can be undone the same way.

    Exit codes: 0 restored, 2 no such kept run, no lake there.
    """
    try:
        where, replaced = Lake(lake).require().restore(run_id, replaced_at)
    except LakeError as exc:
        fail(str(exc))
    if as_json:
        typer.echo(json.dumps({"run_id": run_id, "path": str(where), "replaced_current": replaced}))
        return
    typer.echo(f"restored run {run_id} ({where})" + ("; the run it replaced is kept in _history "
                                                     "(`cyclo query runs --history`)" if replaced else ""))


@app.command("gc")
def gc_command(
    lake: Annotated[Optional[Path], typer.Option(help=_LAKE_HELP)] = None,
    keep_days: Annotated[Optional[float], typer.Option("--keep-days", help="Keep replaced runs this many days (default [lake] keep_replaced_days, 30).")] = None,
    config: Annotated[Optional[Path], typer.Option("--config", "-c", help="TOML config file ([lake] keep_replaced_days).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON array of the deleted directories.")] = False,
) -> None:
    """Delete the replaced runs kept in _history longer than keep_replaced_days (and leftovers of _trash).

    Exit codes: 0 done (or nothing to delete), 2 bad value, no lake there.
    """
    from ..settings.config import ConfigError, load_config

    try:
        days = keep_days
        if days is None:
            days = load_config(config).get("lake").keep_replaced_days
        gone = Lake(lake).require().gc(days)
    except (LakeError, ConfigError) as exc:
        fail(str(exc))
    if as_json:
        typer.echo(json.dumps([str(p) for p in gone]))
        return
    for p in gone:
        typer.echo(f"deleted {p}")
    typer.echo(f"{len(gone)} replaced run(s) older than {days:g} days deleted" if gone
               else f"nothing older than {days:g} days to delete")


@app.command("compact")
def compact_command(
    lake: Annotated[Optional[Path], typer.Option(help=_LAKE_HELP)] = None,
    undo: Annotated[bool, typer.Option("--undo", help="Write compacted runs back as their own files.")] = False,
    run_ids: Annotated[Optional[list[str]], typer.Option("--run-id", help="With --undo: only this run (repeatable).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only JSON: the segments written (or the runs written back).")] = False,
) -> None:
    """Move the rows of the lake's small runs (at most 65 536 rows each) into a few large files, segments
    under <lake>/segments/, so that a query over thousands of runs opens a few files. Every run keeps
    its id, manifest and directory (which names its segment); every query gives the same table; a
    crash at any point loses nothing (the next command finishes or drops it). `--undo` writes the
    runs back as their own files; `cyclo lake gc` deletes segments no run names any more.

    Exit codes: 0 done (or nothing to do), 2 no lake there.
    """
    from ..lake.compact import compact, uncompact

    if run_ids and not undo:
        fail("--run-id: only with --undo (compaction takes every small run)")
    try:
        target = Lake(lake).require()
        done = uncompact(target, run_ids or None) if undo else compact(target)
    except LakeError as exc:
        fail(str(exc))
    if undo:
        if as_json:
            typer.echo(json.dumps(done))
            return
        typer.echo(f"{len(done)} run(s) written back as their own files" if done else "no compacted run")
        return
    if as_json:
        typer.echo(json.dumps([{"segment": sid, "run_ids": ids} for sid, ids in done]))
        return
    for sid, ids in done:
        typer.echo(f"segment {sid}: {len(ids)} run(s)")
    typer.echo(f"{sum(len(i) for _, i in done)} run(s) compacted into {len(done)} segment(s)" if done
               else "nothing to compact (fewer than 2 small runs hold their own files)")


@app.command("views")
def views_command(
    lake: Annotated[Optional[Path], typer.Option(help=_LAKE_HELP)] = None,
    sql: Annotated[bool, typer.Option("--sql", help="Print the CREATE VIEW statements (paste into duckdb, or `duckdb -c`).")] = False,
    db: Annotated[Optional[Path], typer.Option("--db", help="Write the views into this DuckDB database file (created or updated).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="With --db: print only a JSON object of the file and its views.")] = False,
) -> None:
    """Views for plain DuckDB: one per table over the lake's runs AND segments. `read_parquet` over
    runs/*/<table>/*.parquet misses the rows of compacted runs (`cyclo lake compact`); these views read
    them from segments/ (each run from the segment its directory names), and read globs, so runs
    committed later are seen; write them again when a new kind of table appears. They do not leave out
    damaged runs: `cyclo lake check`.

    Example: cyclo lake views --db lake.duckdb; duckdb lake.duckdb -c "SELECT count(*) FROM results"

    Exit codes: 0 written, 2 no lake there, neither --sql nor --db, or the file cannot be written.
    """
    import duckdb

    from ..lake.views import plain_views_sql, write_views_database

    if not sql and db is None:
        fail("give --sql (print the CREATE VIEW statements) or --db FILE (a DuckDB file with the views)")
    try:
        target = Lake(lake).require()
        if sql:
            typer.echo(plain_views_sql(target), nl=False)
        if db is not None:
            names = write_views_database(target, db)
    except LakeError as exc:
        fail(str(exc))
    except (duckdb.Error, OSError) as exc:
        fail(f"{db}: cannot write the views: {str(exc).splitlines()[0]}")
    if db is not None:
        if as_json:
            typer.echo(json.dumps({"database": str(db), "views": names}))
        elif not sql:
            typer.echo(f"{db}: {len(names)} view(s): {', '.join(names)}")
