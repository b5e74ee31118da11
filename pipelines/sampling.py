"""Monte Carlo part dimensions with common random numbers (thesis §4.2–4.4, DESIGN.md §5).

Standard draws depend only on (seed, sample index, variable): every variable has its own PCG64
stream keyed by (seed, variable id), and sample i reads its fixed slice of that stream (the
generator is advanced, not re-run), so any sample range — a chunk, a Dask partition — gives the same
numbers. Tolerances only scale the draws: two tolerance sets with one seed differ only by scale,
which is what keeps the DIRECT constraints deterministic (thesis §4.5.1).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np
from scipy.special import ndtri

from engine.geometry import Design, Modification, ReducerGeometry, geometry_from_errors

#: variable -> (stream id, values per sample: "pin" = np, 1 = scalar)
VARIABLES = {
    "A_Rrp": (1, "pin"),
    "A_Rp": (2, "pin"),
    "Re": (3, "pin"),
    "Re_theta": (4, "pin"),
    "D_A": (5, 1),
    "Fp": (6, 1),
    "A_A": (7, 1),
}


@dataclass(frozen=True)
class Tolerances:
    """Tolerance zone widths (mm) of the six errors (thesis Table 4-I); σ = TZ/6."""

    A_Rrp: float
    A_Rp: float
    Re: float
    D_A: float
    Fp: float
    A_A: float

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"tolerances.{f.name}: must be a finite zone width >= 0 mm, got {v!r}")

    def as_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_vector(cls, x) -> "Tolerances":
        return cls(*map(float, x))


TOLERANCE_NAMES = tuple(f.name for f in fields(Tolerances))


def _uniform(seed: int, variable: str, start: int, count: int, width: int) -> np.ndarray:
    stream_id, _ = VARIABLES[variable]
    bitgen = np.random.PCG64(np.random.SeedSequence([int(seed), stream_id]))
    bitgen.advance(int(start) * width)  # one 64-bit output per double
    u = np.random.Generator(bitgen).random((count, width))
    return u + 2.0**-54  # in (0, 1): safe for the inverse normal CDF


def standard_draws(seed: int, start: int, count: int, np_: int) -> dict[str, np.ndarray]:
    """Standard normal (uniform for Re_theta) draws of samples start..start+count−1."""
    if seed < 0:
        raise ValueError(f"seed: must be >= 0, got {seed}")
    out = {}
    for name, (_, kind) in VARIABLES.items():
        width = np_ if kind == "pin" else 1
        u = _uniform(seed, name, start, count, width)
        values = u if name == "Re_theta" else ndtri(u)
        out[name] = values if kind == "pin" else values[:, 0]
    return out


def errors_from_draws(draws: dict[str, np.ndarray], tol: Tolerances) -> dict[str, np.ndarray]:
    """Scale standard draws to errors: Normal(0, TZ/6); Re = |Normal(0, TZ/6)|; Re_theta ~ U(0, 2π)."""
    return {
        "A_Rrp": draws["A_Rrp"] * (tol.A_Rrp / 6.0),
        "A_Rp": draws["A_Rp"] * (tol.A_Rp / 6.0),
        "Re": np.abs(draws["Re"]) * (tol.Re / 6.0),
        "Re_theta": draws["Re_theta"] * (2.0 * np.pi),
        "D_A": draws["D_A"] * (tol.D_A / 6.0),
        "Fp": draws["Fp"] * (tol.Fp / 6.0),
        "A_A": draws["A_A"] * (tol.A_A / 6.0),
    }


def sample_geometry(design: Design, modification: Modification, tol: Tolerances, seed: int,
                    start: int = 0, count: int = 1000, draws: dict | None = None) -> ReducerGeometry:
    """Geometry of Monte Carlo samples start..start+count−1 (pass ``draws`` to reuse them)."""
    if draws is None:
        draws = standard_draws(seed, start, count, design.np)
    return geometry_from_errors(design, modification, **errors_from_draws(draws, tol))
