-- name: optimize_history
-- grain: one row per evaluation of one optimize run, in the order DIRECT asked for them
-- description: the convergence of a tolerance optimisation (thesis §4.4-4.5): each evaluation's
--   objective f = sum(w * TZ), feasibility, failure counts (partial counts flagged), and the best
--   feasible objective so far. Plot best_feasible_objective_mm against evaluation_index.
-- parameters:
--   $run_id  VARCHAR = required  optimize run
SELECT
    e.evaluation_index::BIGINT AS evaluation_index,              -- 0-based call order
    e.objective_mm::DOUBLE AS objective_mm,                      -- f = sum(w * TZ), mm
    e.merit::DOUBLE AS merit,                                    -- value DIRECT minimised
    e.is_feasible::BOOLEAN AS is_feasible,                       -- N_f <= Pc * Ns for KE and backlash
    e.n_ke_failures::BIGINT AS n_ke_failures,                    -- among n_samples_evaluated
    e.n_backlash_failures::BIGINT AS n_backlash_failures,
    e.n_samples_evaluated::BIGINT AS n_samples_evaluated,
    e.is_count_partial::BOOLEAN AS is_count_partial,             -- pass stopped early: counts are lower bounds
    max(CASE WHEN e.is_feasible THEN e.objective_mm END)
        OVER (ORDER BY e.evaluation_index ROWS UNBOUNDED PRECEDING)::DOUBLE AS best_feasible_objective_mm,
    sum(e.seconds) OVER (ORDER BY e.evaluation_index ROWS UNBOUNDED PRECEDING)::DOUBLE AS cumulative_seconds,
    e.tz_A_Rrp_mm::DOUBLE AS tz_A_Rrp_mm,                        -- tolerance zones of the point, mm
    e.tz_A_Rp_mm::DOUBLE AS tz_A_Rp_mm,
    e.tz_Re_mm::DOUBLE AS tz_Re_mm,
    e.tz_D_A_mm::DOUBLE AS tz_D_A_mm,
    e.tz_Fp_mm::DOUBLE AS tz_Fp_mm,
    e.tz_A_A_mm::DOUBLE AS tz_A_A_mm,
    e.dRp_mm::DOUBLE AS dRp_mm,                                  -- modification of the point, mm
    e.dRrp_mm::DOUBLE AS dRrp_mm,
    e.is_hot_start::BOOLEAN AS is_hot_start                      -- taken from an interrupted run's journal
FROM optimize_evaluations AS e
WHERE e.run_id = $run_id
ORDER BY e.evaluation_index
