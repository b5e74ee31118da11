"""The parquet data lake: declared schemas, staged atomic runs, DuckDB views (docs/CONTRACTS.md)."""
from .schema import TABLES, register_table, table_schema
from .store import Lake, LakeError, RunWriter, code_version, default_lake_root, make_run_id

__all__ = ["Lake", "LakeError", "RunWriter", "TABLES", "code_version", "default_lake_root", "make_run_id",
           "register_table", "table_schema"]
