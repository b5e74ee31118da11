-- name: reliability
-- grain: one row per results run (results.run_id)
-- description: reliability of a Monte Carlo or inspected lot against the KE and backlash limits
--   (thesis §4.4, Eq. 4.1-4.2; DESIGN.md §5): failure counts, failure rates with two-sided
--   intervals (here Wilson score bounds, as DuckDB has no beta quantile; `cyclo query` and every
--   cyclo page replace them by exact Clopper-Pearson bounds, pipelines/lake/query_extras.py), ppm, and one-sided capability of max KE and max backlash against their limits.
--   A sample fails on KE if it interferes, its disks bind (assemblies, docs/assemblies.md) or
--   max KE > limit (likewise backlash). Max KE and max
--   backlash have an upper limit only, so there is no Cp: Ppk = PPU = (limit - mean) / (3 sd) with
--   the overall sd; Cpk = (limit - mean) / (3 sd_within) with the pooled sd within rational
--   subgroups (the ISO week of measurement of measured reducers), only where at least two
--   subgroups have two reducers (else null). Both use the non-interfering samples; below 1.33 the
--   is_*_capable flag is false.
-- parameters:
--   $run_id                 VARCHAR = NULL  results run to report (NULL: every run)
--   $ke_limit_arcsec        DOUBLE  = NULL  KE limit, arcsec (NULL: the limit recorded with the results)
--   $backlash_limit_arcsec  DOUBLE  = NULL  backlash limit, arcsec (NULL: the recorded limit)
--   $z                      DOUBLE  = 1.959963984540054  normal quantile of the two-sided interval (95 %) (in [0.01, 10])
WITH judged AS (  -- the parameters are constants of the scan (no join with a parameter row)
    SELECT
        r.run_id,
        r.sample_run_id,
        r.sample_index,
        r.solver,
        r.step_deg,
        r.is_interfering,
        r.is_binding,
        r.max_ke_arcsec,
        r.max_backlash_arcsec,
        COALESCE(CAST($ke_limit_arcsec AS DOUBLE), r.ke_limit_arcsec) AS ke_limit_arcsec,
        COALESCE(CAST($backlash_limit_arcsec AS DOUBLE), r.backlash_limit_arcsec) AS backlash_limit_arcsec
    FROM results AS r
    WHERE CAST($run_id AS VARCHAR) IS NULL OR r.run_id = CAST($run_id AS VARCHAR)
),
measured AS (  -- week of measurement of each measured reducer (its parts' latest measurement)
    SELECT a.run_id AS sample_run_id, a.sample_index, date_trunc('week', max(i.measured_at_utc)) AS week
    FROM assemblies AS a
    JOIN inspections AS i ON i.run_id = a.run_id AND i.part_kind = a.part_kind AND i.part_serial = a.part_serial
    GROUP BY a.run_id, a.sample_index
),
flagged AS (
    SELECT
        j.*,
        m.week,
        cyclo_is_failure(is_interfering, max_ke_arcsec, ke_limit_arcsec,
                         is_binding := is_binding) AS is_ke_failure,  -- pipelines/model/failure.py
        cyclo_is_failure(is_interfering, max_backlash_arcsec, backlash_limit_arcsec,
                         is_binding := is_binding) AS is_backlash_failure,
        CASE WHEN NOT is_interfering THEN max_ke_arcsec END AS ke_ok,  -- the maxima of non-interfering reducers
        CASE WHEN NOT is_interfering THEN max_backlash_arcsec END AS bl_ok
    FROM judged AS j
    LEFT JOIN measured AS m USING (sample_run_id, sample_index)
),
groups AS (  -- ONE scan of the results: per results run and week of measurement (NULL: none)
    SELECT
        run_id,
        week,
        min(sample_run_id) AS sample_run_id,
        min(solver) AS solver,
        min(step_deg) AS step_deg,
        count(*) AS n,
        count_if(is_ke_failure) AS k_ke,
        count_if(is_backlash_failure) AS k_bl,
        count_if(is_ke_failure OR is_backlash_failure) AS k_any,
        count_if(is_interfering) AS k_int,
        count_if(COALESCE(is_binding, FALSE)) AS k_bind,
        count(ke_limit_arcsec) AS n_ke_limit,  -- the failure rule is null exactly where the limit is
        count(backlash_limit_arcsec) AS n_bl_limit,
        max(ke_limit_arcsec) AS ke_limit,
        max(backlash_limit_arcsec) AS bl_limit,
        -- the non-interfering maxima: count, sum and variance (combined per run below)
        count(ke_ok) AS ke_n,
        sum(ke_ok) AS ke_sum,
        var_samp(ke_ok) AS ke_var,
        count(bl_ok) AS bl_n,
        sum(bl_ok) AS bl_sum,
        var_samp(bl_ok) AS bl_var,
        count_if(NOT is_interfering) AS n_g  -- subgroup size (weeks only)
    FROM flagged
    GROUP BY run_id, week
),
pooled AS (  -- per results run: the weeks' counts summed, mean and overall sd by the exact
             -- pooling of group means and variances (M2 = sum (n_g - 1) var_g + n_g (mean_g - mean)^2)
    SELECT
        g.*,
        sum(ke_sum) OVER w / nullif(sum(ke_n) OVER w, 0) AS ke_mean,
        sum(bl_sum) OVER w / nullif(sum(bl_n) OVER w, 0) AS bl_mean
    FROM groups AS g
    WINDOW w AS (PARTITION BY run_id)
),
counts AS (
    SELECT
        run_id,
        min(sample_run_id) AS sample_run_id,
        min(solver) AS solver,
        min(step_deg) AS step_deg,
        sum(n)::BIGINT AS n,
        sum(k_ke)::BIGINT AS k_ke,
        sum(k_bl)::BIGINT AS k_bl,
        sum(k_any)::BIGINT AS k_any,
        sum(k_int)::BIGINT AS k_int,
        sum(k_bind)::BIGINT AS k_bind,
        sum(n_ke_limit) = sum(n) AS has_ke_limit,
        sum(n_bl_limit) = sum(n) AS has_bl_limit,
        max(ke_limit) AS ke_limit,
        max(bl_limit) AS bl_limit,
        min(ke_mean) AS ke_mean,
        sqrt(sum(coalesce((ke_n - 1) * ke_var, 0) + ke_n * (ke_sum / nullif(ke_n, 0) - ke_mean) ^ 2) FILTER (WHERE ke_n > 0)
             / nullif(sum(ke_n) - 1, 0)) AS ke_sd,
        min(bl_mean) AS bl_mean,
        sqrt(sum(coalesce((bl_n - 1) * bl_var, 0) + bl_n * (bl_sum / nullif(bl_n, 0) - bl_mean) ^ 2) FILTER (WHERE bl_n > 0)
             / nullif(sum(bl_n) - 1, 0)) AS bl_sd,
        CAST($z AS DOUBLE) AS z,
        -- within rational subgroups (weeks of measurement with two or more non-interfering reducers)
        count_if(week IS NOT NULL AND n_g >= 2) AS n_subgroups,
        sqrt(sum((n_g - 1) * ke_var) FILTER (WHERE week IS NOT NULL AND n_g >= 2)
             / sum(n_g - 1) FILTER (WHERE week IS NOT NULL AND n_g >= 2)) AS ke_sd_within,
        sqrt(sum((n_g - 1) * bl_var) FILTER (WHERE week IS NOT NULL AND n_g >= 2)
             / sum(n_g - 1) FILTER (WHERE week IS NOT NULL AND n_g >= 2)) AS bl_sd_within
    FROM pooled
    GROUP BY run_id
),
rates AS (
    SELECT
        *,
        (ke_limit - ke_mean) / (3 * nullif(ke_sd, 0)) AS ppk_ke_value,
        (bl_limit - bl_mean) / (3 * nullif(bl_sd, 0)) AS ppk_bl_value,
        CASE WHEN n_subgroups >= 2 THEN (ke_limit - ke_mean) / (3 * nullif(ke_sd_within, 0)) END AS cpk_ke_value,
        CASE WHEN n_subgroups >= 2 THEN (bl_limit - bl_mean) / (3 * nullif(bl_sd_within, 0)) END AS cpk_bl_value,
        CASE WHEN has_ke_limit THEN k_ke / n END AS p_ke,
        CASE WHEN has_bl_limit THEN k_bl / n END AS p_bl
    FROM counts
)
SELECT
    run_id::VARCHAR AS run_id,                                   -- results run
    sample_run_id::VARCHAR AS sample_run_id,                     -- run holding the samples
    solver::VARCHAR AS solver,                                   -- exact | tpdpm
    step_deg::DOUBLE AS step_deg,                                -- input step of the evaluation, deg
    n::BIGINT AS n_samples,                                      -- evaluated reducers
    CASE WHEN has_ke_limit THEN k_ke END::BIGINT AS n_ke_failures,             -- interfering or max KE > limit
    CASE WHEN has_bl_limit THEN k_bl END::BIGINT AS n_backlash_failures,       -- interfering or max BL > limit
    CASE WHEN has_ke_limit AND has_bl_limit THEN k_any END::BIGINT AS n_failures, -- fails on KE or backlash
    k_int::BIGINT AS n_interfering,                              -- reducers with an interfering angle
    k_bind::BIGINT AS n_binding,                                 -- assemblies whose disks bind (0: single disks)
    ke_limit::DOUBLE AS ke_limit_arcsec,
    bl_limit::DOUBLE AS backlash_limit_arcsec,
    p_ke::DOUBLE AS ke_failure_rate,                             -- fraction of samples, 0..1
    cyclo_wilson_lower(p_ke, n, z)::DOUBLE
        AS ke_failure_rate_lower,                                -- Wilson score lower bound (cyclo: Clopper-Pearson)
    cyclo_wilson_upper(p_ke, n, z)::DOUBLE
        AS ke_failure_rate_upper,                                -- Wilson score upper bound (cyclo: Clopper-Pearson)
    (p_ke * 1e6)::DOUBLE AS ke_failure_ppm,                      -- parts per million
    p_bl::DOUBLE AS backlash_failure_rate,
    cyclo_wilson_lower(p_bl, n, z)::DOUBLE
        AS backlash_failure_rate_lower,
    cyclo_wilson_upper(p_bl, n, z)::DOUBLE
        AS backlash_failure_rate_upper,
    (p_bl * 1e6)::DOUBLE AS backlash_failure_ppm,
    (k_int / n)::DOUBLE AS interference_rate,
    ke_mean::DOUBLE AS mean_max_ke_arcsec,                       -- over non-interfering samples
    ke_sd::DOUBLE AS std_max_ke_arcsec,
    ppk_ke_value::DOUBLE AS ppk_ke,                              -- PPU: (limit - mean) / (3 overall sd)
    cpk_ke_value::DOUBLE AS cpk_ke,                              -- (limit - mean) / (3 sd within weeks); null: no subgroups
    (coalesce(cpk_ke_value, ppk_ke_value) >= 1.33)::BOOLEAN AS is_ke_capable,  -- Cpk (else Ppk) >= 1.33
    bl_mean::DOUBLE AS mean_max_backlash_arcsec,
    bl_sd::DOUBLE AS std_max_backlash_arcsec,
    ppk_bl_value::DOUBLE AS ppk_backlash,
    cpk_bl_value::DOUBLE AS cpk_backlash,
    (coalesce(cpk_bl_value, ppk_bl_value) >= 1.33)::BOOLEAN AS is_backlash_capable
FROM rates
ORDER BY run_id
