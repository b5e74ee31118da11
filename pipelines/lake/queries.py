"""Run the SQL files of ``queries/`` by name against the lake, parameters bound by DuckDB.

Each file holds one query and opens with a header of ``--`` comments::

    -- name: reliability
    -- grain: one row per results run
    -- parameters:
    --   $run_id  VARCHAR = NULL  results run (NULL: every run)
    --   $bins    INTEGER = 30    number of bins
    -- description: free text, may continue on following "--   " lines
    -- brief: run_id, kind   (optional: the columns a table shows without --full)

Parameters are written ``$name`` in the SQL and bound by DuckDB (never formatted into the text).
A parameter without ``= default`` defaults to NULL; ``= required`` makes it required. Values given
as text (the CLI's ``--param k=v``) are converted to the declared type; a bad one is an error
naming the parameter.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import polars as pl

from ..model.failure import FAILURE_MACRO_SQL

QUERIES_DIR = Path(__file__).resolve().parents[2] / "queries"

#: two-sided Wilson score bounds of a rate ``p`` = k / n at the normal quantile ``z`` (the plain-SQL
#: interval of queries/reliability.sql and queries/loaded_reliability.sql; ``cyclo query`` replaces it
#: by the exact Clopper–Pearson bounds, pipelines/lake/query_extras.py): 0 and 1 at k = 0 and k = n,
#: NULL where ``p`` is (a mode without a limit)
WILSON_MACRO_SQL = """
CREATE OR REPLACE TEMP MACRO cyclo_wilson_lower(p, n, z) AS
    CASE WHEN p IS NULL THEN NULL WHEN p = 0 THEN 0.0
         ELSE greatest(0.0, (p + (z * z / n) / 2 - z * sqrt(p * (1 - p) / n + (z * z / n) / (4 * n)))
                            / (1 + (z * z / n))) END;
CREATE OR REPLACE TEMP MACRO cyclo_wilson_upper(p, n, z) AS
    CASE WHEN p IS NULL THEN NULL WHEN p = 1 THEN 1.0
         ELSE least(1.0, (p + (z * z / n) / 2 + z * sqrt(p * (1 - p) / n + (z * z / n) / (4 * n)))
                         / (1 + (z * z / n))) END;
"""

#: each run's loaded limits (docs/loaded.md): the query's parameter where given, else the key the
#: run recorded under ``[loaded]`` (NULL: the mode has no limit); one row per run of ``runs``
LOADED_LIMITS_MACRO_SQL = """
CREATE OR REPLACE TEMP MACRO cyclo_loaded_limits(lm_param, k_param, p0_param) AS TABLE
    SELECT
        run_id,
        COALESCE(CAST(lm_param AS DOUBLE),
                 CAST(json_extract(parameters_json, '$.loaded.lost_motion_arcmin') AS DOUBLE)) AS lm_limit,
        COALESCE(CAST(k_param AS DOUBLE),
                 CAST(json_extract(parameters_json, '$.loaded.min_rigidity_Nm_per_arcmin') AS DOUBLE)) AS k_limit,
        COALESCE(CAST(p0_param AS DOUBLE),
                 CAST(json_extract(parameters_json, '$.loaded.allowable_hertz_MPa') AS DOUBLE)) AS p0_limit
    FROM runs;
