"""``cyclo query NAME``: run one of ``queries/*.sql`` over the lake, parameters bound by DuckDB."""
from __future__ import annotations

import json
from typing import Annotated, Optional

import typer

from ..support.jsonable import json_ready
from ..lake import Lake, LakeError
from ..lake.queries import QUERIES_DIR, QueryError, load_query, parse_query, run_query
from ..views.query_causes import with_causes
from ..views.table_text import print_table
from .common import LakeOption, fail


def _parse_params(items: list[str]) -> dict[str, str]:
    values = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            fail(f"--param {item!r}: expected key=value, e.g. --param run_id=evaluate-20250101T000000-1a2b3c4d")
        values[key.strip()] = value
    return values


def query_command(
    name: Annotated[Optional[str], typer.Argument(help="Query name: a file queries/NAME.sql (reliability, verification, distribution, runs, ...). Omit to list the queries.")] = None,
    param: Annotated[Optional[list[str]], typer.Option("--param", "-p", help="Query parameter key=value, bound by DuckDB (repeatable); see the list without NAME.")] = None,
    format_: Annotated[str, typer.Option("--format", "-f", help="table (readable), csv or json (an array of objects, nulls for NaN).")] = "table",
    full: Annotated[bool, typer.Option("--full", help="Table format: every column (default: the query's brief columns, e.g. no parameters blob for runs).")] = False,
    history: Annotated[bool, typer.Option("--history", help="With runs: the replaced runs kept in the lake's _history (`cyclo lake restore RUN` puts one back).")] = False,
    lake: LakeOption = None,
) -> None:
    """Run a SQL query of queries/ over the committed runs of the lake (DuckDB, in place).

    Without NAME, lists every query with its grain and parameters. Exit codes: 0 done, 2 bad
    query name, parameter or lake.
    """
    if format_ not in ("table", "csv", "json"):
        fail(f"--format: must be table, csv or json, got {format_!r}")
    try:
        if name is None:
            for path in sorted(QUERIES_DIR.glob("*.sql")):
                try:
                    q = parse_query(path)
                except QueryError as exc:
                    typer.echo(f"{path.stem}: unreadable header: {exc}")
                    continue
                typer.echo(f"{q.name}: {q.grain}")
                typer.echo(f"    {q.description}")
                for p in q.params:
                    default = "required" if p.required else f"default {'NULL' if p.default is None else p.default}"
                    typer.echo(f"    --param {p.name}=<{p.type}>  ({default}) {p.help}")
            return
        values = _parse_params(param or [])
        if history:
            if name != "runs":
                fail(f"--history: only with the runs query, not {name!r}")
            values["history"] = "true"
        the_lake = Lake(lake).require()
        df = with_causes(the_lake, name, run_query(the_lake, name, values), values)
        brief = [c for c in load_query(name).brief if c in df.columns]
        if history and "replaced_utc" in df.columns:
            brief.append("replaced_utc")
    except (QueryError, LakeError) as exc:
        fail(str(exc))
    except Exception as exc:  # DuckDB errors (e.g. a type the SQL rejects) without a traceback
        if type(exc).__module__.startswith(("duckdb", "_duckdb")):
            fail(f"query {name}: {exc}")
        raise
    if format_ == "csv":
        typer.echo(df.write_csv(), nl=False)
    elif format_ == "json":
        rows = [{k: json_ready(v) for k, v in row.items()} for row in df.iter_rows(named=True)]
        typer.echo(json.dumps(rows, indent=1))
    else:
        if brief and not full and len(brief) < df.width and df.height:
            print_table(df.select(brief))
            typer.echo(f"({df.width - len(brief)} more columns: --full, or --format csv/json)")
        else:
            print_table(df)
