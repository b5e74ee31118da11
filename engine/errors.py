"""The manufacturing errors of a cycloidal reducer: one record each, in one registry (thesis §3.2, Table 4-I).

Each record carries its *dimensions* (:data:`DIMENSIONS`): a pin-ring error runs over the pins, a disk
error over the disks (one value for the single disk, N = 1), a hole error over disk × hole and an
output-pin error over the flange's pins. The shapes of draws, geometry arrays and lake columns follow
from them (:meth:`ErrorSpec.shape`); one builder maps each error by its dimensions
(:func:`engine.assembly.build_assemblies`) and its inverse sits beside it
(:func:`engine.assembly.errors_from_assemblies`). :data:`REGISTRY` holds every error;
:data:`ERRORS` is its view of the thesis's single disk (the errors without output-pin or hole
dimensions, and without the eccentric phase), :data:`ASSEMBLY_ERRORS` the whole registry.

Everything that lists the errors — case files, Monte Carlo sampling (stream ids, laws), config
tolerance zones, optimisation vectors, contribution features, lake columns — reads this registry,
so adding an error is one :class:`ErrorSpec` here plus its term in the geometry builder
(:func:`engine.geometry.build_geometry`). Functions that iterate over errors take a ``registry`` argument defaulting
to :data:`ERRORS`, so a different registry (a test's, a future disk-level one) flows through them.

Also here: the engine-wide interference tolerance and the failure rule of a sampled reducer.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

#: a pin is interfering when its clearance is below −INTERFERENCE_TOL_MM (both solvers, mm)
INTERFERENCE_TOL_MM = 1e-12

#: the dimensions an error's values run over, and their sizes per reducer
DIMENSIONS = {"pin": "pins of the pin ring (np = nc + 1)", "disk": "disks (N; 1 for the single disk)",
              "hole": "holes of one disk, one per output pin (nw)", "output_pin": "output pins of the flange (nw)"}
#: what one value of an error belongs to, as a name (``ErrorSpec.scope``), and the dimensions it means
SCOPE_DIMS = {"pin": ("pin",), "reducer": (), "disk": ("disk",), "output_pin": ("output_pin",), "hole": ("disk", "hole")}
SCOPES = tuple(SCOPE_DIMS)
LAWS = ("normal", "half_normal", "uniform_angle")


@dataclass(frozen=True)
class ErrorSpec:
    """One manufacturing error.

    Parameters
    ----------
    name : str
        Key in case files, config sections, sample dicts and lake columns (``tz_<name>_mm``).
    dims : tuple of str
        The dimensions its values run over (:data:`DIMENSIONS`): ``("pin",)``, ``()`` (one per reducer),
        ``("disk",)``, ``("output_pin",)`` or ``("disk", "hole")``; a scope name of :data:`SCOPE_DIMS`
        (``"pin"``, ``"reducer"``, ``"disk"``, ``"output_pin"``, ``"hole"``) is accepted for them.
    unit : str
        Unit of the error value (``mm`` or ``rad``).
    description : str
        One line for help texts and reports.
    thesis : str
        Where the thesis defines it.
    stream_id : int
        Common-random-number stream of its standard draws (``pipelines.model.sampling``); never reuse one.
    law : str
        ``normal`` N(0, TZ/6), ``half_normal`` |N(0, TZ/6)|, ``uniform_angle`` U(0, 2π) (no zone).
    geometry : str
        How the error enters the physical geometry (implemented in :func:`engine.geometry.build_geometry`).
    default_zone_mm, bounds_mm, weight : float, tuple of float, float or None
        Config default tolerance zone (Table 4-3 set 1), optimisation box (Table 4-I) and cost
        weight (§4.4.4); None for errors without a zone.
    """

    name: str
    dims: tuple
    unit: str
    description: str
    thesis: str
    stream_id: int
    law: str
    geometry: str
    default_zone_mm: float | None = None
    bounds_mm: tuple[float, float] | None = None
    weight: float | None = None

    def __post_init__(self):
        dims = SCOPE_DIMS.get(self.dims, self.dims) if isinstance(self.dims, str) else tuple(self.dims)
        if dims not in SCOPE_DIMS.values():
            raise ValueError(f"error {self.name}: dims must be one of {tuple(SCOPE_DIMS.values())} (or a scope of "
                             f"{SCOPES}), got {self.dims!r}")
        object.__setattr__(self, "dims", dims)
        if self.law not in LAWS:
            raise ValueError(f"error {self.name}: law must be one of {LAWS}, got {self.law!r}")
        if self.has_zone and (self.default_zone_mm is None or self.bounds_mm is None or self.weight is None):
            raise ValueError(f"error {self.name}: an error with a zone needs default_zone_mm, bounds_mm and weight")

    @property
    def has_zone(self) -> bool:
        """Whether the error has a tolerance zone (all but the direction Re_theta)."""
        return self.law != "uniform_angle"

    @property
    def label(self) -> str:
        """The description without its parenthesis, for help texts and messages."""
        return self.description.split(" (")[0]

    @property
    def nonnegative(self) -> bool:
        """Whether values must be >= 0 (a radius, such as the position degree Re)."""
        return self.law == "half_normal"

    @property
    def scope(self) -> str:
        """The name of its dimensions (:data:`SCOPE_DIMS`)."""
        return next(k for k, v in SCOPE_DIMS.items() if v == self.dims)

    def shape(self, sizes: dict) -> tuple[int, ...]:
        """Its values' shape for one reducer, from the sizes of the dimensions (``{"pin": np, "disk": N,
        "hole": nw, "output_pin": nw}``; dimensions it lacks need no size)."""
        return tuple(int(sizes[d]) for d in self.dims)

    @property
    def per_pin(self) -> bool:
        """One value per pin of the pin ring."""
        return self.dims == ("pin",)

    @property
    def per_disk(self) -> bool:
        """One value per disk (a single disk: one per reducer, like a ``"reducer"`` error)."""
        return self.dims == ("disk",)

    @property
    def of_output(self) -> bool:
        """Belongs to the output-pin mechanism (an output pin or a disk's hole)."""
        return "output_pin" in self.dims or "hole" in self.dims

    def width(self, np_: int) -> int:
        """Values per reducer: ``np_`` for per-pin errors, 1 otherwise."""
        return np_ if self.per_pin else 1

    def scale(self, draws: np.ndarray, zone_mm: float | None) -> np.ndarray:
        """Error values from standard draws (standard normal, or uniform in (0, 1) for angles)."""
        if self.law == "uniform_angle":
            return draws * (2.0 * np.pi)
        if self.law == "half_normal":
            return np.abs(draws) * (zone_mm / 6.0)
        return draws * (zone_mm / 6.0)


class Registry(Mapping):
    """Ordered, name-keyed collection of :class:`ErrorSpec` (a read-only mapping)."""

    def __init__(self, specs):
        self._specs = {s.name: s for s in specs}
        if len(self._specs) != len(specs):
            raise ValueError("error names must be unique")
        ids = [s.stream_id for s in specs]
        if len(set(ids)) != len(ids):
            raise ValueError("error stream ids must be unique")

    def __getitem__(self, name: str) -> ErrorSpec:
        return self._specs[name]

    def __iter__(self):
        return iter(self._specs)

    def __len__(self) -> int:
        return len(self._specs)

    def __repr__(self) -> str:
        return f"Registry({', '.join(self._specs)})"

    def extended(self, *specs: ErrorSpec) -> "Registry":
        """A new registry with ``specs`` appended."""
        return Registry([*self._specs.values(), *specs])

    def view(self, names) -> "Registry":
        """The registry of ``names`` (the same records, in this registry's order)."""
        names = set(names)
        unknown = names - set(self._specs)
        if unknown:
            raise KeyError(f"unknown error {sorted(unknown)[0]!r}")
        return Registry([s for s in self._specs.values() if s.name in names])

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._specs)

    @property
    def zone_names(self) -> tuple[str, ...]:
        """Errors with a tolerance zone, in registry order (the tolerance / design vector order)."""
        return tuple(s.name for s in self._specs.values() if s.has_zone)

    @property
    def per_pin_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self._specs.values() if s.per_pin)

    @property
    def scalar_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self._specs.values() if not s.per_pin)


