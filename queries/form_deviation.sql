-- name: form_deviation
-- grain: one row per reducer of the results run that was evaluated on its disk's measured trace
-- description: each measured reducer's residual form deviation — what the registration of its disk's
--   trace on the nominal profile leaves unexplained (engine/registration.py: centre, rotation, D_A
--   and per-tooth pitch fitted), the largest over the teeth of the peak-to-valley and of the RMS —
--   next to its evaluation on the trace: max KE, max backlash, failure flags and the margins to the
--   limits (limit − value; negative: failed by that much). Also the registered D_A, Fp (range of
--   the per-tooth pitch deviations) and bore offset of the trace, which the parametric model does
--   carry (D_A, Fp) or not (offset). Worst form first.
-- parameters:
--   $run_id  VARCHAR = required  results (evaluate) run
-- brief: serial, disk_serial, max_form_pv_um, max_form_rms_um, worst_tooth, max_ke_arcsec, max_backlash_arcsec, is_failure
WITH params AS (
    SELECT CAST($run_id AS VARCHAR) AS run_id
),
measured AS (
    SELECT r.*
    FROM results AS r
    JOIN params AS p ON r.run_id = p.run_id
    JOIN result_profiles AS rp ON rp.run_id = r.run_id AND rp.sample_index = r.sample_index
    WHERE rp.profile_model = 'measured'
),
disks AS (
    SELECT run_id AS sample_run_id, sample_index, part_serial AS disk_serial
    FROM assemblies
    WHERE part_kind = 'disk'
),
teeth AS (
    SELECT
        f.run_id, f.disk_serial,
        max(f.form_pv_mm) * 1e3                                   AS max_form_pv_um,
        max(f.form_rms_mm) * 1e3                                  AS max_form_rms_um,
        arg_max(f.tooth, f.form_pv_mm)                            AS worst_tooth,
        any_value(f.registered_D_A_mm) * 1e3                      AS registered_D_A_um,
        (max(f.pitch_deviation_mm) - min(f.pitch_deviation_mm)) * 1e3 AS registered_Fp_um,
        any_value(sqrt(f.centre_x_mm * f.centre_x_mm + f.centre_y_mm * f.centre_y_mm)) * 1e3 AS centre_offset_um
    FROM disk_form_deviations AS f
    JOIN params AS p ON f.run_id = p.run_id
    GROUP BY f.run_id, f.disk_serial
)
SELECT
    m.serial::VARCHAR                                           AS serial,
    m.sample_index::BIGINT                                      AS sample_index,
    d.disk_serial::VARCHAR                                      AS disk_serial,
    t.max_form_pv_um::DOUBLE                                    AS max_form_pv_um,
    t.max_form_rms_um::DOUBLE                                   AS max_form_rms_um,
    t.worst_tooth::INTEGER                                      AS worst_tooth,
    t.registered_D_A_um::DOUBLE                                 AS registered_D_A_um,
    t.registered_Fp_um::DOUBLE                                  AS registered_Fp_um,
    t.centre_offset_um::DOUBLE                                  AS centre_offset_um,
    m.max_ke_arcsec::DOUBLE                                     AS max_ke_arcsec,
    m.max_backlash_arcsec::DOUBLE                               AS max_backlash_arcsec,
    m.ke_limit_arcsec::DOUBLE                                   AS ke_limit_arcsec,
    m.backlash_limit_arcsec::DOUBLE                             AS backlash_limit_arcsec,
    (m.ke_limit_arcsec - m.max_ke_arcsec)::DOUBLE               AS ke_margin_arcsec,
    (m.backlash_limit_arcsec - m.max_backlash_arcsec)::DOUBLE   AS backlash_margin_arcsec,
    m.is_interfering                                            AS is_interfering,
    m.is_ke_failure                                             AS is_ke_failure,
    m.is_backlash_failure                                       AS is_backlash_failure,
    (m.is_ke_failure OR m.is_backlash_failure)                  AS is_failure,
    m.maxima_method::VARCHAR                                    AS maxima_method
FROM measured AS m
JOIN disks AS d ON d.sample_run_id = m.sample_run_id AND d.sample_index = m.sample_index
JOIN teeth AS t ON t.run_id = m.run_id AND t.disk_serial = d.disk_serial
ORDER BY t.max_form_pv_um DESC, m.serial
