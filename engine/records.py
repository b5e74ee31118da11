"""The one reducer model the kernels take: records of arrays, not positional lists.

A reducer is a pin ring, N ≥ 1 disks (each with its own profile: parametric arrays or a traced
spline) and an output (ideal, or output pins in holes). The single disk of the thesis is N = 1 with
the ideal output. The kernels (engine/*_numba.py) take these records; numba compiles named tuples of
arrays, so one compiled kernel serves every reducer kind and the on-disk cache keeps working.

- :class:`Ring` — ``x, y, r`` (np,) pin centres and radii (fixed frame, mm), ``nc`` disk teeth.
- :class:`Disks` — per disk d (leading disk axis): parametric profile ``Rg, rg, eg`` (mm) and tooth
  rotations ``teeth`` (N, nc); its eccentric ``ea`` (mm), ``crank_offset`` and ``output_shift`` (rad);
  ``trace`` the row of its traced profile in :class:`Traces` (−1: parametric); ``kappa`` (the
  curvature bound of the exact kernel) and ``has_pitch`` are filled by the kernels
  (:func:`engine.contact_numba.prepare_disks`).
- :class:`Traces` — the traced profiles the disks reference: per row per tooth cubic splines
  (``knots`` (P, nc, m), ``count`` (P, nc), ``coef_x, coef_y`` (P, nc, m − 1, 4)); a one-row
  placeholder when no disk is traced (never read).
- :class:`Output` — ``has_output``; output pins ``wx, wy, wr`` (nw,) (flange frame) with their polar
  form ``w_len, w_arg`` (filled by the kernels), holes ``hx, hy, hr`` (N, nw); (1,) and (N, 1)
  placeholders for the ideal output.
- :class:`Reducer` — the four together. A *batch* is the same records with a leading reducer axis on
  every array (``Traces`` excepted: one table shared by the batch); ``engine.contact_numba.reducer_at``
  takes one reducer out of it.

Per-disk views inside the kernels: :class:`Profile` (what the contact primitives need of one disk).
Results: :class:`DiskCurves` (per disk, per angle) and :class:`OutputCurves` (per angle).
"""
from __future__ import annotations

import functools
from collections import namedtuple

import numpy as np

RAD_TO_ARCSEC = 180.0 / np.pi * 3600.0

#: profile kinds of :class:`Profile` (``kind``)
PARAMETRIC, TRACED = 0, 1

Ring = namedtuple("Ring", ["x", "y", "r", "nc"])
Disks = namedtuple("Disks", ["Rg", "rg", "eg", "teeth", "ea", "crank_offset", "output_shift", "trace", "kappa",
                             "has_pitch"])
Traces = namedtuple("Traces", ["knots", "count", "coef_x", "coef_y"])
Output = namedtuple("Output", ["has_output", "wx", "wy", "w_len", "w_arg", "wr", "hx", "hy", "hr"])
Reducer = namedtuple("Reducer", ["ring", "disks", "traces", "output"])
#: one disk's profile as the contact primitives see it (engine/contact_numba.py)
Profile = namedtuple("Profile", ["kind", "nc", "Rg", "rg", "eg", "teeth", "has_pitch", "kappa", "knots", "count",
                                 "coef_x", "coef_y"])
#: the disk centre and the theoretical output angle at one input angle: O_c = (ocx, ocy), φ1/nc
Pose = namedtuple("Pose", ["ocx", "ocy", "out0"])
DiskCurves = namedtuple("DiskCurves", ["lag", "lead", "pin_lag", "pin_lead", "clearance"])
OutputCurves = namedtuple("OutputCurves", ["lag", "lead", "disk_at_lag", "disk_at_lead", "state", "hole_lo",
                                           "hole_hi"])

_c = np.ascontiguousarray


def traces_of(profiles, nc: int) -> tuple[Traces, np.ndarray]:
    """The traced profiles of ``profiles`` (a sequence, per disk a MeasuredProfile or None) as one table.

    Returns ``(traces, rows)``: the padded spline arrays and, per entry, its row (−1 for None). A
    profile that appears twice (the same object) takes one row.
    """
    rows, table = [], []
    if all(p is None for p in profiles):  # no traced disk: the placeholder table of this nc (built once)
        return no_traces(nc), np.full(len(profiles), -1, np.int64)
    for p in profiles:
        if p is None:
            rows.append(-1)
            continue
        if p.nc != nc:
            raise ValueError(f"profile.teeth: {p.nc} teeth, the design has nc = {nc}")
        for k, q in enumerate(table):
            if q is p:
                rows.append(k)
                break
        else:
            rows.append(len(table))
            table.append(p)
    return _table(table, nc), np.asarray(rows, np.int64)


