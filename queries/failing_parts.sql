-- name: failing_parts
-- grain: one row per feature outside its tolerance zone of a part of a failing reducer (newest
--   evaluation of each inspected lot); with $all_parts, one row per part of a failing reducer
-- description: the parts of failing reducers whose deviation lies outside its zone, with the
--   feature, deviation and zone (computed by pipelines/views/diagnose.py after the SQL: plain DuckDB gets
--   every part of the failing reducers, as with $all_parts), the reducer, its failure modes and lot.
-- brief: lot, serial, part_kind, part_serial, position, feature, deviation_um, zone_um
-- parameters:
--   $lot        VARCHAR = NULL   only this lot (NULL: every lot)
--   $all_parts  BOOLEAN = false  every part of the failing reducers, inside its zones or not
WITH params AS (
    SELECT CAST($lot AS VARCHAR) AS lot, CAST($all_parts AS BOOLEAN) AS all_parts
),
evaluations AS (
    SELECT run_id, json_extract_string(parameters_json, '$.sample_run_id') AS sample_run_id,
           row_number() OVER (PARTITION BY json_extract_string(parameters_json, '$.sample_run_id')
                              ORDER BY committed_at_utc DESC, run_id DESC) AS k
    FROM runs WHERE kind = 'evaluate'
)
SELECT
    l.lot::VARCHAR AS lot,
    a.part_kind::VARCHAR AS part_kind,
    a.part_serial::VARCHAR AS part_serial,
    a.position::INTEGER AS position,                             -- hole of a pin
    a.serial::VARCHAR AS serial,                                 -- the failing reducer
    concat_ws(', ', CASE WHEN r.is_interfering THEN 'interference' END,
              CASE WHEN r.max_ke_arcsec > r.ke_limit_arcsec THEN 'KE' END,
              CASE WHEN r.max_backlash_arcsec > r.backlash_limit_arcsec THEN 'backlash' END)::VARCHAR AS failure_modes,
    r.max_ke_arcsec::DOUBLE AS max_ke_arcsec,
    r.max_backlash_arcsec::DOUBLE AS max_backlash_arcsec,
    e.run_id::VARCHAR AS results_run_id
FROM evaluations AS e
JOIN results AS r ON r.run_id = e.run_id
JOIN assemblies AS a ON a.run_id = e.sample_run_id AND a.sample_index = r.sample_index
LEFT JOIN lots AS l ON l.run_id = a.run_id
CROSS JOIN params AS p
WHERE e.k = 1 AND (r.is_ke_failure OR r.is_backlash_failure) AND (p.lot IS NULL OR l.lot = p.lot)
ORDER BY l.lot, a.serial, CASE a.part_kind WHEN 'ring' THEN 0 WHEN 'pin' THEN 1 WHEN 'disk' THEN 2 ELSE 3 END,
         a.position
