-- name: predicted_vs_measured
-- grain: one row per reducer serial with an end-of-line test and a prediction
-- description: cyclo's predicted max KE and max backlash of each tested reducer next to the test
--   rig's transmission error p-p and lost motion (eol_tests, written by `cyclo eol`), and their
--   differences (measured − predicted). The prediction is the serial's row of the given results
--   run, or of its latest results run; its profile model is `measured` where the reducer's disk was
--   evaluated on its trace. The latest test of a serial counts.
-- parameters:
--   $results_run_id  VARCHAR = NULL  results run of the predictions (NULL: each serial's latest)
WITH params AS (
    SELECT CAST($results_run_id AS VARCHAR) AS results_run_id
),
predicted AS (
    SELECT
        r.run_id, r.serial, r.sample_index, r.max_ke_arcsec, r.max_backlash_arcsec, r.solver, r.step_deg,
        r.ke_limit_arcsec, r.backlash_limit_arcsec,
        row_number() OVER (PARTITION BY r.serial ORDER BY runs.created_at_utc DESC, r.run_id DESC) AS recency
    FROM results AS r
    JOIN runs ON runs.run_id = r.run_id
    CROSS JOIN params AS p
    WHERE r.serial IS NOT NULL AND (p.results_run_id IS NULL OR r.run_id = p.results_run_id)
),
tested AS (
    SELECT e.*, row_number() OVER (PARTITION BY e.serial ORDER BY e.tested_at_utc DESC, e.run_id DESC) AS recency
    FROM eol_tests AS e
)
SELECT
    t.serial::VARCHAR                                               AS serial,
    p.run_id::VARCHAR                                               AS results_run_id,
    t.run_id::VARCHAR                                               AS eol_run_id,
    p.solver::VARCHAR                                               AS solver,
    coalesce(rp.profile_model, 'parametric')::VARCHAR               AS profile_model,
    p.max_ke_arcsec::DOUBLE                                         AS predicted_max_ke_arcsec,
    t.measured_max_ke_arcsec::DOUBLE                                AS measured_max_ke_arcsec,
    (t.measured_max_ke_arcsec - p.max_ke_arcsec)::DOUBLE            AS ke_difference_arcsec,
    p.max_backlash_arcsec::DOUBLE                                   AS predicted_max_backlash_arcsec,
    t.measured_max_backlash_arcsec::DOUBLE                          AS measured_max_backlash_arcsec,
    (t.measured_max_backlash_arcsec - p.max_backlash_arcsec)::DOUBLE AS backlash_difference_arcsec,
    t.test_rig::VARCHAR                                             AS test_rig,
    t.tested_at_utc                                                 AS tested_at_utc,
    p.ke_limit_arcsec::DOUBLE                                       AS ke_limit_arcsec,       -- of the prediction
    p.backlash_limit_arcsec::DOUBLE                                 AS backlash_limit_arcsec
FROM tested AS t
JOIN predicted AS p ON p.serial = t.serial AND p.recency = 1
LEFT JOIN result_profiles AS rp ON rp.run_id = p.run_id AND rp.sample_index = p.sample_index
WHERE t.recency = 1
ORDER BY t.serial
