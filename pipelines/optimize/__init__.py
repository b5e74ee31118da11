"""Reliability-based tolerance optimisation (thesis Ch. 4): Problem, Driver, Recorder.

- ``config``: the ``[optimize]``, ``[optimize_bounds]``, ``[optimize_weights]``, ``[verify]`` sections.
- ``problem``: one Monte Carlo pass per design vector, common random numbers (Eq. 4.1–4.6).
- ``driver``: DIRECT backends and the merit rule (how P_fail > Pc reaches DIRECT).
- ``recorder``: journal while running (hot start after a crash), lake tables at the end.
- ``runner``: ``optimize()``, ``replay()``; ``verify``: fresh-draw verification (§4.5.2).

Measured on class 1 set 1 (Ns 1000, 10° steps, 500 evaluations; f = Σ w·TZ of the best feasible
point, feasible points in brackets; thesis 0.0988; 2 cores):

=============================  ==================  ================  =========
merit rule                     backend             best f (feasible)  wall
=============================  ==================  ================  =========
hidden (no value if P > Pc)    scipy-direct,       none found (0)     2 s
                               scipy-direct-l,
                               nlopt-orig-direct
L1 penalty, full counts        scipy-direct        0.1134 (78)       51 s
L1 penalty, full counts        nlopt-orig-direct   0.1135 (80)       57 s
L1 penalty, full counts        scipy-direct-l      0.1116 (202)      70 s
L1 penalty, estimate K = 20    scipy-direct        0.0966 (68)       (-28 % reducers)
=============================  ==================  ================  =========

The feasible set is a small corner of the Table 4-I box (the box centre fails 19 % of samples),
so a rule that gives DIRECT no gradient of infeasibility never reaches it: the graded exact L1
penalty (failures beyond Pc·Ns, 1 mm each) with full counts is the default. Jones's original
DIRECT converges best here; scipy's and NLopt's implementations are equal, so scipy's (no extra
dependency) is the default backend. The K = 20 estimate gave the same optimum as full counts on
three smaller problems (Ns 300) but a worse one here, for 20–30 % fewer reducer evaluations.
"""
