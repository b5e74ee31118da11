-- name: failure_weeks
-- grain: one row per (lot, ISO week of measurement) of the newest evaluation of each inspected lot; a lot is
--   its ingest run (ingest_run_id), so two lots of one name in an older lake are never merged
-- description: failure rate per week of measurement: a reducer's week is that of its parts' latest
--   measured_at (reducers without one fall in week null). Counts per mode; the two-sided 95 %
--   Clopper-Pearson intervals (*_rate_lower/_upper) are added in Python (pipelines/lake/query_extras.py).
-- brief: lot, ingest_run_id, week, n_reducers, n_ke_failures, n_backlash_failures, n_interfering
-- parameters:
--   $lot  VARCHAR = NULL  only this lot (NULL: every lot)
WITH params AS (
    SELECT CAST($lot AS VARCHAR) AS lot
),
weeks AS (
    SELECT a.run_id, a.sample_index, date_trunc('week', max(i.measured_at_utc)) AS week
    FROM assemblies AS a
    JOIN inspections AS i ON i.run_id = a.run_id AND i.part_kind = a.part_kind AND i.part_serial = a.part_serial
    GROUP BY a.run_id, a.sample_index
),
evaluations AS (
    SELECT run_id, json_extract_string(parameters_json, '$.sample_run_id') AS sample_run_id,
           row_number() OVER (PARTITION BY json_extract_string(parameters_json, '$.sample_run_id')
                              ORDER BY committed_at_utc DESC, run_id DESC) AS k
    FROM runs WHERE kind = 'evaluate'
),
judged AS (
    SELECT json_extract_string(s.parameters_json, '$.lot') AS lot, s.run_id AS ingest_run_id, w.week, r.*
    FROM evaluations AS e
    JOIN runs AS s ON s.run_id = e.sample_run_id AND s.kind = 'ingest'
    JOIN results AS r ON r.run_id = e.run_id
    LEFT JOIN weeks AS w ON w.run_id = e.sample_run_id AND w.sample_index = r.sample_index
    WHERE e.k = 1
)
SELECT
    j.lot::VARCHAR AS lot,
    j.ingest_run_id::VARCHAR AS ingest_run_id,                   -- the lot's ingest run
    strftime(j.week, '%G-W%V')::VARCHAR AS week,                 -- ISO week of measurement
    count(*)::BIGINT AS n_reducers,
    count_if(j.is_ke_failure)::BIGINT AS n_ke_failures,
    count_if(j.is_backlash_failure)::BIGINT AS n_backlash_failures,
    count_if(j.is_interfering)::BIGINT AS n_interfering,
    count_if(j.is_ke_failure OR j.is_backlash_failure)::BIGINT AS n_failures
FROM judged AS j
CROSS JOIN params AS p
WHERE p.lot IS NULL OR j.lot = p.lot
GROUP BY j.lot, j.ingest_run_id, j.week
ORDER BY j.lot, j.ingest_run_id, j.week
