-- name: sensitivity_points
-- grain: one row per (run_id, sample_index, target): a sweep point seen along one swept parameter
-- parameters:
--   $run_id  VARCHAR  sensitivity run (NULL: every run)
--   $sweep   VARCHAR  sweep name (NULL: every sweep)
-- description: max KE and max backlash against the value of each swept parameter (thesis
--   Fig. 3-22 ... 3-46), with the local sensitivity (thesis Eq. 3.3, Fig. 3-36/38/40/42/44/46): the
--   central finite difference along the parameter (one-sided at the ends), per µm for mm
--   parameters, per degree for angles in degrees, per mrad for angles in rad. On a two-axis sweep
--   the difference runs along one axis with the other axis's step (other_step_index) held.
--   Interfering and binding points have null KE/backlash.
WITH points AS (
    SELECT
        s.run_id, s.sample_index, s.sweep_name, s.axis, s.axis_name, s.step_index, s.parameter, s.target,
        s.unit, s.value, s.base_value,
        CASE WHEN s.unit IN ('mm', 'rad') THEN s.value * 1000.0 ELSE s.value END AS x,  /* µm, mrad or deg */
        r.is_interfering OR coalesce(r.is_binding, FALSE) AS is_interfering, r.n_interfering_angles,
        r.min_clearance_mm,
        CASE WHEN r.is_interfering OR coalesce(r.is_binding, FALSE) THEN NULL ELSE r.max_ke_arcsec END AS ke,
        CASE WHEN r.is_interfering OR coalesce(r.is_binding, FALSE) THEN NULL ELSE r.max_backlash_arcsec END AS bl
    FROM sweep_points AS s
    JOIN results AS r ON r.run_id = s.run_id AND r.sample_index = s.sample_index
    WHERE ($run_id IS NULL OR s.run_id = $run_id)
      AND ($sweep IS NULL OR s.sweep_name = $sweep)
),
other AS (
    SELECT run_id, sample_index, axis, min(step_index) AS step_index
    FROM sweep_points
    WHERE ($run_id IS NULL OR run_id = $run_id)
    GROUP BY run_id, sample_index, axis
),
located AS (
    SELECT p.*, o.step_index AS other_step_index
    FROM points AS p
    LEFT JOIN other AS o ON o.run_id = p.run_id AND o.sample_index = p.sample_index AND o.axis <> p.axis
),
differenced AS (
    SELECT *,
        coalesce(lead(ke) OVER w, ke) - coalesce(lag(ke) OVER w, ke) AS d_ke,
        coalesce(lead(bl) OVER w, bl) - coalesce(lag(bl) OVER w, bl) AS d_bl,
        nullif(coalesce(lead(x) OVER w, x) - coalesce(lag(x) OVER w, x), 0) AS dx
    FROM located
    WINDOW w AS (PARTITION BY run_id, sweep_name, target, other_step_index ORDER BY step_index)
)
SELECT
    run_id::VARCHAR                 AS run_id,
    sweep_name::VARCHAR             AS sweep_name,
    sample_index::BIGINT            AS sample_index,
    axis::INTEGER                   AS axis,
    axis_name::VARCHAR              AS axis_name,
    step_index::INTEGER             AS step_index,
    other_step_index::INTEGER       AS other_step_index,   /* step on the other axis; null for one axis */
    parameter::VARCHAR              AS parameter,
    target::VARCHAR                 AS target,
    unit::VARCHAR                   AS unit,
    value::DOUBLE                   AS value,              /* in unit */
    base_value::DOUBLE              AS base_value,         /* in unit */
    is_interfering::BOOLEAN         AS is_interfering,
    n_interfering_angles::INTEGER   AS n_interfering_angles,
    min_clearance_mm::DOUBLE        AS min_clearance_mm,
    ke::DOUBLE                      AS max_ke_arcsec,
    bl::DOUBLE                      AS max_backlash_arcsec,
    (CASE WHEN unit = 'mm' THEN d_ke / dx END)::DOUBLE     AS local_slope_ke_arcsec_per_um,
    (CASE WHEN unit = 'deg' THEN d_ke / dx END)::DOUBLE    AS local_slope_ke_arcsec_per_deg,
    (CASE WHEN unit = 'rad' THEN d_ke / dx END)::DOUBLE    AS local_slope_ke_arcsec_per_mrad,
    (CASE WHEN unit = 'mm' THEN d_bl / dx END)::DOUBLE     AS local_slope_backlash_arcsec_per_um,
    (CASE WHEN unit = 'deg' THEN d_bl / dx END)::DOUBLE    AS local_slope_backlash_arcsec_per_deg,
    (CASE WHEN unit = 'rad' THEN d_bl / dx END)::DOUBLE    AS local_slope_backlash_arcsec_per_mrad
FROM differenced
ORDER BY run_id, sample_index, axis, target
