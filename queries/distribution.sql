-- name: distribution
-- grain: one row per (results run, metric, bin); empty bins included
-- description: histograms of max KE and max backlash (thesis Fig. 4-3 / 4-4): equal-width bins
--   from the smallest to the largest value of each run and metric; samples where every angle
--   interferes (null maxima) are left out and counted in n_null.
-- parameters:
--   $run_id  VARCHAR = NULL  results run (NULL: one histogram per run)
--   $bins    INTEGER = 30    number of bins per histogram (in [1, 10000])
WITH params AS (
    SELECT CAST($run_id AS VARCHAR) AS run_id, CAST($bins AS INTEGER) AS bins
),
long_values AS (
    SELECT r.run_id, 'max_ke_arcsec' AS metric, r.max_ke_arcsec AS value_arcsec, r.ke_limit_arcsec AS limit_arcsec
    FROM results AS r CROSS JOIN params AS p
    WHERE p.run_id IS NULL OR r.run_id = p.run_id
    UNION ALL
    SELECT r.run_id, 'max_backlash_arcsec', r.max_backlash_arcsec, r.backlash_limit_arcsec
    FROM results AS r CROSS JOIN params AS p
    WHERE p.run_id IS NULL OR r.run_id = p.run_id
),
ranges AS (
    SELECT
        run_id,
        metric,
        min(value_arcsec) AS lo,
        max(value_arcsec) AS hi,
        max(limit_arcsec) AS limit_arcsec,
        count(value_arcsec) AS n_values,
        count_if(value_arcsec IS NULL) AS n_null
    FROM long_values
    GROUP BY run_id, metric
),
grid AS (
    SELECT
        g.*,
        b.bin_index,
        CASE WHEN g.hi > g.lo THEN (g.hi - g.lo) / p.bins ELSE 1.0 END AS width
    FROM ranges AS g
    CROSS JOIN params AS p
    CROSS JOIN range(p.bins) AS b(bin_index)
    WHERE g.n_values > 0
),
binned AS (
    SELECT
        v.run_id,
        v.metric,
        least(p.bins - 1, CAST(floor((v.value_arcsec - g.lo) /
            CASE WHEN g.hi > g.lo THEN (g.hi - g.lo) / p.bins ELSE 1.0 END) AS BIGINT)) AS bin_index,
        count(*) AS n
    FROM long_values AS v
    JOIN ranges AS g USING (run_id, metric)
    CROSS JOIN params AS p
    WHERE v.value_arcsec IS NOT NULL
    GROUP BY ALL
)
SELECT
    g.run_id::VARCHAR AS run_id,                                 -- results run
    g.metric::VARCHAR AS metric,                                 -- max_ke_arcsec | max_backlash_arcsec
    g.bin_index::INTEGER AS bin_index,                           -- 0-based bin
    (g.lo + g.bin_index * g.width)::DOUBLE AS bin_low_arcsec,    -- bin lower edge (included)
    (g.lo + (g.bin_index + 1) * g.width)::DOUBLE AS bin_high_arcsec, -- upper edge (last bin included)
    COALESCE(b.n, 0)::BIGINT AS n_samples,                       -- samples in the bin
    (COALESCE(b.n, 0) / g.n_values)::DOUBLE AS fraction,         -- of the non-null samples of the run
    g.n_null::BIGINT AS n_null,                                  -- samples left out (every angle interferes)
    g.limit_arcsec::DOUBLE AS limit_arcsec                       -- the metric's limit, if recorded
FROM grid AS g
LEFT JOIN binned AS b USING (run_id, metric, bin_index)
ORDER BY g.run_id, g.metric, g.bin_index
