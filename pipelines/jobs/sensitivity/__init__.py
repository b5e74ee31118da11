"""Sensitivity of max KE and max backlash to the manufacturing errors (thesis §3.3).

* :mod:`.spec` / :mod:`.thesis` — sweep definitions (TOML files, the built-in §3.3 sweeps);
* :mod:`.points` — a sweep's points as reducer geometry; :mod:`.run` — evaluate, commit a lake run;
* :mod:`.assembly` — sweeps of assemblies (docs/assemblies.md) and their one-disk twins;
* :mod:`.contribution` — each error's share of the variance of a Monte Carlo run
  (:mod:`.contribution_assembly`: the feature groups of an assembly run);
* :mod:`.plots` — figures and :func:`~.plots.sensitivity_report_section` for ``cyclo report``.

SQL: ``queries/sensitivity.sql`` (slopes, R²), ``queries/sensitivity_points.sql`` (value vs max
KE/BL, local slope), ``queries/sensitivity_one_disk.sql`` (an assembly's slopes beside disk 1
alone's), ``queries/contribution.sql`` (Pareto of the variance shares).
"""
