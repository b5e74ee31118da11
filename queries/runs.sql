-- name: runs
-- grain: one row per committed run, oldest first
-- description: the lake's run manifest (what `cyclo evaluate RUN` and `cyclo report RUN` take).
-- parameters:
--   $kind  VARCHAR = NULL  only runs of this kind: sample, evaluate, ingest, ... (NULL: all)
WITH params AS (
    SELECT CAST($kind AS VARCHAR) AS kind
)
SELECT
    m.run_id::VARCHAR AS run_id,
    m.kind::VARCHAR AS kind,
    m.status::VARCHAR AS status,                                 -- committed (only committed runs are visible)
    m.created_at_utc::TIMESTAMPTZ AS created_at_utc,
    m.committed_at_utc::TIMESTAMPTZ AS committed_at_utc,
    m.seed::BIGINT AS seed,                                      -- null if nothing random
    m.code_version::VARCHAR AS code_version,
    m.tables_json::VARCHAR AS tables_json,                       -- table -> rows written
    m.parameters_json::VARCHAR AS parameters_json
FROM runs AS m
CROSS JOIN params AS p
WHERE p.kind IS NULL OR m.kind = p.kind
ORDER BY m.created_at_utc, m.run_id
