"""The loaded analysis's thin API: the ``loaded`` settings, their validation, and results (docs/loaded.md).

:func:`loaded_spec` validates a case file's ``"loaded"`` block or a TOML ``[loaded]`` section (the same
keys) and raises :class:`LoadedSpecError` naming the field; :func:`analyze_loaded` runs the kernels of
engine/loaded_numba.py on one reducer record (:meth:`engine.casefile.Case.reducer`, any kind) over an
input grid and returns a :class:`LoadedAnalysis`; :func:`hysteresis` the curve θ(T) at one angle.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .records import RAD_TO_ARCSEC, Reducer

RAD_TO_ARCMIN = RAD_TO_ARCSEC / 60.0
CONTACT_LAWS = ("johnson", "palmgren")
#: keys of the ``loaded`` block / ``[loaded]`` section
LOADED_KEYS = ("rated_torque_Nm", "test_torque_fraction", "face_width_mm", "contact_law", "pin", "disk",
               "allowable_hertz_MPa", "lost_motion_arcmin", "min_rigidity_Nm_per_arcmin")
MATERIAL_KEYS = ("E_MPa", "nu")
STEEL = {"E_MPa": 206000.0, "nu": 0.3}
#: torque levels of the datasheet sweep, as fractions of the rated torque (x is the test fraction)
#: order: 0, +x, +0.5, +1, −x, −0.5, −1
#: torque balance: |Σ τ − T| ≤ TORQUE_TOL · |T| (≥ engine.loaded_numba.ABS_TOL_NMM; T = 0 at the floor)
TORQUE_TOL = 1e-10
#: a pin counts as loaded when F > 0 and, for the second count, F > LOADED_FRACTION·F_max
LOADED_FRACTION = 0.01


class LoadedSpecError(ValueError):
    """A bad ``loaded`` value: ``field`` (e.g. ``loaded.face_width_mm``) and a message."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field, self.message = field, message


@dataclass(frozen=True)
class Material:
    E_MPa: float = 206000.0
    nu: float = 0.3


@dataclass(frozen=True)
class LoadedSpec:
    """The loaded analysis's settings: rated torque T_r (N·m), test fraction x of T_r for lost motion,
    face width L (mm), contact law, the pins' and the disk's material; optional limits."""
    rated_torque_Nm: float
    face_width_mm: float
    test_torque_fraction: float = 0.03
    contact_law: str = "johnson"
    pin: Material = field(default_factory=Material)
    disk: Material = field(default_factory=Material)
    allowable_hertz_MPa: float | None = None
    lost_motion_arcmin: float | None = None
    min_rigidity_Nm_per_arcmin: float | None = None


def _num(prefix: str, key: str, value, *, positive=True) -> float:
    name = f"{prefix}.{key}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise LoadedSpecError(name, f"must be a number, got {value!r}")
    if isinstance(value, int) and abs(value) > 2 ** 63:
        raise LoadedSpecError(name, f"must be a number of sensible size, got an integer of {len(str(abs(value)))} digits")
    if not math.isfinite(value):
        raise LoadedSpecError(name, f"must be finite, got {value!r}")
    if positive and not value > 0:
        raise LoadedSpecError(name, f"must be > 0, got {value!r}")
    return float(value)


def _material(prefix: str, value) -> Material:
    if value is None:
        return Material()
    if not isinstance(value, dict):
        raise LoadedSpecError(prefix, f"must be an object with {', '.join(MATERIAL_KEYS)}, got {type(value).__name__}")
    unknown = sorted(set(value) - set(MATERIAL_KEYS))
    if unknown:
        raise LoadedSpecError(f"{prefix}.{unknown[0]}", f"unknown key (allowed: {', '.join(MATERIAL_KEYS)})")
    E = _num(prefix, "E_MPa", value.get("E_MPa", STEEL["E_MPa"]))
    nu = _num(prefix, "nu", value.get("nu", STEEL["nu"]), positive=False)
    if not 0.0 < nu < 0.5:
        raise LoadedSpecError(f"{prefix}.nu", f"must be in (0, 0.5), got {nu!r}")
    return Material(E, nu)