"""

#: every macro a query may call, defined on each connection of :func:`run_query` (plain DuckDB: run
#: this first): the failure rule (``cyclo_is_failure``, pipelines/model/failure.py), the Wilson bounds,
#: the loaded limits
QUERY_MACROS_SQL = FAILURE_MACRO_SQL.rstrip().rstrip(";") + ";\n" + WILSON_MACRO_SQL + LOADED_LIMITS_MACRO_SQL
_PARAM = re.compile(r"^--\s+\$(\w+)\s+([A-Za-z]+)\s*(?:=\s*('[^']*'|\S+))?\s*(.*)$")
#: a parameter's declared range, written in its help: ``(in [1, 10000])``
_RANGE = re.compile(r"\(in \[([-+0-9.eE]+), ([-+0-9.eE]+)\]\)")
_TYPES = {"VARCHAR": str, "DOUBLE": float, "INTEGER": int, "BIGINT": int, "BOOLEAN": bool}


class QueryError(ValueError):
    """Unknown query, bad header, or a bad parameter (named)."""


@dataclass(frozen=True)
class QueryParam:
    name: str
    type: str
    default: object
    required: bool
    help: str

    @property
    def bounds(self) -> tuple[float, float] | None:
        """``(low, high)`` declared in the help as ``(in [low, high])``, else None."""
        m = _RANGE.search(self.help)
        return (float(m.group(1)), float(m.group(2))) if m else None


@dataclass(frozen=True)
class Query:
    name: str
    path: Path
    grain: str
    description: str
    params: tuple[QueryParam, ...]
    sql: str
    brief: tuple[str, ...] = ()


def _literal(text: str, type_: str, where: str):
    text = text.strip()
    if text.upper() == "NULL":
        return None
    if type_ == "VARCHAR":
        return text[1:-1].replace("''", "'") if len(text) >= 2 and text[0] == text[-1] == "'" else text
    return convert_value(text, type_, where)


_BLANKS = " \t\r\n"  # str.strip() would also drop control characters (e.g. \x1f) that int() refuses


def convert_value(text, type_: str, where: str):
    """``text`` (str or already typed) as a Python value of the SQL type ``type_``."""
    if text is None:
        return None
    if not isinstance(text, str):
        return text
    if type_ == "VARCHAR":
        return text
    if text.strip().upper() == "NULL":
        return None
    try:
        if type_ == "BOOLEAN":
            low = text.strip().lower()
            if low not in ("true", "false", "1", "0"):
                raise ValueError
            return low in ("true", "1")
        value = _TYPES[type_](text.strip(_BLANKS))
        if type_ == "DOUBLE" and not math.isfinite(value):
            raise ValueError
        return value
    except (ValueError, KeyError):
        kind = {"DOUBLE": "a finite number", "INTEGER": "an integer", "BIGINT": "an integer",
                "BOOLEAN": "true or false"}.get(type_, type_)
        shown = text if len(text) <= 40 else text[:37] + "..."
        raise QueryError(f"{where}: expected {kind}, got {shown!r}") from None


def parse_query(path: Path) -> Query:
    """Header and SQL of one query file (errors name the file and line)."""
    text = path.read_text(encoding="utf-8")
    meta: dict[str, str] = {}
    params: list[QueryParam] = []
    last = None
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.startswith("--"):
            break
        where = f"{path}:{lineno}"
        m = _PARAM.match(line)
        if m and last == "parameters":
            name, type_, default, help_ = m.groups()
            type_ = type_.upper()
            if type_ not in _TYPES:
                raise QueryError(f"{where}: parameter ${name}: type must be one of {', '.join(_TYPES)}")
            required = default is not None and default.lower() == "required"
            value = None if default is None or required else _literal(default, type_, where)
            params.append(QueryParam(name, type_, value, required, help_.strip()))
            continue
        body = line[2:].strip()
        key, sep, value = body.partition(":")
        if sep and key in ("name", "grain", "description", "parameters", "brief"):
            meta[key] = value.strip()
            last = key
        elif last == "parameters" and params and body:
            p = params[-1]
            params[-1] = QueryParam(p.name, p.type, p.default, p.required, f"{p.help} {body}".strip())
        elif last and body:
            meta[last] += " " + body
    if meta.get("name") != path.stem:
        raise QueryError(f"{path}: header must start with '-- name: {path.stem}'")
    if "grain" not in meta:
        raise QueryError(f"{path}: header needs a '-- grain:' line")
    used = set(re.findall(r"\$(\w+)", _strip_comments(text)))
    declared = {p.name for p in params}
    if used != declared:
        raise QueryError(f"{path}: parameters used {sorted(used)} differ from those declared "
                         f"under '-- parameters:' {sorted(declared)}")
    brief = tuple(c.strip() for c in meta.get("brief", "").split(",") if c.strip())
    return Query(meta["name"], path, meta["grain"], meta.get("description", ""), tuple(params), text, brief)


def _strip_comments(sql: str) -> str:
    return "\n".join(line.split("--", 1)[0] for line in sql.splitlines())


def list_queries(directory: Path = QUERIES_DIR) -> dict[str, Query]:
    """Every query in ``directory``, by name."""
    return {p.stem: parse_query(p) for p in sorted(directory.glob("*.sql"))}


def load_query(name: str, directory: Path = QUERIES_DIR) -> Query:
    path = directory / f"{name}.sql"
    if not re.fullmatch(r"\w+", name) or not path.is_file():
        names = ", ".join(sorted(p.stem for p in directory.glob("*.sql")))
        raise QueryError(f"unknown query {name!r}; queries in {directory}: {names}")
    return parse_query(path)


def bind(query: Query, values: dict) -> dict:
    """Declared parameters of ``query`` from ``values`` (text or typed), defaults filled in."""
    known = {p.name: p for p in query.params}
    for key in values:
        if key not in known:
            listing = ", ".join(known) or "none"
            raise QueryError(f"query {query.name}: unknown parameter {key!r}; parameters: {listing}")
    bound = {}
    for p in query.params:
        if p.name in values:
            where = f"query {query.name} parameter {p.name}"
            bound[p.name] = convert_value(values[p.name], p.type, where)
            limits = p.bounds
            if limits is not None and bound[p.name] is not None and not limits[0] <= bound[p.name] <= limits[1]:
                raise QueryError(f"{where}: must be >= {limits[0]:g} and <= {limits[1]:g}, got {bound[p.name]:.6g}")
        elif p.required:
            raise QueryError(f"query {query.name}: parameter {p.name} ({p.type}) is required")
        else:
            bound[p.name] = p.default
    if query.name == "distribution" and bound.get("bins") is not None and bound["bins"] < 1:
        raise QueryError("query distribution parameter bins: must be >= 1")
    return bound


def run_query(lake, name: str, values: dict | None = None, con=None) -> pl.DataFrame:
    """Result of query ``name`` over ``lake`` (a :class:`~pipelines.lake.Lake`) as a polars frame
    (the causes of ``failing``: :mod:`pipelines.views.query_causes`)."""
    query = load_query(name)
    bound = bind(query, values or {})
    for key, value in bound.items():  # a mistyped run id is an error, not an empty answer
        if (key == "run_id" or key.endswith("_run_id")) and value is not None and not lake.has_run(value):
            raise QueryError(f"query {name} parameter {key}: run {value!r} is not in the lake at {lake.root} "
                             "(see `cyclo query runs`)")
        problem = lake.damage(value) if (key == "run_id" or key.endswith("_run_id")) and value is not None else None
        if problem:
            raise QueryError(f"query {name} parameter {key}: run {value!r} is damaged ({problem}); "
                             "see `cyclo lake check`")
    if con is None:
        from .schema import TABLES
        from .query_extras import PREPARE as _prepare

        words = set(re.findall(r"\w+", _strip_comments(query.sql) + QUERY_MACROS_SQL))
        needed = None if name in _prepare else {t for t in TABLES if t in words}
        con = lake.connect(history=bool(name == "runs" and bound.get("history")), tables=needed)
    con.execute(QUERY_MACROS_SQL)
    from .query_extras import POSTPROCESS, POSTPROCESS_WITH_PARAMS, PREPARE

    if name in PREPARE:
        PREPARE[name](con)
    frame = pl.from_arrow(con.sql(query.sql, params=bound).to_arrow_table())
    if name in POSTPROCESS_WITH_PARAMS:
        return POSTPROCESS[name](frame, bound)
    return POSTPROCESS[name](frame) if name in POSTPROCESS else frame
