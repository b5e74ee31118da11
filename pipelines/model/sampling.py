"""Monte Carlo part dimensions with common random numbers (thesis §4.2–4.4, DESIGN.md §5).

Standard draws depend only on (seed, sample index, variable): every variable has its own PCG64
stream keyed by (seed, variable id), and sample i reads its fixed slice of that stream (the
generator is advanced, not re-run), so any sample range — a chunk, a Dask partition — gives the same
numbers. Tolerances only scale the draws: two tolerance sets with one seed differ only by scale,
which is what keeps the DIRECT constraints deterministic (thesis §4.5.1).
"""
from __future__ import annotations

from dataclasses import fields, make_dataclass
from typing import ClassVar

import numpy as np
from scipy.special import ndtri

from engine.errors import ERRORS, Registry
from engine.geometry import Design, Modification, ReducerGeometry, geometry_from_errors


def variables(registry: Registry = ERRORS) -> dict[str, tuple[int, str | int]]:
    """variable -> (stream id, values per sample: "pin" = np, 1 = scalar), from the error registry."""
    return {name: (spec.stream_id, "pin" if spec.per_pin else 1) for name, spec in registry.items()}


VARIABLES = variables()


class _ToleranceZones:
    """Methods of every tolerance class; the fields come from the registry (:func:`tolerances_class`)."""

    registry: ClassVar[Registry]

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"tolerances.{f.name}: must be a finite zone width >= 0 mm, got {v!r}")

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_vector(cls, x) -> "_ToleranceZones":
        """Zones from a vector in registry order (the head of an optimisation design vector)."""
        return cls(*map(float, x))


def tolerances_class(registry: Registry = ERRORS, name: str = "Tolerances") -> type:
    """A frozen dataclass with one zone width (mm) per error of ``registry`` that has a zone."""
    cls = make_dataclass(
        name, [(k, float) for k in registry.zone_names], bases=(_ToleranceZones,), frozen=True,
        namespace={"registry": registry,
                   "__doc__": "Tolerance zone widths (mm) of the errors with a zone (thesis Table 4-I); σ = TZ/6."},
    )
    cls.__module__ = __name__
    return cls


Tolerances = tolerances_class()
TOLERANCE_NAMES = ERRORS.zone_names


def _uniform(seed: int, stream_id: int, start: int, count: int, width: int) -> np.ndarray:
    bitgen = np.random.PCG64(np.random.SeedSequence([int(seed), stream_id]))
    bitgen.advance(int(start) * width)  # one 64-bit output per double
    u = np.random.Generator(bitgen).random((count, width))
    return u + 2.0**-54  # in (0, 1): safe for the inverse normal CDF


def standard_draws(seed: int, start: int, count: int, np_: int,
                   registry: Registry = ERRORS) -> dict[str, np.ndarray]:
    """Standard normal (uniform in (0, 1) for angles) draws of samples start..start+count−1."""
    if seed < 0:
        raise ValueError(f"seed: must be >= 0, got {seed}")
    out = {}
    for name, spec in registry.items():
        u = _uniform(seed, spec.stream_id, start, count, spec.width(np_))
        values = u if spec.law == "uniform_angle" else ndtri(u)
        out[name] = values if spec.per_pin else values[:, 0]
    return out


def errors_from_draws(draws: dict[str, np.ndarray], tol) -> dict[str, np.ndarray]:
    """Scale standard draws to errors by each error's law (``tol.registry``): Normal(0, TZ/6);
    Re = |Normal(0, TZ/6)|; Re_theta ~ U(0, 2π)."""
    return {name: spec.scale(draws[name], getattr(tol, name) if spec.has_zone else None)
            for name, spec in tol.registry.items()}


def sample_geometry(design: Design, modification: Modification, tol: Tolerances, seed: int,
                    start: int = 0, count: int = 1000, draws: dict | None = None) -> ReducerGeometry:
    """Geometry of Monte Carlo samples start..start+count−1 (pass ``draws`` to reuse them)."""
    if draws is None:
        draws = standard_draws(seed, start, count, design.np, tol.registry)
    return geometry_from_errors(design, modification, registry=tol.registry, **errors_from_draws(draws, tol))
