-- samples_one_disk: the single-disk scalar columns of samples, for plain-DuckDB users (pipelines/lake/layout.py)
-- One row per reducer of every samples run, in the columns lakes held before the one layout: the
-- pin ring's lists, and disk 1's profile, crank and tooth angles as scalars (the reducer itself for
-- a single disk with the ideal output; disk 1 of an assembly, whose other disks and output stay in
-- the per-disk and output columns of samples). Registered beside samples by `cyclo lake views` and
-- on every connection of cyclo's queries.
CREATE OR REPLACE VIEW samples_one_disk AS
SELECT
    run_id,
    sample_index,
    serial,
    nc,
    pin_x_mm,
    pin_y_mm,
    pin_radius_mm,
    disk_profile_generating_radius_mm[1] AS profile_generating_radius_mm,
    disk_profile_generating_pin_radius_mm[1] AS profile_generating_pin_radius_mm,
    disk_profile_generating_eccentricity_mm[1] AS profile_generating_eccentricity_mm,
    disk_crank_eccentricity_mm[1] AS crank_eccentricity_mm,
    disk_tooth_angle_rad[1] AS tooth_angle_rad,
    disks,
    disks = 1 AND output_pin_x_mm IS NULL AS is_one_disk
FROM samples;
