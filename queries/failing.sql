-- name: failing
-- grain: one row per failing or near-limit reducer of one results run, worst first
-- description: the reducers of a results run that fail (interference, binding of an assembly's
--   disks, or max KE / max backlash above its limit; pipelines/model/failure.py) or come within the fraction $near of a limit, with
--   serial, maxima, interference and the smallest clearance. Worst first: interfering, then by the
--   larger of max KE / KE limit and max backlash / backlash limit. `cyclo query failing` adds each
--   reducer's causes after the SQL (pipelines/lake/query_extras.py): cause_part, cause_feature,
--   cause_deviation_um, cause_zone_um (the part outside its zone by the largest ratio),
--   n_parts_outside and causes (every such feature in words).
-- brief: serial, verdict, max_ke_arcsec, max_backlash_arcsec, is_interfering, cause_part, cause_feature
-- parameters:
--   $run_id  VARCHAR = required  results run (from `cyclo evaluate`)
--   $near    DOUBLE  = 0.9       a passing reducer above this fraction of a limit is listed as near
WITH params AS (
    SELECT CAST($run_id AS VARCHAR) AS run_id, CAST($near AS DOUBLE) AS near
),
judged AS (
    SELECT
        r.*,
        cyclo_is_failure(r.is_interfering, r.max_ke_arcsec, r.ke_limit_arcsec, is_binding := r.is_binding) AS ke_fails,
        cyclo_is_failure(r.is_interfering, r.max_backlash_arcsec, r.backlash_limit_arcsec,
                         is_binding := r.is_binding) AS backlash_fails,
        greatest(r.max_ke_arcsec / r.ke_limit_arcsec, r.max_backlash_arcsec / r.backlash_limit_arcsec) AS worst_ratio,
        p.near
    FROM results AS r
    JOIN params AS p ON r.run_id = p.run_id
)
SELECT
    sample_index::BIGINT AS sample_index,                        -- reducer index in the samples run
    serial::VARCHAR AS serial,                                   -- reducer serial (null for Monte Carlo)
    CASE WHEN ke_fails OR backlash_fails THEN 'FAIL' ELSE 'near' END::VARCHAR AS verdict,
    concat_ws(', ', CASE WHEN is_interfering THEN 'interference' END,
              CASE WHEN is_binding THEN 'binding' END,
              CASE WHEN max_ke_arcsec > ke_limit_arcsec THEN 'KE' END,
              CASE WHEN max_backlash_arcsec > backlash_limit_arcsec THEN 'backlash' END)::VARCHAR
        AS failure_modes,                                        -- empty for near-limit reducers
    max_ke_arcsec::DOUBLE AS max_ke_arcsec,                      -- null if every angle interferes
    max_backlash_arcsec::DOUBLE AS max_backlash_arcsec,
    ke_limit_arcsec::DOUBLE AS ke_limit_arcsec,
    backlash_limit_arcsec::DOUBLE AS backlash_limit_arcsec,
    is_interfering::BOOLEAN AS is_interfering,
    n_interfering_angles::INTEGER AS n_interfering_angles,
    min_clearance_mm::DOUBLE AS min_clearance_mm,                -- < 0: a pin overlaps the disk
    maxima_method::VARCHAR AS maxima_method,                     -- how the maxima and the count were obtained
    start_deg::DOUBLE AS start_deg,                              -- the input grid of the evaluation
    stop_deg::DOUBLE AS stop_deg,
    step_deg::DOUBLE AS step_deg,
    sample_run_id::VARCHAR AS sample_run_id
FROM judged
WHERE ke_fails OR backlash_fails OR worst_ratio > near
ORDER BY (ke_fails OR backlash_fails) DESC, is_interfering DESC, worst_ratio DESC NULLS FIRST, sample_index
