"""Views for plain DuckDB: every committed run's rows, its own files and its segment's (``cyclo lake views``).

A user reading ``runs/*/results/*.parquet`` with ``read_parquet`` misses the rows of compacted runs
(:mod:`.compact` moves them into ``segments/``). :func:`plain_views_sql` writes one ``CREATE VIEW``
per table that the lake holds now, over globs (so runs committed later are seen without writing the
views again; a table kind that appears later needs them written again)::

    <table> = rows of runs holding their own files (run_id from the directory name), except runs
              whose directory names a segment (a crash may leave their old files for a moment)
            + rows of segments, each run's only from the segment its directory names (a run
              replaced after its compaction has its new rows in its own files: the old ones are
              left out, as cyclo's own queries do)
    runs    = the manifests of runs/ (run_id, kind, status, seed, parameters_json, ...)

The views read the files as they are: they do not leave out damaged runs (``cyclo lake check``
names them) nor runs being written (they are not in ``runs/`` until committed). Column names are
those of the files (``union_by_name``: a column a run lacks is null).
"""
from __future__ import annotations

from pathlib import Path

from . import layout
from .catalog import POINTER_FILE, SEGMENT_PREFIX
from .schema import PARTITION_COLUMN, TABLES
from .store import MANIFEST_FILE, Lake, _duck_type, _quote, _sql_string

_POINTERS_VIEW = "lake_segment_pointers"


def _glob(root: Path, *parts: str) -> str:
    return _sql_string(str(root.joinpath(*parts)))


def plain_views_sql(lake: Lake) -> str:
    """``CREATE OR REPLACE VIEW`` statements (one per table the lake holds, plus ``runs`` and the
    helper ``lake_segment_pointers``) for a plain DuckDB session; absolute paths."""
    root = lake.require().root.resolve()
    snap = lake.snapshot()
    found = snap.tables()
    own = {t for t in found if snap.file_names(lake.runs_dir, t)}
    segmented = {t for t in found if snap.segment_files(lake.root, t)}
    has_pointers = any(snap.segment_files(lake.root, t) for t in found) or bool(snap.segments)
    runs_key = f"{PARTITION_COLUMN}="
    out = [f"-- views over the cyclo lake at {root} (cyclo lake views --sql; docs/ARCHITECTURE.md, \"The lake\")",
           "-- rows of compacted runs are read from segments/, each run's from the segment its directory names"]
    if has_pointers:
        out.append(
            f"CREATE OR REPLACE VIEW {_POINTERS_VIEW} AS  -- compacted run -> the segment holding its rows\n"
            f"SELECT regexp_extract(filename, '{runs_key}([^/]+)/{POINTER_FILE}$', 1) AS run_id,\n"
            f"       trim(content) AS segment\n"
            f"FROM read_text({_glob(root, 'runs', '*', POINTER_FILE)});")
    if snap.index.num_rows:
        out.append(
            "CREATE OR REPLACE VIEW runs AS  -- the manifest of every committed run\n"
            f"SELECT * FROM read_parquet({_glob(root, 'runs', '*', MANIFEST_FILE)}, hive_partitioning = true,\n"
            f"                          hive_types = {{'{PARTITION_COLUMN}': VARCHAR}}, union_by_name = true);")
    for table in [*[t for t in TABLES if t in found and t != "runs"], *sorted(found - set(TABLES))]:
        sources = []
        if table in own:
            not_compacted = (f"\nWHERE {PARTITION_COLUMN} NOT IN (SELECT run_id FROM {_POINTERS_VIEW})"
                             if has_pointers else "")
            sources.append(
                f"SELECT * FROM read_parquet({_glob(root, 'runs', '*', table, '*.parquet')}, hive_partitioning = true,\n"
                f"                          hive_types = {{'{PARTITION_COLUMN}': VARCHAR}}, union_by_name = true)"
                + not_compacted)
        if table in segmented:
            sources.append(
                f"SELECT s.* EXCLUDE (filename)\n"
                f"FROM read_parquet({_glob(root, 'segments', '*', table, '*.parquet')}, hive_partitioning = false,\n"
                f"                  filename = true, union_by_name = true) AS s\n"
                f"JOIN {_POINTERS_VIEW} AS p ON p.run_id = s.{PARTITION_COLUMN}\n"
                f" AND p.segment = regexp_extract(s.filename, '{SEGMENT_PREFIX}([^/]+)/{table}/', 1)")
        if sources and table == "samples":  # one layout, lakes written before included (pipelines/lake/layout.py)
            present = set().union(*snap.columns(table)) | {PARTITION_COLUMN}
            types = {f.name: f.type for f in TABLES[table]}
            select = ",\n       ".join(layout.samples_select_sql(
                TABLES[table].names, present, _quote, lambda n: f"CAST(NULL AS {_duck_type(types[n])}) AS {_quote(n)}"))
            out.append(f"CREATE OR REPLACE VIEW {_quote(table)} AS\nSELECT {select}\nFROM (\n"
                       + "\nUNION ALL BY NAME\n".join(sources) + "\n);")
            out.append(layout.one_disk_view_sql().rstrip())
        elif sources:
            out.append(f"CREATE OR REPLACE VIEW {_quote(table)} AS\n" + "\nUNION ALL BY NAME\n".join(sources) + ";")
    return "\n".join(out) + "\n"


def write_views_database(lake: Lake, database: Path) -> list[str]:
    """The views of :func:`plain_views_sql` stored in the DuckDB file ``database`` (created or updated);
    returns the view names."""
    import duckdb

    sql = plain_views_sql(lake)
    con = duckdb.connect(str(database), config={"autoinstall_known_extensions": False,
                                                "autoload_known_extensions": False})
    try:
        con.execute(sql)
        return [r[0] for r in con.execute("SELECT view_name FROM duckdb_views() WHERE NOT internal "
                                          "ORDER BY view_name").fetchall()]
    finally:
        con.close()
