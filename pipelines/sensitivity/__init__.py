"""Sensitivity of max KE and max backlash to the manufacturing errors (thesis §3.3).

* :mod:`.spec` / :mod:`.thesis` — sweep definitions (TOML files, the built-in §3.3 sweeps);
* :mod:`.points` — a sweep's points as reducer geometry; :mod:`.run` — evaluate, commit a lake run;
* :mod:`.contribution` — each error's share of the variance of a Monte Carlo run;
* :mod:`.plots` — figures and :func:`~.plots.sensitivity_report_section` for ``cyclo report``.

SQL: ``queries/sensitivity.sql`` (slopes, R²), ``queries/sensitivity_points.sql`` (value vs max
KE/BL, local slope), ``queries/contribution.sql`` (Pareto of the variance shares).
"""
