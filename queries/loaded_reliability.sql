-- name: loaded_reliability
-- grain: one row per results run with a loaded analysis (results.loaded_maxima_method not null)
-- description: reliability of the loaded modes of a Monte Carlo or inspected lot (`cyclo evaluate`
--   with [loaded], docs/loaded.md): per mode the failures, the failure rate and its two-sided
--   interval (here Wilson score bounds, as DuckDB has no beta quantile; `cyclo query` and every
--   cyclo page replace them by exact Clopper-Pearson bounds, pipelines/lake/query_extras.py).
--   Lost motion fails when max_lost_motion_arcmin > its limit, rigidity when
--   min_rigidity_Nm_per_arcmin < its limit, Hertz pressure when max_hertz_pressure_MPa > the
--   allowable; a reducer with an unsolved loaded angle (or no solved one) fails every mode. A mode
--   without a limit (neither the parameter nor the run's [loaded] key) has null counts and rates.
--   The extrema are those of the loaded grid (loaded_maxima_method).
-- parameters:
--   $run_id                      VARCHAR = NULL  results run to report (NULL: every run with a loaded analysis)
--   $lost_motion_arcmin          DOUBLE  = NULL  lost-motion limit, arcmin (NULL: the run's [loaded] lost_motion_arcmin)
--   $min_rigidity_Nm_per_arcmin  DOUBLE  = NULL  rigidity limit, N·m/arcmin (NULL: the run's [loaded] min_rigidity_Nm_per_arcmin)
--   $allowable_hertz_MPa         DOUBLE  = NULL  allowable Hertz pressure, MPa (NULL: the run's [loaded] allowable_hertz_MPa)
--   $z                           DOUBLE  = 1.959963984540054  normal quantile of the two-sided interval (95 %) (in [0.01, 10])
WITH limits AS (  -- each results run's limits: the parameter, else the one recorded with the run
    SELECT * FROM cyclo_loaded_limits($lost_motion_arcmin, $min_rigidity_Nm_per_arcmin, $allowable_hertz_MPa)
    WHERE CAST($run_id AS VARCHAR) IS NULL OR run_id = CAST($run_id AS VARCHAR)
),
judged AS (
    SELECT
        r.run_id,
        r.sample_run_id,
        r.loaded_maxima_method,
        r.max_lost_motion_arcmin AS lm,
        r.min_rigidity_Nm_per_arcmin AS k,
        r.max_hertz_pressure_MPa AS p0,
        r.max_contact_force_N AS f,
        r.is_preloaded,
        r.n_loaded_unsolved_angles > 0 OR r.max_lost_motion_arcmin IS NULL AS unsolved,
        l.lm_limit,
        l.k_limit,
        l.p0_limit
    FROM results AS r
    JOIN limits AS l USING (run_id)
    WHERE r.loaded_maxima_method IS NOT NULL
),
counts AS (
    SELECT
        run_id,
        min(sample_run_id) AS sample_run_id,
        min(loaded_maxima_method) AS loaded_maxima_method,
        count(*) AS n,
        count_if(unsolved) AS k_unsolved,
        count_if(is_preloaded) AS k_preloaded,
        max(lm_limit) AS lm_limit,
        max(k_limit) AS k_limit,
        max(p0_limit) AS p0_limit,
        CASE WHEN max(lm_limit) IS NOT NULL THEN count_if(unsolved OR lm > lm_limit) END AS k_lm,
        CASE WHEN max(k_limit) IS NOT NULL THEN count_if(unsolved OR k < k_limit) END AS k_k,
        CASE WHEN max(p0_limit) IS NOT NULL THEN count_if(unsolved OR p0 > p0_limit) END AS k_p0,
        avg(lm) AS lm_mean,
        max(lm) AS lm_max,
        min(k) AS k_min,
        avg(k) AS k_mean,
        max(p0) AS p0_max,
        max(f) AS f_max,
        CAST($z AS DOUBLE) AS z
    FROM judged
    GROUP BY run_id
),
rates AS (
    SELECT *, k_lm / n AS p_lm, k_k / n AS p_k, k_p0 / n AS p_p0 FROM counts
)
SELECT
    run_id::VARCHAR AS run_id,                                   -- results run
    sample_run_id::VARCHAR AS sample_run_id,                     -- run holding the samples
    loaded_maxima_method::VARCHAR AS loaded_maxima_method,       -- grid <step>°: how the extrema were obtained
    n::BIGINT AS n_samples,                                      -- reducers with a loaded summary
    k_unsolved::BIGINT AS n_unsolved,                            -- reducers with an unsolved loaded angle (fail every mode)
    k_preloaded::BIGINT AS n_preloaded,                          -- reducers with a pin loaded at T = 0
    lm_limit::DOUBLE AS lost_motion_limit_arcmin,
    k_lm::BIGINT AS n_lost_motion_failures,                      -- unsolved or max LM > limit
    p_lm::DOUBLE AS lost_motion_failure_rate,
    cyclo_wilson_lower(p_lm, n, z)::DOUBLE
        AS lost_motion_failure_rate_lower,                       -- Wilson score lower bound (cyclo: Clopper-Pearson)
    cyclo_wilson_upper(p_lm, n, z)::DOUBLE
        AS lost_motion_failure_rate_upper,                       -- Wilson score upper bound (cyclo: Clopper-Pearson)
    k_limit::DOUBLE AS rigidity_limit_Nm_per_arcmin,
    k_k::BIGINT AS n_rigidity_failures,                          -- unsolved or min K < limit
    p_k::DOUBLE AS rigidity_failure_rate,
    cyclo_wilson_lower(p_k, n, z)::DOUBLE
        AS rigidity_failure_rate_lower,
    cyclo_wilson_upper(p_k, n, z)::DOUBLE
        AS rigidity_failure_rate_upper,
    p0_limit::DOUBLE AS allowable_hertz_MPa,
    k_p0::BIGINT AS n_hertz_failures,                            -- unsolved or max p0 > allowable
    p_p0::DOUBLE AS hertz_failure_rate,
    cyclo_wilson_lower(p_p0, n, z)::DOUBLE
        AS hertz_failure_rate_lower,
    cyclo_wilson_upper(p_p0, n, z)::DOUBLE
        AS hertz_failure_rate_upper,
    lm_mean::DOUBLE AS mean_max_lost_motion_arcmin,
    lm_max::DOUBLE AS max_lost_motion_arcmin,                    -- the largest over the reducers
    k_mean::DOUBLE AS mean_min_rigidity_Nm_per_arcmin,
    k_min::DOUBLE AS min_rigidity_Nm_per_arcmin,                 -- the smallest over the reducers
    p0_max::DOUBLE AS max_hertz_pressure_MPa,
    f_max::DOUBLE AS max_contact_force_N
FROM rates
ORDER BY run_id