REGISTRY = Registry([
    ErrorSpec("A_Rrp", "pin", "mm", "pin radius error", "§3.2, Table 4-I", 1, "normal",
              "pin radius r = Rrp + A_Rrp", 0.0025, (0.001, 0.01), 10.0),
    ErrorSpec("A_Rp", "pin", "mm", "pin radial position error", "§3.2, Table 4-I", 2, "normal",
              "pin centre at radius Rp + A_Rp", 0.0015, (0.001, 0.01), 1.0),
    ErrorSpec("Re", "pin", "mm", "pin-hole position degree (radius of the centre shift, >= 0)",
              "§3.2, Table 4-I", 3, "half_normal",
              "pin centre shifted by Re towards ψ + π/2 + Re_theta", 0.0015, (0.001, 0.01), 1.0),
    ErrorSpec("Re_theta", "pin", "rad",
              "direction of the position-degree shift, counter-clockwise from the tangential direction", "§3.2", 4,
              "uniform_angle", "direction of the Re shift"),
    ErrorSpec("D_A", "disk", "mm", "profile-form error", "§3.2, Table 4-I", 5, "normal",
              "profile generating eccentricity eg = e + D_A", 0.0122, (0.01, 0.05), 2.0),
    ErrorSpec("Fp", "disk", "mm", "max cumulative pitch error", "§3.2, Eq. 3.2, Table 4-I", 6, "normal",
              "tooth k turned by its multiple of Fp/(nc/2)/(Rp − Rrp)", 0.0167, (0.01, 0.05), 2.0),
    ErrorSpec("A_A", "disk", "mm", "crank eccentricity error", "§3.2, Table 4-I", 7, "normal",
              "assembly eccentricity ea = e + A_A", 0.0043, (0.001, 0.005), 3.0),
    # the errors of an assembly of N disks with an output-pin mechanism (docs/assemblies.md); zones are
    # in the error's unit
    ErrorSpec("crank_phase_error_rad", "disk", "rad",
              "eccentric phase error (angle of disk d's eccentric beyond 2π(d−1)/N, counter-clockwise)",
              "beyond the thesis (§5.2 item 1)", 8, "normal",
              "disk d analysed at crank φ + 2π(d−1)/N + ε_d, its interval shifted by ε_d/nc",
              0.0017, (0.0005, 0.005), 1.0),
    ErrorSpec("A_Rw", "output_pin", "mm", "output pin radial position error", "beyond the thesis", 9, "normal",
              "output pin centre at radius Rw + A_Rw in the flange", 0.005, (0.002, 0.02), 1.0),
    ErrorSpec("A_Tw", "output_pin", "mm",
              "output pin tangential position error (counter-clockwise along the pin circle)", "beyond the thesis", 10,
              "normal", "output pin centre shifted by A_Tw along the tangent, counter-clockwise", 0.005,
              (0.002, 0.02), 1.0),
    ErrorSpec("A_rw", "output_pin", "mm", "output pin radius error", "beyond the thesis", 11, "normal",
              "output pin radius rw + A_rw", 0.004, (0.002, 0.02), 2.0),
    ErrorSpec("A_Rh", "hole", "mm", "disk hole radial position error", "beyond the thesis", 12, "normal",
              "hole centre at radius Rw + A_Rh in its disk", 0.008, (0.002, 0.02), 1.0),
    ErrorSpec("A_Th", "hole", "mm", "disk hole tangential position error (counter-clockwise)",
              "beyond the thesis", 13, "normal", "hole centre shifted by A_Th along the tangent, counter-clockwise",
              0.008, (0.002, 0.02), 1.0),
    ErrorSpec("A_rh", "hole", "mm", "disk hole radius error", "beyond the thesis", 14, "normal",
              "hole radius rh + A_rh", 0.008, (0.002, 0.02), 2.0),
])

