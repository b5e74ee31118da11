"""Reliability-based tolerance optimisation (thesis Ch. 4): Problem, Driver, Recorder.

- ``config``: the ``[optimize]``, ``[optimize_bounds]``, ``[optimize_weights]``, ``[verify]`` sections.
- ``problem``: one decided point per design vector: feasible iff each mode's one-sided 95 %
  Clopper–Pearson bound over N common-random-number reducers is ≤ Pc (sequential, screened).
- ``driver``: DIRECT backends and the merit rule (how infeasible points reach DIRECT).
- ``recorder``: journal while running (hot start after a crash), lake tables at the end.
- ``runner``: ``optimize()``, ``replay()``; ``fresh``: verification on a fresh stream;
  ``repair``: rounding, verification and back-off to the recommendation; ``verify``: ``cyclo
  verify``; ``rare``: subset simulation of a recommendation; ``assembly``: the design vector, common
  random numbers and rounding of an ``[assembly]`` config (N phased disks, output pins).

Measured on class 1 set 1 (Pc = 1e-4, N = 29 956, refined maxima, 500 evaluations, scipy-direct,
2 shared cores): DIRECT found no point feasible on the N reducers (the Pc-feasible set is a corner
near the lower bounds of the Table 4-I box); the repair from the least infeasible point reached,
in 5 back-off steps, f = 0.0700 mm, which passed 29 956 fresh reducers with no failure; 160 064
reducers evaluated in all (93.6× fewer than full passes), 164 s. The thesis's optimum (f 0.0988)
fails the same verification (backlash 2.1e-3). Earlier measurements of the grid constraint
N_f ≤ Pc·Ns with Ns = 1000 (f ≈ 0.113) are obsolete: that constraint showed only a rate below 3e-3.
"""