def loaded_spec(block, prefix: str = "loaded") -> LoadedSpec:
    """Validate a ``loaded`` block (a dict): every bad value raises :class:`LoadedSpecError` naming
    ``prefix.key``. Required: ``rated_torque_Nm`` and ``face_width_mm``."""
    if not isinstance(block, dict):
        raise LoadedSpecError(prefix, f"must be an object, got {type(block).__name__}")
    unknown = sorted(set(block) - set(LOADED_KEYS))
    if unknown:
        raise LoadedSpecError(f"{prefix}.{unknown[0]}", f"unknown key (allowed: {', '.join(LOADED_KEYS)})")
    for key in ("rated_torque_Nm", "face_width_mm"):
        if block.get(key) is None:
            raise LoadedSpecError(f"{prefix}.{key}", "missing")
    x = _num(prefix, "test_torque_fraction", block.get("test_torque_fraction", 0.03), positive=False)
    if not 0.0 < x < 0.5:
        raise LoadedSpecError(f"{prefix}.test_torque_fraction", f"must be in (0, 0.5), got {x!r}")
    law = block.get("contact_law", "johnson")
    if law not in CONTACT_LAWS:
        raise LoadedSpecError(f"{prefix}.contact_law", f"must be one of {', '.join(CONTACT_LAWS)}, got {law!r}")
    limits = {k: (None if block.get(k) is None else _num(prefix, k, block[k]))
              for k in ("allowable_hertz_MPa", "lost_motion_arcmin", "min_rigidity_Nm_per_arcmin")}
    return LoadedSpec(rated_torque_Nm=_num(prefix, "rated_torque_Nm", block["rated_torque_Nm"]),
                      face_width_mm=_num(prefix, "face_width_mm", block["face_width_mm"]),
                      test_torque_fraction=x, contact_law=law, pin=_material(f"{prefix}.pin", block.get("pin")),
                      disk=_material(f"{prefix}.disk", block.get("disk")), **limits)


def contact_law(spec: LoadedSpec, log_radius_cap_mm: float):
    """The kernels' :data:`engine.loaded_numba.ContactLaw` of ``spec`` (log radii capped at Rp)."""
    from .loaded_numba import JOHNSON, PALMGREN, ContactLaw

    c_pin = (1.0 - spec.pin.nu ** 2) / (math.pi * spec.pin.E_MPa)
    c_disk = (1.0 - spec.disk.nu ** 2) / (math.pi * spec.disk.E_MPa)
    kind = JOHNSON if spec.contact_law == "johnson" else PALMGREN
    return ContactLaw(kind, float(spec.face_width_mm), c_pin, c_disk, 1.0 / (math.pi * (c_pin + c_disk)),
                      float(log_radius_cap_mm))


def sweep_fractions(x: float) -> np.ndarray:
    """The datasheet sweep's torque levels as fractions of T_r: 0, +x, +½, +1, −x, −½, −1."""
    return np.array([0.0, x, 0.5, 1.0, -x, -0.5, -1.0])


def solve_levels(reducer: Reducer, input_rad, torques_Nm, spec: LoadedSpec, Rp_mm: float):
    """The kernel on one reducer record: a :data:`engine.loaded_numba.LoadedCurves` (m angles, L levels)."""
    from .loaded_numba import LoadedCurves, loaded_curves

    rad = np.ascontiguousarray(np.asarray(input_rad, dtype=float).reshape(-1))
    T = np.ascontiguousarray(np.asarray(torques_Nm, dtype=float).reshape(-1)) * 1000.0
    m, L = rad.shape[0], T.shape[0]
    N, n_pins = reducer.disks.Rg.shape[0], reducer.ring.x.shape[0]
    out = LoadedCurves(np.empty((m, L)), np.empty((m, L)), np.empty((m, L, N, n_pins)), np.empty((m, L, N, n_pins)),
                       np.empty((m, L, N, n_pins)), np.empty(m), np.empty(m), np.empty(m, np.int64),
                       np.zeros((m, L), np.bool_))
    counts = loaded_curves(reducer, rad, T, contact_law(spec, Rp_mm), TORQUE_TOL, out)
    solve_levels.last_clearances, solve_levels.last_torque_evaluations = int(counts[0]), int(counts[1])
    return out


