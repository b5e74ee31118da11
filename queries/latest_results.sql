-- name: latest_results
-- grain: one row per reducer of the newest results run of each samples run (lot), kinds kept apart
-- description: the current answer for every lot: for each samples run (an inspected lot or a Monte
--   Carlo run), the reducers of its newest results run only, with result_kind telling inspection
--   (a measured lot), monte_carlo (sampled reducers) and sensitivity (sweep points: one parameter
--   moved far from nominal, never a lot) apart, so that no one averages sweep rows with a lot.
-- brief: result_kind, lot, serial, max_ke_arcsec, max_backlash_arcsec, is_interfering
-- parameters:
--   $result_kind  VARCHAR = NULL  inspection, monte_carlo or sensitivity (NULL: all)
--   $lot          VARCHAR = NULL  only this lot (NULL: all)
WITH params AS (
    SELECT CAST($result_kind AS VARCHAR) AS result_kind, CAST($lot AS VARCHAR) AS lot
),
classified AS (
    SELECT
        m.run_id AS results_run_id,
        m.committed_at_utc,
        coalesce(json_extract_string(m.parameters_json, '$.sample_run_id'), m.run_id) AS sample_run_id,
        CASE
            WHEN m.kind = 'sensitivity' THEN 'sensitivity'
            WHEN s.kind = 'ingest' THEN 'inspection'
            WHEN s.kind = 'sample' THEN 'monte_carlo'
            ELSE coalesce(s.kind, m.kind)
        END AS result_kind,
        json_extract_string(s.parameters_json, '$.lot') AS lot
    FROM runs AS m
    LEFT JOIN runs AS s ON s.run_id = json_extract_string(m.parameters_json, '$.sample_run_id')
    WHERE m.run_id IN (SELECT DISTINCT run_id FROM results)
),
newest AS (
    SELECT *, row_number() OVER (PARTITION BY sample_run_id ORDER BY committed_at_utc DESC, results_run_id DESC) AS k
    FROM classified
)
SELECT
    n.result_kind::VARCHAR AS result_kind,                       -- inspection | monte_carlo | sensitivity | ...
    n.lot::VARCHAR AS lot,                                       -- ingest lot; null unless inspection
    n.sample_run_id::VARCHAR AS sample_run_id,
    n.results_run_id::VARCHAR AS results_run_id,                 -- newest results of that samples run
    r.sample_index::BIGINT AS sample_index,
    r.serial::VARCHAR AS serial,
    r.max_ke_arcsec::DOUBLE AS max_ke_arcsec,
    r.max_backlash_arcsec::DOUBLE AS max_backlash_arcsec,
    r.is_interfering::BOOLEAN AS is_interfering,
    r.min_clearance_mm::DOUBLE AS min_clearance_mm,
    r.is_ke_failure::BOOLEAN AS is_ke_failure,
    r.is_backlash_failure::BOOLEAN AS is_backlash_failure,
    r.step_deg::DOUBLE AS step_deg
FROM newest AS n
JOIN results AS r ON r.run_id = n.results_run_id
CROSS JOIN params AS p
WHERE n.k = 1 AND (p.result_kind IS NULL OR n.result_kind = p.result_kind) AND (p.lot IS NULL OR n.lot = p.lot)
ORDER BY n.result_kind, n.lot, n.sample_run_id, r.sample_index
