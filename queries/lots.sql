-- name: lots
-- grain: one row per inspection lot (ingest run) with its newest evaluation
-- description: per lot, the reducers, the failures per mode (KE, backlash, interference) and the
--   worst reducers (interfering first, then by the larger of max KE / KE limit and max backlash /
--   backlash limit). DuckDB has no beta quantile, so the two-sided 95 % Clopper-Pearson intervals
--   of the failure rates (columns *_rate_lower/_upper, pipelines/model/bounds.py) are added
--   in Python after the query (pipelines/lake/query_extras.py); plain SQL users get the counts.
-- brief: lot, n_reducers, n_ke_failures, n_backlash_failures, n_interfering, worst_reducers
-- parameters:
--   $lot    VARCHAR = NULL  only this lot (NULL: every lot)
--   $worst  INTEGER = 3     how many worst reducers to list
WITH params AS (
    SELECT CAST($lot AS VARCHAR) AS lot, CAST($worst AS INTEGER) AS worst
),
lots AS (
    SELECT run_id AS ingest_run_id, json_extract_string(parameters_json, '$.lot') AS lot, created_at_utc
    FROM runs
    WHERE kind = 'ingest'
),
evaluations AS (  -- the newest evaluate run of each ingest run
    SELECT run_id AS results_run_id, json_extract_string(parameters_json, '$.sample_run_id') AS ingest_run_id,
           row_number() OVER (PARTITION BY json_extract_string(parameters_json, '$.sample_run_id')
                              ORDER BY committed_at_utc DESC, run_id DESC) AS newest
    FROM runs
    WHERE kind = 'evaluate'
),
judged AS (
    SELECT
        l.lot, l.ingest_run_id, e.results_run_id, r.serial, r.is_interfering, r.max_ke_arcsec,
        r.max_backlash_arcsec, r.is_ke_failure, r.is_backlash_failure,
        row_number() OVER (PARTITION BY e.results_run_id ORDER BY r.is_interfering DESC,
            greatest(r.max_ke_arcsec / r.ke_limit_arcsec, r.max_backlash_arcsec / r.backlash_limit_arcsec)
            DESC NULLS FIRST, r.serial) AS rank
    FROM lots AS l
    JOIN evaluations AS e ON e.ingest_run_id = l.ingest_run_id AND e.newest = 1
    JOIN results AS r ON r.run_id = e.results_run_id
    CROSS JOIN params AS p
    WHERE p.lot IS NULL OR l.lot = p.lot
)
SELECT
    min(lot)::VARCHAR AS lot,                                    -- cyclo ingest --lot (default: folder name)
    ingest_run_id::VARCHAR AS ingest_run_id,
    results_run_id::VARCHAR AS results_run_id,                   -- newest evaluation of the lot
    count(*)::BIGINT AS n_reducers,
    count_if(is_ke_failure)::BIGINT AS n_ke_failures,            -- interfering or max KE > limit
    count_if(is_backlash_failure)::BIGINT AS n_backlash_failures,
    count_if(is_interfering)::BIGINT AS n_interfering,
    count_if(is_ke_failure OR is_backlash_failure)::BIGINT AS n_failures,
    max(max_ke_arcsec)::DOUBLE AS worst_max_ke_arcsec,
    max(max_backlash_arcsec)::DOUBLE AS worst_max_backlash_arcsec,
    string_agg(serial, ' ' ORDER BY rank) FILTER (WHERE rank <= (SELECT worst FROM params))::VARCHAR
        AS worst_reducers                                        -- serials, worst first
FROM judged
GROUP BY ingest_run_id, results_run_id
ORDER BY min(lot), ingest_run_id
