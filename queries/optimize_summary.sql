-- name: optimize_summary
-- grain: one row per optimize run (with its latest verification, if any), oldest first
-- description: the layout of thesis Tables 4-2..4-9 and 4-10..4-13 side by side: optimum
--   objective and tolerance zones, modification, failures in the optimisation (Ns samples at the
--   optimisation step) and in the verification (fresh draws), and the run times.
-- parameters:
--   $run_id  VARCHAR = NULL  optimize run (NULL: every optimize run)
WITH params AS (
    SELECT CAST($run_id AS VARCHAR) AS run_id
),
latest_verification AS (
    SELECT v.*, row_number() OVER (PARTITION BY v.optimize_run_id ORDER BY m.created_at_utc DESC, v.run_id DESC) AS k
    FROM optimize_verifications AS v
    JOIN runs AS m ON m.run_id = v.run_id
)
SELECT
    o.run_id::VARCHAR AS run_id,                                 -- optimize run
    o.problem_class::INTEGER AS problem_class,                   -- 1 fixed modification, 2 optimised
    o.driver::VARCHAR AS driver,
    o.samples::BIGINT AS samples,                                -- Ns per evaluation
    o.n_evaluations::BIGINT AS n_evaluations,
    o.n_feasible::BIGINT AS n_feasible,
    o.objective_mm::DOUBLE AS objective_mm,                      -- f = sum(w * TZ); the thesis prints -f
    o.tz_A_Rrp_mm::DOUBLE AS tz_A_Rrp_mm,
    o.tz_A_Rp_mm::DOUBLE AS tz_A_Rp_mm,
    o.tz_Re_mm::DOUBLE AS tz_Re_mm,
    o.tz_D_A_mm::DOUBLE AS tz_D_A_mm,
    o.tz_Fp_mm::DOUBLE AS tz_Fp_mm,
    o.tz_A_A_mm::DOUBLE AS tz_A_A_mm,
    o.dRp_mm::DOUBLE AS dRp_mm,
    o.dRrp_mm::DOUBLE AS dRrp_mm,
    o.n_ke_failures::BIGINT AS optimisation_ke_failures,          -- at the optimum, of Ns
    o.n_backlash_failures::BIGINT AS optimisation_backlash_failures,
    o.wall_seconds::DOUBLE AS optimisation_wall_seconds,
    v.samples::BIGINT AS verification_samples,                   -- fresh draws (thesis: 2000 at 1 deg)
    v.step_deg::DOUBLE AS verification_step_deg,
    v.n_ke_failures::BIGINT AS verification_ke_failures,         -- "未達目標數量", KE
    v.n_backlash_failures::BIGINT AS verification_backlash_failures,
    (100 * (1 - v.n_ke_failures / v.samples))::DOUBLE AS verification_ke_reliability_pct,
    (100 * (1 - v.n_backlash_failures / v.samples))::DOUBLE AS verification_backlash_reliability_pct,
    v.wall_seconds::DOUBLE AS verification_wall_seconds,
    v.results_run_id::VARCHAR AS verification_results_run_id,
    o.verify_verdict::VARCHAR AS recommendation_verdict,          -- the optimisation's own fresh verification
    o.repair_steps::BIGINT AS repair_steps,
    v.ke_failure_bound::DOUBLE AS verification_ke_failure_bound,   -- one-sided Clopper-Pearson upper bound
    v.backlash_failure_bound::DOUBLE AS verification_backlash_failure_bound,
    v.verdict::VARCHAR AS verification_verdict                    -- PASS: both bounds <= Pc
FROM optimize_results AS o
CROSS JOIN params AS p
LEFT JOIN latest_verification AS v ON v.optimize_run_id = o.run_id AND v.k = 1
LEFT JOIN runs AS m ON m.run_id = o.run_id
WHERE p.run_id IS NULL OR o.run_id = p.run_id
ORDER BY m.created_at_utc, o.run_id