@dataclass
class LoadedAnalysis:
    """Loaded results over an input grid (angles in degrees, rotations rad inside, reported in arcsec
    or arcmin). ``curves`` holds the kernel's levels :func:`sweep_fractions`·T_r."""
    spec: LoadedSpec
    input_deg: np.ndarray
    curves: object
    refined_max_lost_motion_arcmin: float | None = None
    refined_at_deg: float | None = None

    def _rot(self, k):
        return self.curves.rotation[:, k]

    @property
    def lost_motion_arcmin(self) -> np.ndarray:
        """θ(−x·T_r) − θ(+x·T_r) per angle (arcmin)."""
        return (self._rot(4) - self._rot(1)) * RAD_TO_ARCMIN

    @property
    def rigidity_plus_Nm_per_arcmin(self) -> np.ndarray:
        return 0.5 * self.spec.rated_torque_Nm / (np.abs(self._rot(3) - self._rot(2)) * RAD_TO_ARCMIN)

    @property
    def rigidity_minus_Nm_per_arcmin(self) -> np.ndarray:
        return 0.5 * self.spec.rated_torque_Nm / (np.abs(self._rot(6) - self._rot(5)) * RAD_TO_ARCMIN)

    @property
    def rigidity_Nm_per_arcmin(self) -> np.ndarray:
        """K = (K₊ + K₋)/2 per angle, K± = 0.5·T_r / |θ(±T_r) − θ(±0.5·T_r)|."""
        return 0.5 * (self.rigidity_plus_Nm_per_arcmin + self.rigidity_minus_Nm_per_arcmin)

    @property
    def windup_arcmin(self) -> np.ndarray:
        """θ(−T_r) − θ(+T_r) per angle (arcmin): the full width of the curve at rated torque."""
        return (self._rot(6) - self._rot(3)) * RAD_TO_ARCMIN

    @property
    def loaded_te_arcsec(self) -> np.ndarray:
        """θ(φ; +T_r) (arcsec, output coordinates)."""
        return self._rot(3) * RAD_TO_ARCSEC

    def _rated(self, a):
        """Per angle the max over both rated levels (±T_r), disks and pins, NaN where unsolved."""
        both = a[:, [3, 6]].reshape(a.shape[0], -1)
        bad = np.isnan(both).any(axis=1)
        v = np.where(bad, np.nan, np.nan_to_num(both).max(axis=1))
        return v

    @property
    def max_contact_force_N(self) -> np.ndarray:
        return self._rated(self.curves.force)

    @property
    def max_hertz_pressure_MPa(self) -> np.ndarray:
        return self._rated(self.curves.p0)

    def n_loaded_pins(self, fraction: float = 0.0) -> np.ndarray:
        """Per angle, the fewer over ±T_r of the pins (all disks) with F > 0 and F > fraction·F_max."""
        counts = []
        for k in (3, 6):
            f = self.curves.force[:, k].reshape(self.input_deg.size, -1)
            fmax = np.nanmax(f, axis=1, initial=0.0)[:, None]
            counts.append(((f > 0) & (f > fraction * fmax)).sum(axis=1))
        n = np.minimum(*counts)
        return np.where(self.is_solved_at, n, -1)

    @property
    def is_solved_at(self) -> np.ndarray:
        return self.curves.ok[:, 1:].all(axis=1)

    @property
    def preload_N(self) -> np.ndarray:
        """Per angle the largest pin force at T = 0 (0 where the reducer is free)."""
        f = self.curves.force[:, 0].reshape(self.input_deg.size, -1)
        return np.nan_to_num(f).max(axis=1)

    def setter(self, a) -> dict:
        """Angle, disk (1-based) and pin (1-based) of the largest value of ``a`` (m, L, N, np) at ±T_r."""
        sub = np.nan_to_num(a[:, [3, 6]], nan=-np.inf)
        i, k, d, j = np.unravel_index(int(np.argmax(sub)), sub.shape)
        return {"input_deg": float(self.input_deg[i]), "torque_sign": 1 if k == 0 else -1, "disk": int(d) + 1,
                "pin": int(j) + 1}

    @property
    def n_unsolved_angles(self) -> int:
        return int((~self.is_solved_at).sum())

    def summary(self) -> dict:
        lm = self.lost_motion_arcmin
        te = self.loaded_te_arcsec
        ok = self.is_solved_at
        n = self.n_loaded_pins()

        def mx(v):
            v = v[ok]
            return float(np.max(v)) if v.size else math.nan

        def mn(v):
            v = v[ok]
            return float(np.min(v)) if v.size else math.nan

        grid_lm = mx(lm)
        refined = self.refined_max_lost_motion_arcmin
        preload = self.preload_N
        return {
            "max_lost_motion_arcmin": grid_lm if refined is None else max(refined, grid_lm),
            "max_lost_motion_method": "grid" if refined is None else "golden-section refined",
            "max_lost_motion_at_deg": (float(self.input_deg[ok][np.argmax(lm[ok])]) if ok.any() else None)
            if refined is None or refined <= grid_lm else self.refined_at_deg,
            "grid_max_lost_motion_arcmin": grid_lm,
            "min_lost_motion_arcmin": mn(lm),
            "min_rigidity_Nm_per_arcmin": mn(self.rigidity_Nm_per_arcmin),
            "mean_rigidity_Nm_per_arcmin": float(np.mean(self.rigidity_Nm_per_arcmin[ok])) if ok.any() else math.nan,
            "max_hertz_pressure_MPa": mx(self.max_hertz_pressure_MPa),
            "max_hertz_pressure_at": self.setter(self.curves.p0) if ok.any() else None,
            "max_contact_force_N": mx(self.max_contact_force_N),
            "max_contact_force_at": self.setter(self.curves.force) if ok.any() else None,
            "min_loaded_pins": int(n[ok].min()) if ok.any() else None,
            "min_loaded_pins_over_1pct": int(self.n_loaded_pins(LOADED_FRACTION)[ok].min()) if ok.any() else None,
            "max_windup_arcmin": mx(self.windup_arcmin),
            "loaded_te_p2p_arcsec": (mx(te) - mn(te)) if ok.any() else math.nan,
            "is_preloaded": bool(np.any(preload > 0)),
            "preload_N": float(preload.max()) if preload.size else 0.0,
            "n_preloaded_angles": int((preload > 0).sum()),
            "n_unsolved_angles": self.n_unsolved_angles,
            "max_torque_residual_rel": float(np.nanmax(np.abs(self.curves.residual)) / (self.spec.rated_torque_Nm * 1000.0))
            if np.isfinite(self.curves.residual).any() else math.nan,
        }


