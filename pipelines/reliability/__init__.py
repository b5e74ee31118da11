"""Reliability statistics for tolerance designs: exact binomial bounds, sequential decisions,
subset simulation of rare failure rates, and rounding of zones to manufacturable values.

Modules: :mod:`.bounds` (Clopper–Pearson), :mod:`.sequential` (a feasibility decision that stops
early and always equals the full pass's), :mod:`.subset` (OpenTURNS subset simulation on the
engine), :mod:`.rounding` (manufacturable steps, ISO 286-1 IT grades).
"""
from .bounds import (
    RateClaim, clopper_pearson_interval, max_allowed_failures, rate_claim, samples_to_demonstrate, upper_bound,
)

__all__ = [
    "RateClaim", "clopper_pearson_interval", "max_allowed_failures", "rate_claim", "samples_to_demonstrate",
    "upper_bound",
]