def _table(table: list, nc: int) -> Traces:
    m = max([p.knots.shape[1] for p in table] + [2])
    P = max(len(table), 1)
    knots = np.zeros((P, nc, m))
    knots[:, :, 1:] = 1.0
    count = np.full((P, nc), 2, np.int64)
    coef_x, coef_y = np.zeros((P, nc, m - 1, 4)), np.zeros((P, nc, m - 1, 4))
    for t, p in enumerate(table):
        k = p.knots.shape[1]
        knots[t, :, :k], knots[t, :, k:] = p.knots, p.knots[:, -1:]
        count[t] = p.count
        coef_x[t, :, :k - 1], coef_y[t, :, :k - 1] = p.coef_x, p.coef_y
    return Traces(knots, count, coef_x, coef_y)


@functools.lru_cache(maxsize=64)
def no_traces(nc: int) -> Traces:
    """The placeholder table of a reducer without traced disks (one per nc, shared: the kernels never
    read nor write it)."""
    return _table([], int(nc))


def _disks(Rg, rg, eg, teeth, ea, crank_offset, output_shift, trace) -> Disks:
    shape = np.shape(Rg)
    return Disks(_c(Rg, dtype=float), _c(rg, dtype=float), _c(eg, dtype=float), _c(teeth, dtype=float),
                 _c(ea, dtype=float), _c(crank_offset, dtype=float), _c(output_shift, dtype=float),
                 _c(np.broadcast_to(np.asarray(trace, np.int64), shape)), np.empty(shape), np.empty(shape, np.bool_))


def ideal_output(lead_shape: tuple, disks: int) -> Output:
    """The ideal output's placeholder arrays (the disks rigid with the output)."""
    one, holes = np.zeros(lead_shape + (1,)), np.zeros(lead_shape + (disks, 1))
    return Output(False, one, one, np.empty_like(one), np.empty_like(one), one, holes, holes, holes)


def single_disk_batch(g, idx=slice(None), trace=-1, traces: Traces | None = None) -> Reducer:
    """Reducers ``idx`` of a :class:`engine.geometry.ReducerGeometry` as a batch of one-disk reducers
    with the ideal output (N = 1); ``trace``: the disk's row in ``traces`` (−1: parametric). The one
    record builder's (:func:`assembly_batch`) on the N = 1 geometry (``g.as_assembly()``)."""
    return assembly_batch(g[idx].as_assembly(), slice(None), traces, trace)  # cut first: O(chunk), not O(n)


def assembly_batch(g, idx=slice(None), traces: Traces | None = None, trace=-1) -> Reducer:
    """Assemblies ``idx`` of an :class:`engine.assembly.AssemblyGeometry` as a batch; ``trace`` (N,) or
    (n, N): each disk's row in ``traces`` (−1: parametric)."""
    ring = Ring(_c(g.pin_x_mm[idx]), _c(g.pin_y_mm[idx]), _c(g.pin_radius_mm[idx]), int(g.nc))
    disks = _disks(g.profile_Rg_mm[idx], g.profile_rg_mm[idx], g.profile_eg_mm[idx], g.tooth_angle_rad[idx],
                   g.crank_eccentricity_mm[idx], g.crank_offset_rad[idx], g.output_shift_rad[idx], trace)
    n = ring.x.shape[0]
    if g.has_output:
        wx = _c(g.output_pin_x_mm[idx])
        out = Output(True, wx, _c(g.output_pin_y_mm[idx]), np.empty_like(wx), np.empty_like(wx),
                     _c(g.output_pin_radius_mm[idx]), _c(g.hole_x_mm[idx]), _c(g.hole_y_mm[idx]),
                     _c(g.hole_radius_mm[idx]))
    else:
        out = ideal_output((n,), g.disks)
    return Reducer(ring, disks, traces if traces is not None else no_traces(int(g.nc)), out)


def one(batch: Reducer, i: int = 0) -> Reducer:
    """Reducer ``i`` of a batch (numpy views; the Python twin of ``engine.contact_numba.reducer_at``)."""
    r, d, o = batch.ring, batch.disks, batch.output
    return Reducer(Ring(r.x[i], r.y[i], r.r[i], r.nc), Disks(*(a[i] for a in d)), batch.traces,
                   Output(o.has_output, *(a[i] for a in o[1:])))


def disk_curves(disks: int, m: int) -> DiskCurves:
    """Empty per-disk result arrays (N, m)."""
    return DiskCurves(np.empty((disks, m)), np.empty((disks, m)), np.empty((disks, m), np.int64),
                      np.empty((disks, m), np.int64), np.empty((disks, m)))


def output_curves(disks: int, m: int) -> OutputCurves:
    """Empty output result arrays ((m,) and the holes' (N, m))."""
    return OutputCurves(np.empty(m), np.empty(m), np.empty(m, np.int64), np.empty(m, np.int64), np.empty(m, np.int64),
                        np.empty((disks, m)), np.empty((disks, m)))
