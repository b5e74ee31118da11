-- name: reducer_parts
-- grain: one row per part of each measured reducer (ingest runs)
-- description: reducer -> parts: which ring, pins (hole 1..np), disk and crank make each reducer,
--   with its lot and how many values of the part were measured; the newest ingest holding the
--   reducer serial first.
-- brief: lot, serial, part_kind, position, part_serial, n_measured_values
-- parameters:
--   $serial  VARCHAR = NULL  only this reducer (NULL: every reducer)
--   $lot     VARCHAR = NULL  only this lot (NULL: every lot)
WITH params AS (
    SELECT CAST($serial AS VARCHAR) AS serial, CAST($lot AS VARCHAR) AS lot
),
measured AS (
    SELECT run_id, part_kind, part_serial, count(*) AS n_values, max(measured_at_utc) AS measured_at_utc
    FROM inspections
    GROUP BY run_id, part_kind, part_serial
)
SELECT
    l.lot::VARCHAR AS lot,                                       -- cyclo ingest --lot
    a.serial::VARCHAR AS serial,                                 -- reducer serial
    a.part_kind::VARCHAR AS part_kind,                           -- ring | pin | disk | crank
    a.position::INTEGER AS position,                             -- hole of a pin; null otherwise
    a.part_serial::VARCHAR AS part_serial,
    coalesce(m.n_values, 0)::BIGINT AS n_measured_values,        -- rows of inspections for the part
    m.measured_at_utc::TIMESTAMPTZ AS measured_at_utc,           -- latest measurement of the part, if known
    a.run_id::VARCHAR AS ingest_run_id,
    a.sample_index::BIGINT AS sample_index
FROM assemblies AS a
JOIN runs AS r ON r.run_id = a.run_id
LEFT JOIN lots AS l ON l.run_id = a.run_id
LEFT JOIN measured AS m ON m.run_id = a.run_id AND m.part_kind = a.part_kind AND m.part_serial = a.part_serial
CROSS JOIN params AS p
WHERE (p.serial IS NULL OR a.serial = p.serial) AND (p.lot IS NULL OR l.lot = p.lot)
ORDER BY r.committed_at_utc DESC, a.run_id, a.serial,
         CASE a.part_kind WHEN 'ring' THEN 0 WHEN 'pin' THEN 1 WHEN 'disk' THEN 2 ELSE 3 END, a.position
