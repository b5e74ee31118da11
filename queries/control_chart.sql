-- name: control_chart
-- grain: one row per reducer of one evaluation with both maxima, in order of measurement
-- description: the individuals of the I-MR control charts: each reducer's max KE and max backlash,
--   ordered by the latest measurement of its parts (by sample index where no time is known);
--   reducers interfering at every angle have no maxima and are left out.
-- brief: reducer, max_ke_arcsec, max_backlash_arcsec, measured_at_utc
-- parameters:
--   $run_id  VARCHAR  the evaluate run
WITH times AS (
    SELECT a.run_id, a.sample_index, max(i.measured_at_utc) AS t
    FROM assemblies AS a
    JOIN inspections AS i ON i.run_id = a.run_id AND i.part_kind = a.part_kind AND i.part_serial = a.part_serial
    GROUP BY a.run_id, a.sample_index
)
SELECT
    coalesce(r.serial, CAST(r.sample_index AS VARCHAR))::VARCHAR AS reducer,  -- serial, else sample index
    r.max_ke_arcsec::DOUBLE AS max_ke_arcsec,
    r.max_backlash_arcsec::DOUBLE AS max_backlash_arcsec,
    t.t AS measured_at_utc                                                    -- latest part measurement
FROM results AS r
LEFT JOIN times AS t ON t.run_id = r.sample_run_id AND t.sample_index = r.sample_index
WHERE r.run_id = $run_id AND r.max_ke_arcsec IS NOT NULL AND r.max_backlash_arcsec IS NOT NULL
ORDER BY t.t NULLS LAST, r.sample_index
