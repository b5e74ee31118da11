-- name: optimize_summary
-- grain: one row per fresh verification of each optimize run (its own repair attempts, then every
--   `cyclo verify`, in attempt order; a run never verified: one row with the verification columns
--   null), runs oldest first
-- description: the layout of thesis Tables 4-2..4-9 and 4-10..4-13 side by side: optimum
--   objective and tolerance zones, modification, failures in the optimisation (Ns samples at the
--   optimisation step) and in every verification (fresh draws: the plan (n, c), failures per mode,
--   verdict), the count pooled over the run's fresh streams (information), and the run times.
-- parameters:
--   $run_id  VARCHAR = NULL  optimize run (NULL: every optimize run)
WITH params AS (
    SELECT CAST($run_id AS VARCHAR) AS run_id
),
verification AS (
    SELECT v.*, m.kind AS recorded_by, m.created_at_utc AS verified_at_utc,
        count(*) OVER (PARTITION BY v.optimize_run_id) AS n_verifications,
        count_if(v.verdict = 'PASS') OVER (PARTITION BY v.optimize_run_id) AS n_passes,
        sum(v.samples) OVER (PARTITION BY v.optimize_run_id) AS pooled_samples,
        sum(v.n_ke_failures) OVER (PARTITION BY v.optimize_run_id) AS pooled_ke_failures,
        sum(v.n_backlash_failures) OVER (PARTITION BY v.optimize_run_id) AS pooled_backlash_failures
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
    CASE WHEN v.recorded_by = 'optimize' THEN 'optimisation' WHEN v.recorded_by IS NOT NULL THEN 'verify run'
         END::VARCHAR AS verification_recorded_by,                -- the optimisation's repair attempt or a later check
    v.run_id::VARCHAR AS verification_run_id,
    v.attempt::BIGINT AS verification_attempt,                   -- fresh stream index
    v.plan_samples::BIGINT AS verification_plan_samples,         -- n of the acceptance-sampling plan
    v.acceptance_number::BIGINT AS verification_acceptance_number, -- c: accept a mode with at most c failures
    v.aql::DOUBLE AS verification_aql,
    v.ltpd::DOUBLE AS verification_ltpd,
    v.producer_risk::DOUBLE AS verification_producer_risk,
    v.consumer_risk::DOUBLE AS verification_consumer_risk,       -- per attempt
    v.objective_mm::DOUBLE AS verification_objective_mm,         -- f of the verified zones (a repair step's)
    v.samples::BIGINT AS verification_samples,                   -- reducers judged (fewer than n: curtailed)
    coalesce(v.is_curtailed, false)::BOOLEAN AS verification_is_curtailed,
    v.step_deg::DOUBLE AS verification_step_deg,
    v.n_ke_failures::BIGINT AS verification_ke_failures,         -- KE, interference counted
    v.n_backlash_failures::BIGINT AS verification_backlash_failures,
    (100 * (1 - v.n_ke_failures / v.samples))::DOUBLE AS verification_ke_reliability_pct,
    (100 * (1 - v.n_backlash_failures / v.samples))::DOUBLE AS verification_backlash_reliability_pct,
    v.wall_seconds::DOUBLE AS verification_wall_seconds,
    v.results_run_id::VARCHAR AS verification_results_run_id,
    o.verify_verdict::VARCHAR AS recommendation_verdict,          -- the optimisation's own fresh verification
    o.repair_steps::BIGINT AS repair_steps,
    v.ke_failure_bound::DOUBLE AS verification_ke_failure_bound,   -- one-sided Clopper-Pearson upper bound
    v.backlash_failure_bound::DOUBLE AS verification_backlash_failure_bound,
    v.verdict::VARCHAR AS verification_verdict,                  -- PASS: each mode at most c failures of n
    v.n_verifications::BIGINT AS n_verifications,                -- every verification of the run
    v.n_passes::BIGINT AS n_verification_passes,
    v.pooled_samples::BIGINT AS pooled_samples,                  -- over all of the run's fresh streams (information)
    v.pooled_ke_failures::BIGINT AS pooled_ke_failures,
    v.pooled_backlash_failures::BIGINT AS pooled_backlash_failures
FROM optimize_results AS o
CROSS JOIN params AS p
LEFT JOIN verification AS v ON v.optimize_run_id = o.run_id
LEFT JOIN runs AS m ON m.run_id = o.run_id
WHERE p.run_id IS NULL OR o.run_id = p.run_id
ORDER BY m.created_at_utc, o.run_id, v.attempt, v.verified_at_utc, v.run_id
