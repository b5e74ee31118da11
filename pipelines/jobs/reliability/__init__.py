"""Reliability statistics for tolerance designs.

- :mod:`.bounds`: Clopper–Pearson bounds, the failures a sample size allows, :class:`RateClaim`;
- :mod:`.sequential`: a two-mode feasibility decision that stops once decided (same decision as
  the full pass); :mod:`.adapters`: its ``evaluate_indices`` on the engine;
- :mod:`.subset`: subset simulation (OpenTURNS) of one design's rare failure rate;
- :mod:`.rounding`: zones rounded down to a manufacturable step, ISO 286-1 IT grades.
"""
from ...model.bounds import (
    RateClaim, clopper_pearson_interval, max_allowed_failures, rate_claim, samples_to_demonstrate, upper_bound,
)
from .rounding import it_grade_of, it_tolerance_mm, round_down_mm, round_tolerances_down
from .sequential import FEASIBLE, INFEASIBLE, UNDECIDED, SequentialRecord, full_pass_decision, run_sequential

__all__ = [
    "FEASIBLE", "INFEASIBLE", "UNDECIDED", "RateClaim", "SequentialRecord", "clopper_pearson_interval",
    "full_pass_decision", "it_grade_of", "it_tolerance_mm", "max_allowed_failures", "rate_claim",
    "round_down_mm", "round_tolerances_down", "run_sequential", "samples_to_demonstrate", "upper_bound",
]
