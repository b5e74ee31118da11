-- name: inspection_features
-- grain: one row per measured quantity of each part, in one normalised form for CSV and AQDEF lots
-- description: the inspections table with the feature names made the same whatever the file
--   layout: ring holes as hole_radial_deviation (mm) and hole_angular_deviation (deg) also where
--   the file gave hole_x / hole_y (then both are derived from the centre: radius - Rp, angle - psi_i,
--   psi_i = 2 pi i / np), cranks as eccentricity_deviation (mm, ea - e) also where the file gave
--   eccentricity. raw_feature and raw_value keep what the file said (for a hole centre given as
--   x, y: 'hole_x,hole_y' and 'x, y').
-- brief: lot, part_kind, part_serial, feature_index, feature, value, unit, raw_feature
-- parameters:
--   $lot        VARCHAR = NULL  only this lot (NULL: every lot)
--   $part_kind  VARCHAR = NULL  only ring, pin, disk or crank (NULL: all)
WITH params AS (
    SELECT CAST($lot AS VARCHAR) AS lot, CAST($part_kind AS VARCHAR) AS part_kind
),
lots AS (
    SELECT m.run_id, json_extract_string(m.parameters_json, '$.lot') AS lot, d.np, d.Rp_mm, d.e_mm
    FROM runs AS m JOIN designs AS d ON d.run_id = m.run_id
    WHERE m.kind = 'ingest'
),
centres AS (  -- hole centres given as x, y
    SELECT i.run_id, i.part_kind, i.part_serial, i.feature_index,
           max(i.value) FILTER (WHERE i.feature = 'hole_x') AS x,
           max(i.value) FILTER (WHERE i.feature = 'hole_y') AS y
    FROM inspections AS i
    WHERE i.feature IN ('hole_x', 'hole_y')
    GROUP BY ALL
),
derived AS (
    SELECT c.run_id, c.part_kind, c.part_serial, c.feature_index, 'hole_radial_deviation' AS feature,
           sqrt(c.x * c.x + c.y * c.y) - l.Rp_mm AS value, 'mm' AS unit, 'hole_x,hole_y' AS raw_feature,
           [c.x, c.y] AS raw_value
    FROM centres AS c JOIN lots AS l USING (run_id)
    UNION ALL
    SELECT c.run_id, c.part_kind, c.part_serial, c.feature_index, 'hole_angular_deviation',
           degrees(atan2(-c.x * sin(2 * pi() * c.feature_index / l.np) + c.y * cos(2 * pi() * c.feature_index / l.np),
                         c.x * cos(2 * pi() * c.feature_index / l.np) + c.y * sin(2 * pi() * c.feature_index / l.np))),
           'deg', 'hole_x,hole_y', [c.x, c.y]
    FROM centres AS c JOIN lots AS l USING (run_id)
),
direct AS (
    SELECT i.run_id, i.part_kind, i.part_serial, i.feature_index,
           CASE WHEN i.feature = 'eccentricity' THEN 'eccentricity_deviation' ELSE i.feature END AS feature,
           CASE WHEN i.feature = 'eccentricity' THEN i.value - l.e_mm ELSE i.value END AS value,
           i.unit, i.feature AS raw_feature, [i.value] AS raw_value
    FROM inspections AS i JOIN lots AS l USING (run_id)
    WHERE i.feature NOT IN ('hole_x', 'hole_y')
)
SELECT
    l.lot::VARCHAR AS lot,
    f.part_kind::VARCHAR AS part_kind,
    f.part_serial::VARCHAR AS part_serial,
    f.feature_index::INTEGER AS feature_index,                   -- hole or tooth; null if one per part
    f.feature::VARCHAR AS feature,                               -- normalised name
    f.value::DOUBLE AS value,                                    -- normalised value, in unit
    f.unit::VARCHAR AS unit,                                     -- mm or deg
    f.raw_feature::VARCHAR AS raw_feature,                       -- feature(s) as stored from the file
    array_to_string(f.raw_value, ', ')::VARCHAR AS raw_value,    -- value(s) as stored (mm or deg)
    f.run_id::VARCHAR AS ingest_run_id
FROM (SELECT * FROM derived UNION ALL SELECT * FROM direct) AS f
JOIN lots AS l USING (run_id)
CROSS JOIN params AS p
WHERE (p.lot IS NULL OR l.lot = p.lot) AND (p.part_kind IS NULL OR f.part_kind = p.part_kind)
ORDER BY f.run_id, f.part_kind, f.part_serial, f.feature, f.feature_index
