-- name: runs
-- grain: one row per committed run, oldest first
-- description: the lake's run manifest (what `cyclo evaluate RUN` and `cyclo report RUN` take), with
--   the inspection lot of ingest runs and of the runs evaluating them. The table shows the brief
--   columns; `cyclo query runs --full` (or --format csv/json) adds the rest, parameters included.
--   With history (`cyclo query runs --history`): the replaced runs kept in the lake's _history
--   instead (status replaced, replaced_utc when; `cyclo lake restore RUN` puts one back).
-- brief: run_id, kind, lot, created_utc, seed
-- parameters:
--   $kind     VARCHAR = NULL   only runs of this kind: sample, evaluate, ingest, ... (NULL: all)
--   $history  BOOLEAN = false  the replaced runs kept in _history instead of the committed ones
WITH params AS (
    SELECT CAST($kind AS VARCHAR) AS kind, COALESCE(CAST($history AS BOOLEAN), false) AS history
),
listed AS (
    SELECT r.run_id, r.kind, r.status, r.created_at_utc, r.committed_at_utc, r.seed, r.parameters_json,
           r.code_version, r.tables_json, CAST(NULL AS TIMESTAMPTZ) AS replaced_at_utc
    FROM runs AS r CROSS JOIN params AS p
    WHERE NOT p.history
    UNION ALL
    SELECT h.run_id, h.kind, 'replaced', h.created_at_utc, h.committed_at_utc, h.seed, h.parameters_json,
           h.code_version, h.tables_json, h.replaced_at_utc::TIMESTAMPTZ
    FROM replaced_runs AS h CROSS JOIN params AS p
    WHERE p.history
),
parsed AS (  -- the JSON read once per run (a join on json_extract would parse it once per pair of runs)
    SELECT *, json_extract_string(parameters_json, '$.sample_run_id') AS sample_run_id,
           json_extract_string(parameters_json, '$.lot') AS own_lot
    FROM listed
),
lots AS (
    SELECT run_id, json_extract_string(parameters_json, '$.lot') AS lot FROM runs
)
SELECT
    m.run_id::VARCHAR AS run_id,
    m.kind::VARCHAR AS kind,
    COALESCE(m.own_lot, s.lot)::VARCHAR AS lot,                  -- ingest lot; null for Monte Carlo
    strftime(m.created_at_utc::TIMESTAMPTZ AT TIME ZONE 'UTC', '%Y-%m-%d %H:%M') AS created_utc,
    m.seed::BIGINT AS seed,                                      -- null if nothing random
    m.sample_run_id::VARCHAR AS sample_run_id,                   -- evaluated run, if any
    m.status::VARCHAR AS status,                                 -- committed (replaced: kept in _history)
    m.created_at_utc::TIMESTAMPTZ AS created_at_utc,
    m.committed_at_utc::TIMESTAMPTZ AS committed_at_utc,
    m.code_version::VARCHAR AS code_version,
    m.tables_json::VARCHAR AS tables_json,                       -- table -> rows written
    m.parameters_json::VARCHAR AS parameters_json,
    strftime(m.replaced_at_utc AT TIME ZONE 'UTC', '%Y-%m-%d %H:%M:%S') AS replaced_utc  -- history only
FROM parsed AS m
CROSS JOIN params AS p
LEFT JOIN lots AS s ON s.run_id = m.sample_run_id
WHERE p.kind IS NULL OR m.kind = p.kind
ORDER BY m.replaced_at_utc NULLS FIRST, m.created_at_utc, m.run_id
