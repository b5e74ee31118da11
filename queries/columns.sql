-- name: columns
-- grain: one row per column of each lake table
-- description: the column docs of pipelines/lake/schema.py for SQL users: table, column, type,
--   unit, whether it may be null, and what it holds (the lake_columns table is registered from
--   the schema before the query runs; pipelines/lake/query_extras.py).
-- brief: table_name, column_name, unit, doc
-- parameters:
--   $table  VARCHAR = NULL  only this table (NULL: every table)
SELECT table_name, column_name, type, unit, is_nullable, doc
FROM lake_columns
WHERE CAST($table AS VARCHAR) IS NULL OR table_name = CAST($table AS VARCHAR)
ORDER BY table_order, column_order
