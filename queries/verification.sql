-- name: verification
-- grain: one row per results run (results.run_id), oldest first
-- description: the layout of thesis Table 4-10 (verification of optimised tolerances, §4.5.2):
--   per run its modification and tolerance zones, samples, KE / backlash failures (the recorded
--   failure flags), interference count, failure rates, reliability (1 - rate, %), and the largest
--   max KE and max backlash over the samples.
-- parameters:
--   $run_id  VARCHAR = NULL  results run to show (NULL: every run)
WITH params AS (
    SELECT CAST($run_id AS VARCHAR) AS run_id
),
per_run AS (
    SELECT
        r.run_id,
        min(r.sample_run_id) AS sample_run_id,
        min(r.solver) AS solver,
        min(r.step_deg) AS step_deg,
        count(*) AS n,
        count_if(r.is_ke_failure) AS k_ke,
        count_if(r.is_backlash_failure) AS k_bl,
        count_if(r.is_interfering) AS k_int,
        bool_and(r.is_ke_failure IS NOT NULL) AS has_ke,
        bool_and(r.is_backlash_failure IS NOT NULL) AS has_bl,
        max(r.max_ke_arcsec) AS ke_max,
        max(r.max_backlash_arcsec) AS bl_max
    FROM results AS r
    CROSS JOIN params AS p
    WHERE p.run_id IS NULL OR r.run_id = p.run_id
    GROUP BY r.run_id
)
SELECT
    pr.run_id::VARCHAR AS run_id,                                -- results run
    pr.sample_run_id::VARCHAR AS sample_run_id,                  -- run holding the samples
    d.dRp_mm::DOUBLE AS dRp_mm,                                  -- modification of the samples
    d.dRrp_mm::DOUBLE AS dRrp_mm,
    d.tz_A_Rrp_mm::DOUBLE AS tz_A_Rrp_mm,                        -- tolerance zones (null if inspected)
    d.tz_A_Rp_mm::DOUBLE AS tz_A_Rp_mm,
    d.tz_Re_mm::DOUBLE AS tz_Re_mm,
    d.tz_D_A_mm::DOUBLE AS tz_D_A_mm,
    d.tz_Fp_mm::DOUBLE AS tz_Fp_mm,
    d.tz_A_A_mm::DOUBLE AS tz_A_A_mm,
    pr.solver::VARCHAR AS solver,
    pr.step_deg::DOUBLE AS step_deg,
    pr.n::BIGINT AS n_samples,
    CASE WHEN pr.has_ke THEN pr.k_ke END::BIGINT AS n_ke_failures,       -- "未達目標數量", KE
    CASE WHEN pr.has_bl THEN pr.k_bl END::BIGINT AS n_backlash_failures, -- "未達目標數量", backlash
    pr.k_int::BIGINT AS n_interfering,
    CASE WHEN pr.has_ke THEN pr.k_ke / pr.n END::DOUBLE AS ke_failure_rate,        -- fraction 0..1
    CASE WHEN pr.has_bl THEN pr.k_bl / pr.n END::DOUBLE AS backlash_failure_rate,
    CASE WHEN pr.has_ke THEN 100 * (1 - pr.k_ke / pr.n) END::DOUBLE AS ke_reliability_pct,     -- "可靠度"
    CASE WHEN pr.has_bl THEN 100 * (1 - pr.k_bl / pr.n) END::DOUBLE AS backlash_reliability_pct,
    pr.ke_max::DOUBLE AS max_max_ke_arcsec,                      -- largest max KE of the samples
    pr.bl_max::DOUBLE AS max_max_backlash_arcsec                 -- largest max backlash of the samples
FROM per_run AS pr
LEFT JOIN designs AS d ON d.run_id = pr.run_id
LEFT JOIN runs AS m ON m.run_id = pr.run_id
ORDER BY m.created_at_utc, pr.run_id