def analyze_loaded(reducer: Reducer, input_deg, spec: LoadedSpec, Rp_mm: float, *, refine: bool = True,
                   tol_deg: float = 1e-3) -> LoadedAnalysis:
    """The datasheet sweep (0, ±x, ±½, ±1 of T_r) at every angle of ``input_deg`` (degrees) on one
    reducer record (any kind: :meth:`engine.casefile.Case.reducer`). With ``refine`` the largest lost
    motion is refined between grid angles: golden-section search of LM(φ) around the grid's three
    largest local maxima, to ``tol_deg`` (a local search: it can miss a peak narrower than the grid
    step, as any search of a sampled curve; said so in the summary's method)."""
    deg = np.asarray(input_deg, dtype=float).reshape(-1)
    if deg.size == 0:
        raise ValueError("input_deg: needs at least one angle")
    frac = sweep_fractions(spec.test_torque_fraction)
    curves = solve_levels(reducer, np.deg2rad(deg), frac * spec.rated_torque_Nm, spec, Rp_mm)
    result = LoadedAnalysis(spec, deg, curves)
    if refine and deg.size >= 3 and np.all(np.diff(deg) > 0):
        result.refined_max_lost_motion_arcmin, result.refined_at_deg = _refine_lm(reducer, deg, result, spec, Rp_mm,
                                                                                  tol_deg)
    return result


