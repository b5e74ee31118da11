-- name: optimize_verifications
-- grain: one row per fresh verification of an optimize run (its own repair attempts, then each
--   `cyclo verify`), in attempt order
-- description: every verification of a recommendation, none hidden: the plan (n, c) it was judged
--   by, the reducers judged (fewer than n when curtailed), failures per mode, the interval, the
--   verdict, and the count pooled over the run's fresh streams so far (information: the verdicts
--   come from each attempt's plan, not from the pool).
-- parameters:
--   $run_id  VARCHAR = NULL  optimize run (NULL: every optimize run)
WITH params AS (
    SELECT CAST($run_id AS VARCHAR) AS run_id
),
v AS (
    SELECT v.*, m.kind AS recorded_by, m.created_at_utc
    FROM optimize_verifications AS v
    JOIN runs AS m ON m.run_id = v.run_id
    CROSS JOIN params AS p
    WHERE p.run_id IS NULL OR v.optimize_run_id = p.run_id
)
SELECT
    v.optimize_run_id::VARCHAR AS optimize_run_id,               -- the optimisation whose design was verified
    v.run_id::VARCHAR AS run_id,                                 -- the run holding the row (optimize or verify)
    CASE WHEN v.recorded_by = 'optimize' THEN 'optimisation' ELSE 'verify run' END::VARCHAR AS recorded_by,  -- verify run: `cyclo verify` or the nightly's gate
    v.attempt::BIGINT AS attempt,                                -- fresh stream index (repair 0, 1, ...; cyclo verify 1000, ...)
    v.seed::BIGINT AS seed,                                      -- seed of the fresh draws
    v.objective_mm::DOUBLE AS objective_mm,                      -- f = sum(w * TZ) of the verified zones
    v.plan_samples::BIGINT AS plan_samples,                      -- n of the plan
    v.acceptance_number::BIGINT AS acceptance_number,            -- c: accept a mode with at most c failures
    v.aql::DOUBLE AS aql,
    v.ltpd::DOUBLE AS ltpd,
    v.producer_risk::DOUBLE AS producer_risk,
    v.consumer_risk::DOUBLE AS consumer_risk,                    -- per attempt (declared beta / max_attempts)
    v.samples::BIGINT AS samples,                                -- reducers judged (< plan_samples: curtailed)
    coalesce(v.is_curtailed, false)::BOOLEAN AS is_curtailed,
    v.n_ke_failures::BIGINT AS ke_failures,                      -- interference counted
    v.n_backlash_failures::BIGINT AS backlash_failures,
    v.ke_failure_lower::DOUBLE AS ke_failure_lower,              -- two-sided Clopper-Pearson interval
    v.ke_failure_bound::DOUBLE AS ke_failure_upper,
    v.backlash_failure_lower::DOUBLE AS backlash_failure_lower,
    v.backlash_failure_bound::DOUBLE AS backlash_failure_upper,
    v.verdict::VARCHAR AS verdict,                               -- PASS: each mode at most c failures of n
    v.wall_seconds::DOUBLE AS wall_seconds,
    (sum(v.samples) OVER w)::BIGINT AS pooled_samples,           -- over this and the earlier fresh streams
    (sum(v.n_ke_failures) OVER w)::BIGINT AS pooled_ke_failures,
    (sum(v.n_backlash_failures) OVER w)::BIGINT AS pooled_backlash_failures
FROM v
WINDOW w AS (PARTITION BY v.optimize_run_id ORDER BY v.attempt, v.created_at_utc, v.run_id
             ROWS BETWEEN UNBOUNDED PRECEDING AND CURRENT ROW)
ORDER BY v.optimize_run_id, v.attempt, v.created_at_utc, v.run_id
