-- name: loaded_failing
-- grain: one row per reducer of one results run that fails a loaded mode, worst first
-- description: the reducers of a results run with a loaded analysis (`cyclo evaluate` with [loaded],
--   docs/loaded.md) that fail a loaded mode: lost motion above its limit, rigidity below its limit,
--   Hertz pressure above the allowable, or an unsolved loaded angle (which fails every mode).
--   Limits as in queries/loaded_reliability.sql: the parameter, else the run's [loaded] key; a mode
--   without a limit judges nothing. Worst first: unsolved, then by the largest of LM / its limit,
--   limit / K and p0 / allowable. `cyclo query loaded_failing` adds each reducer's causes after the
--   SQL as `cyclo query failing` does (pipelines/views/query_causes.py): the part outside its zone
--   by the largest ratio and every such feature in words.
-- brief: serial, failure_modes, max_lost_motion_arcmin, min_rigidity_Nm_per_arcmin, max_hertz_pressure_MPa, cause_part, cause_feature
-- parameters:
--   $run_id                      VARCHAR = required  results run (from `cyclo evaluate` with [loaded])
--   $lost_motion_arcmin          DOUBLE  = NULL  lost-motion limit, arcmin (NULL: the run's [loaded] lost_motion_arcmin)
--   $min_rigidity_Nm_per_arcmin  DOUBLE  = NULL  rigidity limit, N·m/arcmin (NULL: the run's [loaded] min_rigidity_Nm_per_arcmin)
--   $allowable_hertz_MPa         DOUBLE  = NULL  allowable Hertz pressure, MPa (NULL: the run's [loaded] allowable_hertz_MPa)
WITH limits AS (
    SELECT * FROM cyclo_loaded_limits($lost_motion_arcmin, $min_rigidity_Nm_per_arcmin, $allowable_hertz_MPa)
    WHERE run_id = CAST($run_id AS VARCHAR)
),
judged AS (
    SELECT
        r.*,
        l.lm_limit,
        l.k_limit,
        l.p0_limit,
        r.n_loaded_unsolved_angles > 0 OR r.max_lost_motion_arcmin IS NULL AS unsolved,
        r.max_lost_motion_arcmin > l.lm_limit AS lm_fails,
        r.min_rigidity_Nm_per_arcmin < l.k_limit AS k_fails,
        r.max_hertz_pressure_MPa > l.p0_limit AS p0_fails,
        greatest(r.max_lost_motion_arcmin / l.lm_limit, l.k_limit / r.min_rigidity_Nm_per_arcmin,
                 r.max_hertz_pressure_MPa / l.p0_limit) AS worst_ratio
    FROM results AS r
    JOIN limits AS l USING (run_id)
    WHERE r.loaded_maxima_method IS NOT NULL
)
SELECT
    sample_index::BIGINT AS sample_index,                        -- reducer index in the samples run
    serial::VARCHAR AS serial,                                   -- reducer serial (null for Monte Carlo)
    'FAIL'::VARCHAR AS verdict,
    concat_ws(', ', CASE WHEN unsolved THEN 'unsolved' END,
              CASE WHEN lm_fails THEN 'lost motion' END,
              CASE WHEN k_fails THEN 'rigidity' END,
              CASE WHEN p0_fails THEN 'Hertz pressure' END)::VARCHAR AS failure_modes,
    max_lost_motion_arcmin::DOUBLE AS max_lost_motion_arcmin,    -- over the loaded grid
    lm_limit::DOUBLE AS lost_motion_limit_arcmin,
    min_rigidity_Nm_per_arcmin::DOUBLE AS min_rigidity_Nm_per_arcmin,
    k_limit::DOUBLE AS rigidity_limit_Nm_per_arcmin,
    max_hertz_pressure_MPa::DOUBLE AS max_hertz_pressure_MPa,
    p0_limit::DOUBLE AS allowable_hertz_MPa,
    max_contact_force_N::DOUBLE AS max_contact_force_N,
    min_loaded_pins::INTEGER AS min_loaded_pins,                 -- fewest pins with F > 0 at ±T_r
    is_preloaded::BOOLEAN AS is_preloaded,
    preload_N::DOUBLE AS preload_N,                              -- largest pin force at T = 0
    n_loaded_unsolved_angles::INTEGER AS n_loaded_unsolved_angles,
    loaded_maxima_method::VARCHAR AS loaded_maxima_method,       -- grid <step>°
    sample_run_id::VARCHAR AS sample_run_id
FROM judged
WHERE unsolved OR COALESCE(lm_fails, FALSE) OR COALESCE(k_fails, FALSE) OR COALESCE(p0_fails, FALSE)
ORDER BY unsolved DESC, worst_ratio DESC NULLS FIRST, sample_index
