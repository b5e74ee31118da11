"""The parquet data lake: declared schemas, staged atomic runs, DuckDB views (docs/ARCHITECTURE.md)."""
from .schema import COLUMNS, TABLES, table_schema
from .store import Lake, LakeError, RunWriter, code_version, default_lake_root, make_run_id

__all__ = ["COLUMNS", "Lake", "LakeError", "RunWriter", "TABLES", "code_version", "default_lake_root",
           "make_run_id", "table_schema"]
