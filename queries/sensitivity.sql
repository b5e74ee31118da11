-- name: sensitivity
-- grain: one row per (run_id, sweep_name, axis, target, side)
-- parameters:
--   $run_id  VARCHAR  sensitivity run (NULL: every run)
--   $sweep   VARCHAR  sweep name, e.g. pin_radius (NULL: every sweep)
-- description: linear-regression sensitivity of max KE and max backlash to each swept parameter
--   (thesis Eq. 3.3, the red regression lines of Fig. 3-22 ... 3-46). side = 'all' fits the whole
--   sweep; when the base value lies strictly inside the swept range, 'below_base' and 'above_base'
--   fit each side of it (V-shaped trends such as Fp, or backlash against D_A and A_A, have ~0
--   overall slope). Slopes are per µm for mm parameters, per degree for angles in degrees and per
--   mrad for angles in rad (the eccentric phase error). Interfering and binding (assemblies) points
--   are counted and left out of every statistic (their max KE is not a KE). For a two-axis
--   sweep (a full grid, so the axes are uncorrelated) the pooled slope on one axis equals its
--   coefficient in the additive linear model of both axes.
WITH points AS (
    SELECT
        s.run_id, s.sample_index, s.sweep_name, s.sweep_title, s.axis, s.axis_name, s.target, s.unit,
        s.value, s.base_value,
        min(s.sample_index) OVER (PARTITION BY s.run_id, s.sweep_name) AS sweep_order,
        CASE WHEN s.unit IN ('mm', 'rad') THEN s.value * 1000.0 ELSE s.value END AS x,  /* µm, mrad or deg */
        r.is_interfering OR coalesce(r.is_binding, FALSE) AS is_interfering,
        CASE WHEN r.is_interfering OR coalesce(r.is_binding, FALSE) THEN NULL ELSE r.max_ke_arcsec END AS ke,
        CASE WHEN r.is_interfering OR coalesce(r.is_binding, FALSE) THEN NULL ELSE r.max_backlash_arcsec END AS bl
    FROM sweep_points AS s
    JOIN results AS r ON r.run_id = s.run_id AND r.sample_index = s.sample_index
    WHERE ($run_id IS NULL OR s.run_id = $run_id)
      AND ($sweep IS NULL OR s.sweep_name = $sweep)
),
ranges AS (
    SELECT run_id, sweep_name, axis, target, min(value) AS lo, max(value) AS hi, any_value(base_value) AS base
    FROM points
    GROUP BY run_id, sweep_name, axis, target
),
sides AS (
    SELECT * FROM (VALUES ('all', 0), ('below_base', 1), ('above_base', 2)) AS t(side, side_order)
),
fits AS (
    SELECT p.*, d.side, d.side_order
    FROM points AS p
    JOIN ranges AS g USING (run_id, sweep_name, axis, target)
    JOIN sides AS d
      ON d.side = 'all'
      OR (g.base > g.lo AND g.base < g.hi
          AND ((d.side = 'below_base' AND p.value <= g.base) OR (d.side = 'above_base' AND p.value >= g.base)))
)
SELECT
    run_id::VARCHAR                                    AS run_id,
    sweep_name::VARCHAR                                AS sweep_name,
    any_value(sweep_title)::VARCHAR                    AS sweep_title,
    axis::INTEGER                                      AS axis,
    any_value(axis_name)::VARCHAR                      AS axis_name,
    target::VARCHAR                                    AS target,
    unit::VARCHAR                                      AS unit,            /* unit of the value_* columns */
    side::VARCHAR                                      AS side,
    count(*)::BIGINT                                   AS n_points,
    count(*) FILTER (WHERE is_interfering)::BIGINT     AS n_interfering,
    min(value)::DOUBLE                                 AS value_min,
    max(value)::DOUBLE                                 AS value_max,
    any_value(base_value)::DOUBLE                      AS base_value,
    avg(value) FILTER (WHERE ke IS NOT NULL)::DOUBLE   AS value_mean,      /* the fit passes through the means */
    min(ke)::DOUBLE                                    AS max_ke_min_arcsec,
    max(ke)::DOUBLE                                    AS max_ke_max_arcsec,
    avg(ke)::DOUBLE                                    AS max_ke_mean_arcsec,
    (CASE WHEN unit = 'mm' THEN regr_slope(ke, x) END)::DOUBLE  AS slope_ke_arcsec_per_um,
    (CASE WHEN unit = 'deg' THEN regr_slope(ke, x) END)::DOUBLE AS slope_ke_arcsec_per_deg,
    (CASE WHEN unit = 'rad' THEN regr_slope(ke, x) END)::DOUBLE AS slope_ke_arcsec_per_mrad,
    regr_r2(ke, x)::DOUBLE                             AS r2_ke,
    min(bl)::DOUBLE                                    AS max_backlash_min_arcsec,
    max(bl)::DOUBLE                                    AS max_backlash_max_arcsec,
    avg(bl)::DOUBLE                                    AS max_backlash_mean_arcsec,
    (CASE WHEN unit = 'mm' THEN regr_slope(bl, x) END)::DOUBLE  AS slope_backlash_arcsec_per_um,
    (CASE WHEN unit = 'deg' THEN regr_slope(bl, x) END)::DOUBLE AS slope_backlash_arcsec_per_deg,
    (CASE WHEN unit = 'rad' THEN regr_slope(bl, x) END)::DOUBLE AS slope_backlash_arcsec_per_mrad,
    regr_r2(bl, x)::DOUBLE                             AS r2_backlash
FROM fits
GROUP BY run_id, sweep_order, sweep_name, axis, target, unit, side, side_order
ORDER BY run_id, sweep_order, axis, min(sample_index), target, side_order