def lost_motion_at(reducer: Reducer, deg, spec: LoadedSpec, Rp_mm: float) -> np.ndarray:
    """LM (arcmin) at the angles ``deg``: θ(−x·T_r) − θ(+x·T_r)."""
    x = spec.test_torque_fraction * spec.rated_torque_Nm
    c = solve_levels(reducer, np.deg2rad(np.atleast_1d(deg)), [x, -x], spec, Rp_mm)
    return (c.rotation[:, 1] - c.rotation[:, 0]) * RAD_TO_ARCMIN


def _refine_lm(reducer, deg, result, spec, Rp_mm, tol_deg):
    lm = result.lost_motion_arcmin
    v = np.where(np.isnan(lm), -np.inf, lm)
    peaks = [i for i in range(1, deg.size - 1) if v[i] >= v[i - 1] and v[i] >= v[i + 1] and np.isfinite(v[i])]
    peaks = sorted(peaks, key=lambda i: -v[i])[:3]
    best, at = -math.inf, None
    golden = 0.5 * (math.sqrt(5.0) - 1.0)
    for i in peaks:
        a, b = deg[i - 1], deg[i + 1]
        c, d = b - golden * (b - a), a + golden * (b - a)
        fc, fd = lost_motion_at(reducer, [c, d], spec, Rp_mm)
        while b - a > tol_deg:
            if not fc < fd:
                b, d, fd = d, c, fc
                c = b - golden * (b - a)
                fc = lost_motion_at(reducer, c, spec, Rp_mm)[0]
            else:
                a, c, fc = c, d, fd
                d = a + golden * (b - a)
                fd = lost_motion_at(reducer, d, spec, Rp_mm)[0]
        for val, where in ((fc, c), (fd, d), (v[i], deg[i])):
            if np.isfinite(val) and val > best:
                best, at = float(val), float(where)
    if at is None:
        return None, None
    return best, at


def hysteresis(reducer: Reducer, input_deg: float, spec: LoadedSpec, Rp_mm: float, points: int = 20) -> dict:
    """θ(T) at one input angle for T in [−T_r, T_r] (``points`` levels per side, the loading order
    −T_r → 0 → +T_r): ``torque_Nm``, ``rotation_arcsec``. A free reducer has two points at T = 0, its
    lead then its lag (the free play); a preloaded one its T = 0 equilibrium."""
    Tr = spec.rated_torque_Nm
    pos = Tr * np.linspace(0.0, 1.0, points + 1)[1:]
    levels = np.concatenate([[0.0], pos, -pos])
    c = solve_levels(reducer, np.deg2rad([input_deg]), levels, spec, Rp_mm)
    rot = c.rotation[0] * RAD_TO_ARCSEC
    neg = list(zip(-pos[::-1], rot[1 + points:][::-1]))
    mid = ([(0.0, c.lead[0] * RAD_TO_ARCSEC), (0.0, c.lag[0] * RAD_TO_ARCSEC)] if np.isnan(rot[0])
           else [(0.0, rot[0])])
    curve = neg + mid + list(zip(pos, rot[1:1 + points]))
    return {"input_deg": float(input_deg), "torque_Nm": [float(t) for t, _ in curve],
            "rotation_arcsec": [float(r) for _, r in curve]}


