"""Reliability-based tolerance optimisation (thesis Ch. 4): Problem, Driver, Recorder.

- ``config``: the ``[optimize]``, ``[optimize_bounds]``, ``[optimize_weights]``, ``[verify]`` sections.
- ``problem``: one decided point per design vector: feasible iff each mode's one-sided 95 %
  Clopper–Pearson bound over N common-random-number reducers is ≤ Pc (sequential, screened).
- ``margin``: the margin-guided search (``[optimize] driver = "margin"``, the bundled class 1/2
  examples): a stream of at least the verification plan's n reducers, per-reducer linear margin
  models in the zones, a search on the zone grid judged by exact decisions, then verification
  attempts on fresh streams under the plan (β split over the attempts) with back-off along the
  failing reducers' margin gradient; the same procedure runs the closed-form
  ``LinearGaussianLimitState`` (tests/test_optimize_margin.py: its risks by simulation).
- ``driver``: DIRECT backends and the merit rule (how infeasible points reach DIRECT).
- ``recorder``: journal while running (hot start after a crash), lake tables at the end.
- ``runner``: ``optimize()``, ``replay()``; ``fresh``: verification on a fresh stream;
  ``repair``: rounding, verification and back-off to the recommendation; ``verify``: ``cyclo
  verify``; ``rare``: subset simulation of a recommendation; ``assembly``: the design vector, common
  random numbers and rounding of an ``[assembly]`` config (N phased disks, output pins).

DIRECT, measured on class 1 set 1 (Pc = 1e-4, N = 29 956, refined maxima, 500 evaluations, scipy-direct,
2 shared cores): DIRECT found no point feasible on the N reducers (the Pc-feasible set is a corner
near the lower bounds of the Table 4-I box); the repair from the least infeasible point reached,
in 5 back-off steps, f = 0.0700 mm, which passed 29 956 fresh reducers with no failure; 160 064
reducers evaluated in all (93.6× fewer than full passes), 164 s. The thesis's optimum (f 0.0988)
fails the same verification (backlash 2.1e-3). Earlier measurements of the grid constraint
N_f ≤ Pc·Ns with Ns = 1000 (f ≈ 0.113) are obsolete: that constraint showed only a rate below 3e-3.
"""