#: the thesis's single disk: the registry without output-pin and hole errors and without the eccentric
#: phase (the single-disk pipelines' sampling streams, config keys and lake columns)
ERRORS = REGISTRY.view(("A_Rrp", "A_Rp", "Re", "Re_theta", "D_A", "Fp", "A_A"))
#: every error of an assembly of N disks with an output-pin mechanism: the whole registry
ASSEMBLY_ERRORS = REGISTRY

#: a Monte Carlo sample fails a constraint when it interferes or its maximum exceeds the limit
FAILURE_RULE = "is_interfering OR is_binding OR max > limit (a missing max counts as exceeding)"


def is_failure(is_interfering, max_value, limit, is_binding=False):
    """The failure rule of a sampled reducer (thesis §4.4.1, DESIGN.md §5), elementwise.

    Parameters
    ----------
    is_interfering : bool or array of bool
        Whether the reducer interferes at any input angle.
    max_value : float or array
        Its max KE or max backlash, arcsec (NaN when every angle interferes).
    limit : float
        The limit of that response, arcsec.
    is_binding : bool or array of bool, default False
        Whether the disks of an assembly preload each other at some angle (docs/assemblies.md): a
        failure of both limits, like interference.

    Returns
    -------
    bool or array of bool

    Examples
    --------
    >>> is_failure(np.array([False, False, True]), np.array([10.0, 200.0, np.nan]), 150.0)
    array([False,  True,  True])
    """
    value = np.nan_to_num(np.asarray(max_value, dtype=float), nan=np.inf)  # no maximum: a failure
    return np.asarray(is_interfering, dtype=bool) | np.asarray(is_binding, dtype=bool) | (value > limit)


def allowed_failures(max_failure_rate: float, samples: int) -> int:
    """The allowed failure count ⌊Pc·Ns⌋ of a reliability constraint (Eq. 4.1–4.2)."""
    import math

    return int(math.floor(max_failure_rate * samples + 1e-9))