def loaded_summaries(batch: Reducer, input_deg, spec: LoadedSpec, Rp_mm: float, start: int = 0,
                     count: int | None = None) -> dict[str, np.ndarray]:
    """Per reducer ``start`` .. ``start + count − 1`` of ``batch`` (any kind) the grid summary of the
    datasheet sweep over ``input_deg``: the columns of :data:`engine.loaded_numba.SUMMARY_COLUMNS`, the
    values :meth:`LoadedAnalysis.summary` gives with ``refine=False`` (one compiled loop, no Python per
    reducer or angle). ``is_preloaded`` bool, ``min_loaded_pins`` and ``n_unsolved_angles`` int."""
    from .loaded_numba import SUMMARY_COLUMNS, LoadedCurves, loaded_batch_summary

    n_all = int(batch.disks.Rg.shape[0])
    count = n_all - start if count is None else int(count)
    if not (0 <= start and start + count <= n_all):
        raise ValueError(f"reducers {start}..{start + count - 1}: the batch holds {n_all}")
    rad = np.ascontiguousarray(np.deg2rad(np.asarray(input_deg, dtype=float).reshape(-1)))
    T = sweep_fractions(spec.test_torque_fraction) * spec.rated_torque_Nm * 1000.0
    m, L = rad.shape[0], T.shape[0]
    N, n_pins = int(batch.disks.Rg.shape[1]), int(batch.ring.x.shape[1])
    curves = LoadedCurves(np.empty((m, L)), np.empty((m, L)), np.empty((m, L, N, n_pins)), np.empty((m, L, N, n_pins)),
                          np.empty((m, L, N, n_pins)), np.empty(m), np.empty(m), np.empty(m, np.int64),
                          np.zeros((m, L), np.bool_))
    rows = np.empty((count, len(SUMMARY_COLUMNS)))
    loaded_batch_summary(batch, start, rad, T, contact_law(spec, Rp_mm), TORQUE_TOL, float(spec.rated_torque_Nm),
                         RAD_TO_ARCMIN, curves, rows)
    out = {k: rows[:, c] for c, k in enumerate(SUMMARY_COLUMNS)}
    out["is_preloaded"] = out["is_preloaded"] > 0
    out["min_loaded_pins"] = out["min_loaded_pins"].astype(np.int64)
    out["n_unsolved_angles"] = out["n_unsolved_angles"].astype(np.int64)
    return out


def geometry_loaded_summaries(geometry, input_deg, spec: LoadedSpec, Rp_mm: float,
                              profiles=None) -> dict[str, np.ndarray]:
    """:func:`loaded_summaries` of every reducer of a geometry, any kind: a one-disk
    :class:`engine.geometry.ReducerGeometry` (``profiles``: per reducer its measured disk profile or None)
    or an :class:`engine.assembly.AssemblyGeometry` (``profiles``: per assembly a list per disk, or None
    for an assembly without traces). The same records and kernel for both (engine/records.py), so
    the batch loop of the lake (``cyclo evaluate`` with ``[loaded]``) and ``cyclo analyze`` agree."""
    from .assembly import AssemblyGeometry
    from .records import assembly_batch, single_disk_batch, traces_of

    g = geometry
    n = int(g.n)
    if profiles is not None and len(profiles) != n:
        raise ValueError(f"profiles: needs {n} entries (one per reducer, None for parametric), got {len(profiles)}")
    if isinstance(g, AssemblyGeometry):
        rows = [None] * n if profiles is None else list(profiles)
        flat = []
        for row in rows:
            row = [None] * g.disks if row is None else list(row)
            if len(row) != g.disks:
                raise ValueError(f"profiles: needs {g.disks} entries per assembly (one per disk), got {len(row)}")
            flat.extend(row)
        traces, trace = traces_of(flat, int(g.nc))
        batch = assembly_batch(g, slice(None), traces, trace.reshape(n, g.disks))
    else:
        traces, trace = traces_of([None] * n if profiles is None else list(profiles), int(g.nc))
        batch = single_disk_batch(g, slice(None), trace[:, None], traces)
    if n == 0:
        from .loaded_numba import SUMMARY_COLUMNS

        empty = {k: np.empty(0) for k in SUMMARY_COLUMNS}
        empty["is_preloaded"] = np.empty(0, bool)
        empty["min_loaded_pins"] = np.empty(0, np.int64)
        empty["n_unsolved_angles"] = np.empty(0, np.int64)
        return empty
    return loaded_summaries(batch, input_deg, spec, Rp_mm)
