-- name: contribution
-- grain: one row per (run_id, response, error), Pareto-sorted within (run_id, response)
-- parameters:
--   $source_run_id  VARCHAR  Monte Carlo (sample) or ingest run analysed (NULL: every run)
--   $run_id         VARCHAR  contribution run (NULL: every contribution run)
-- description: each error's share of the variance of max KE and of max backlash (first-order
--   group Sobol index estimated by cross-fitted additive least squares on the run's own samples,
--   pipelines/jobs/sensitivity/contribution.py), sorted largest first with the interactions row last,
--   and the cumulative share of the errors ahead of it (the Pareto line). Rows come from the
--   contributions table written by `cyclo sensitivity --contribution RUN`.
SELECT
    run_id::VARCHAR                                   AS run_id,
    source_run_id::VARCHAR                            AS source_run_id,
    results_run_id::VARCHAR                           AS results_run_id,
    response::VARCHAR                                 AS response,
    (row_number() OVER pareto)::INTEGER               AS pareto_rank,
    error::VARCHAR                                    AS error,
    description::VARCHAR                              AS description,
    share_of_variance::DOUBLE                         AS share_of_variance,         /* fraction of Var(response) */
    (100.0 * share_of_variance)::DOUBLE               AS share_pct,
    (100.0 * sum(share_of_variance) OVER (pareto ROWS BETWEEN UNBOUNDED PRECEDING AND CURRENT ROW))::DOUBLE
                                                      AS cumulative_share_pct,
    (share_of_variance * response_std_arcsec * response_std_arcsec)::DOUBLE AS explained_variance_arcsec2,
    response_std_arcsec::DOUBLE                       AS response_std_arcsec,
    n_samples::BIGINT                                 AS n_samples,
    n_interfering_excluded::BIGINT                    AS n_interfering_excluded,
    method::VARCHAR                                   AS method
FROM contributions
WHERE ($source_run_id IS NULL OR source_run_id = $source_run_id)
  AND ($run_id IS NULL OR run_id = $run_id)
WINDOW pareto AS (PARTITION BY run_id, response ORDER BY (error = 'interactions'), share_of_variance DESC, error)
ORDER BY run_id, response DESC, pareto_rank
