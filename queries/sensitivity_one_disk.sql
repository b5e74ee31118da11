-- name: sensitivity_one_disk
-- grain: one row per (run_id, sweep_name, axis, target) of an assembly sweep that has a one-disk twin
-- parameters:
--   $run_id     VARCHAR           sensitivity run (NULL: every run)
--   $sweep      VARCHAR           assembly sweep name (NULL: every sweep)
--   $min_slope  DOUBLE  = 0.1     slopes below this (″/µm, ″/mrad, ″/°) count as no effect
-- description: where the second disk cancels an error and where it adds one (docs/assemblies.md).
--   Each swept error of an assembly (`compare_one_disk = true` in the sweep file) beside the same
--   error swept over the same values on disk 1 alone (same pin ring and output pins; the sweep's
--   one-disk twin, sweep_points.one_disk_of): the regression slopes of max KE and max backlash over
--   the whole sweep (as queries/sensitivity.sql, side 'all'; interfering and binding points left out)
--   and a verdict per response: 'cancels' (|assembly| < ½ |one disk|: the other disk masks it),
--   'adds' (|assembly| > 1.5 |one disk|, e.g. an effect where one disk has none), 'flips sign',
--   'same', or 'none' (both below $min_slope).
WITH points AS (
    SELECT
        s.run_id, s.sample_index, s.sweep_name, s.sweep_title, s.axis, s.target, s.parameter, s.unit,
        s.one_disk_of, coalesce(s.pins::VARCHAR, 'all') AS pins_key,
        CASE WHEN s.unit IN ('mm', 'rad') THEN s.value * 1000.0 ELSE s.value END AS x,
        CASE WHEN r.is_interfering OR coalesce(r.is_binding, FALSE) THEN NULL ELSE r.max_ke_arcsec END AS ke,
        CASE WHEN r.is_interfering OR coalesce(r.is_binding, FALSE) THEN NULL ELSE r.max_backlash_arcsec END AS bl
    FROM sweep_points AS s
    JOIN results AS r ON r.run_id = s.run_id AND r.sample_index = s.sample_index
    WHERE ($run_id IS NULL OR s.run_id = $run_id)
      AND ($sweep IS NULL OR s.sweep_name = $sweep OR s.one_disk_of = $sweep)
),
fits AS (
    SELECT run_id, sweep_name, any_value(sweep_title) AS sweep_title, axis, target, parameter, unit, pins_key,
           any_value(one_disk_of) AS one_disk_of, min(sample_index) AS first_index,
           count(*) AS n_points, count(ke) AS n_free,
           regr_slope(ke, x) AS ke, regr_slope(bl, x) AS bl
    FROM points
    GROUP BY run_id, sweep_name, axis, target, parameter, unit, pins_key
),
pairs AS (
    SELECT a.*, o.sweep_name AS one_disk_sweep, o.target AS one_disk_target, o.ke AS ke_one, o.bl AS bl_one,
           o.n_free AS n_free_one, CAST($min_slope AS DOUBLE) AS tol
    FROM fits AS a
    JOIN fits AS o
      ON o.run_id = a.run_id AND o.one_disk_of = a.sweep_name AND o.axis = a.axis
     AND o.parameter = a.parameter AND o.pins_key = a.pins_key
    WHERE a.one_disk_of IS NULL
)
SELECT
    run_id::VARCHAR                 AS run_id,
    sweep_name::VARCHAR             AS sweep_name,
    sweep_title::VARCHAR            AS sweep_title,
    axis::INTEGER                   AS axis,
    target::VARCHAR                 AS target,
    parameter::VARCHAR              AS parameter,
    unit::VARCHAR                   AS unit,                          /* of the swept value */
    (CASE unit WHEN 'mm' THEN '″/µm' WHEN 'rad' THEN '″/mrad' ELSE '″/°' END)::VARCHAR AS slope_unit,
    one_disk_sweep::VARCHAR         AS one_disk_sweep,
    one_disk_target::VARCHAR        AS one_disk_target,
    n_points::BIGINT                AS n_points,
    n_free::BIGINT                  AS n_free,                        /* neither interfering nor binding */
    n_free_one::BIGINT              AS n_free_one_disk,
    ke::DOUBLE                      AS slope_ke,
    ke_one::DOUBLE                  AS slope_ke_one_disk,
    (CASE
        WHEN ke IS NULL OR ke_one IS NULL THEN NULL
        WHEN abs(ke) < tol AND abs(ke_one) < tol THEN 'none'
        WHEN abs(ke) < 0.5 * abs(ke_one) THEN 'cancels'
        WHEN abs(ke) > 1.5 * abs(ke_one) THEN 'adds'
        WHEN sign(ke) <> sign(ke_one) AND abs(ke_one) >= tol THEN 'flips sign'
        ELSE 'same' END)::VARCHAR   AS verdict_ke,
    bl::DOUBLE                      AS slope_backlash,
    bl_one::DOUBLE                  AS slope_backlash_one_disk,
    (CASE
        WHEN bl IS NULL OR bl_one IS NULL THEN NULL
        WHEN abs(bl) < tol AND abs(bl_one) < tol THEN 'none'
        WHEN abs(bl) < 0.5 * abs(bl_one) THEN 'cancels'
        WHEN abs(bl) > 1.5 * abs(bl_one) THEN 'adds'
        WHEN sign(bl) <> sign(bl_one) AND abs(bl_one) >= tol THEN 'flips sign'
        ELSE 'same' END)::VARCHAR   AS verdict_backlash
FROM pairs
ORDER BY run_id, first_index, target
