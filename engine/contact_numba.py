"""The one primitive that takes a disk's profile, and the records' accessors inside the kernels.

Where a parametric profile (engine/profile_numba.py: the trochoid's parallel curve, teeth turned by
their pitch angles) and a traced one (engine/spline_numba.py: per-tooth splines) really differ, the
solvers call one function here with the disk's :class:`engine.records.Profile`; its ``kind`` is the
only place a kernel learns which profile it holds:

- :func:`clearance` — a pin's clearance to the profile, its foot, tooth and dclearance/dδ;
  :func:`clearance_gradient` — beside it, the gradient of that clearance with respect to the pin centre
  (the foot's outward normal in the fixed frame), for analytic slopes d/dφ1 (engine/maxima_numba.py);
- :func:`tooth_turn` and :func:`facing_point` — TPDPM's discrete profile point (the tooth's rotation,
  the point at trochoid parameter φ); :func:`searches_across_valleys` — whether TPDPM's descent also
  searches the tooth across a near valley (the parametric method's; a traced disk's discrete points
  are taken on its splines without it, as engine/measured_numba.py did);
- :func:`follows_foot` — whether a 1-D root search moves the foot's start with the disk (−nc·Δδ);
  the parametric profile restarts from the previous foot;
- :func:`uses_contact_newton` — the exact solver's first root of a pin by the joint Newton on the
  trochoid's contact equations (parametric), or by the bracketed 1-D search alone (traced);
- :func:`profile_curvature` — the disk profile's signed curvature at a foot (the loaded analysis's
  Hertz contact, engine/loaded_numba.py);
- the curvature bound of the exact solver (:func:`prepare_disks`): the trochoid's largest curvature,
  × CURVATURE_MARGIN for a traced disk (the nominal trochoid stands in for the trace).

Every other step — the exact solver, TPDPM, the combination of disks, the batch loop and the
refinements — is written once, for every reducer (docs/ARCHITECTURE.md).
"""
import math

from .accelerate import njit
from .profile_numba import TWO_PI, pin_clearance, profile_point, tooth_of, trochoid
from .records import PARAMETRIC, TRACED, Disks, Output, Profile, Reducer, Ring
from .spline_numba import spline_clearance, spline_point, spline_profile_point

#: a returned clearance is the regular foot's when the foot's g and dg/dδ, recomputed, agree to this
#: (relative; parametric: bit for bit in practice, traced: the foot's local u is re-derived from φ)
REGULAR_FOOT_RTOL = 1e-12

#: margin on the nominal trochoid curvature in the exact solver's bound, for a traced disk
CURVATURE_MARGIN = 1.25


@njit
def max_trochoid_curvature(Rg, eg, nc):
    """Largest |curvature| (1/mm) of the pin-centre trochoid; it peaks at the valley or the tip."""
    kmax = 0.0
    for i in range(65):
        _, _, dx, dy, ddx, ddy = trochoid(math.pi * i / 64.0, Rg, eg, nc)
        kmax = max(kmax, abs(dx * ddy - dy * ddx) / math.hypot(dx, dy) ** 3)
    return kmax


@njit
def prepare_disks(disks, nc):
    """Fill each disk's curvature bound ``kappa`` and pitch-error flag ``has_pitch`` (in place)."""
    for d in range(disks.Rg.shape[0]):
        kappa = max_trochoid_curvature(disks.Rg[d], disks.eg[d], nc)
        if disks.trace[d] >= 0:
            kappa = kappa * CURVATURE_MARGIN
        disks.kappa[d] = kappa
        disks.has_pitch[d] = False
        for k in range(disks.teeth.shape[1]):
            if disks.teeth[d, k] != disks.teeth[d, 0]:
                disks.has_pitch[d] = True


@njit
def output_polar(output):
    """Fill the output pins' polar form ``w_len, w_arg`` from ``wx, wy`` (in place)."""
    for k in range(output.wx.shape[0]):
        output.w_len[k], output.w_arg[k] = math.hypot(output.wx[k], output.wy[k]), math.atan2(output.wy[k],
                                                                                                 output.wx[k])


@njit
def prepare(reducer):
    """:func:`prepare_disks` and :func:`output_polar` of one reducer."""
    prepare_disks(reducer.disks, reducer.ring.nc)
    output_polar(reducer.output)


@njit
def reducer_at(batch, r):
    """Reducer ``r`` of a batch (every array but the traces' cut along its leading reducer axis)."""
    g, d, o = batch.ring, batch.disks, batch.output
    return Reducer(Ring(g.x[r], g.y[r], g.r[r], g.nc),
                   Disks(d.Rg[r], d.rg[r], d.eg[r], d.teeth[r], d.ea[r], d.crank_offset[r], d.output_shift[r],
                         d.trace[r], d.kappa[r], d.has_pitch[r]),
                   batch.traces,
                   Output(o.has_output, o.wx[r], o.wy[r], o.w_len[r], o.w_arg[r], o.wr[r], o.hx[r], o.hy[r], o.hr[r]))


@njit
def disk_profile(reducer, d):
    """Disk ``d``'s :class:`engine.records.Profile` (after :func:`prepare`)."""
    disks, traces = reducer.disks, reducer.traces
    t = disks.trace[d]
    kind = TRACED if t >= 0 else PARAMETRIC
    row = max(t, 0)
    return Profile(kind, reducer.ring.nc, disks.Rg[d], disks.rg[d], disks.eg[d], disks.teeth[d], disks.has_pitch[d],
                   disks.kappa[d], traces.knots[row], traces.count[row], traces.coef_x[row], traces.coef_y[row])


@njit
def clearance(prof, px, py, r, ocx, ocy, output_angle, phi_guess):
    """Clearance (mm) of the pin (centre P, radius r) to the profile with the disk centre at O_c and the
    disk at ``output_angle``: (clearance, φ of the foot, tooth k, dclearance/dδ)."""
    if prof.kind == TRACED:
        g, phi, dg = spline_clearance(prof, px, py, r, ocx, ocy, output_angle, phi_guess)
        return g, phi, tooth_of(phi, prof.nc), dg
    return pin_clearance(prof, px, py, r, ocx, ocy, output_angle, phi_guess)


@njit
def clearance_gradient(prof, px, py, r, ocx, ocy, output_angle, phi, k, g, dg):
    """∇_P g: the gradient (mm/mm, fixed frame) of a pin's clearance with respect to its centre P, from
    what :func:`clearance` returned at this pose (foot φ, tooth k, clearance g, dg/dδ).

    At a regular foot the envelope theorem gives dg = n·dc, n the foot's outward normal in the disk
    frame and c = Rot(a)(P − O_c) the pin centre there (a the disk angle less the tooth's turn), so
    ∇_P g = Rot(a)ᵀ n and ∇_{O_c} g = −∇_P g: with dg/dδ this is every first derivative of the
    clearance (e.g. ∂g/∂φ1 at fixed δ = (dg/dδ)/nc − ∇_P g · dO_c/dφ1) from the one solve.
    Returns (gx, gy, ok). ok is False where the clearance was not taken at a regular foot of tooth k at
    φ (a tooth's end, the valley between two turned teeth, a neighbouring tooth's arc): recognised by the
    regular foot's g and dg/dδ, recomputed here from φ, not agreeing with the returned ones to
    REGULAR_FOOT_RTOL; the caller then keeps its difference quotient."""
    if prof.kind == TRACED:
        q = math.floor(phi / TWO_PI)
        kk = int(q) % prof.nc
        tx, ty, dx, dy, _, _ = spline_point(prof, kk, phi - TWO_PI * q)
        a = output_angle
        off = -r
    else:
        tx, ty, dx, dy, _, _ = trochoid(phi, prof.Rg, prof.eg, prof.nc)
        a = output_angle - prof.teeth[k]
        off = prof.rg - r
    ca, sa = math.cos(a), math.sin(a)
    ux, uy = px - ocx, py - ocy
    cx, cy = ca * ux - sa * uy, sa * ux + ca * uy
    inv = 1.0 / math.hypot(dx, dy)
    nx, ny = -dy * inv, dx * inv
    g2 = (cx - tx) * nx + (cy - ty) * ny + off
    dg2 = -cy * nx + cx * ny
    ok = abs(g2 - g) <= REGULAR_FOOT_RTOL * (1.0 + abs(g)) and abs(dg2 - dg) <= REGULAR_FOOT_RTOL * (1.0 + abs(dg))
    return ca * nx + sa * ny, -sa * nx + ca * ny, ok


@njit(inline="always")
def tooth_turn(prof, phi):
    """(key, angle) of the tooth holding φ: the rotation its discrete points are turned by (none traced)."""
    if prof.kind == TRACED:
        return 0, 0.0
    k = tooth_of(phi, prof.nc)
    return k, prof.teeth[k]


@njit(inline="always")
def facing_point(prof, phi):
    """The profile point at trochoid parameter φ in the tooth's own frame (TPDPM's discrete point)."""
    if prof.kind == TRACED:
        return spline_profile_point(prof, phi)
    return profile_point(phi, prof.Rg, prof.rg, prof.eg, prof.nc)


@njit(inline="always")
def searches_across_valleys(prof):
    """TPDPM also searches the tooth across a near valley (parametric: each flank turned by its tooth)."""
    return prof.kind == PARAMETRIC


@njit(inline="always")
def follows_foot(prof):
    """A 1-D root search moves the foot's start by −nc·Δδ with the disk (traced)."""
    return prof.kind == TRACED


@njit(inline="always")
def uses_contact_newton(prof):
    """The first root of a pin comes from the joint Newton on the trochoid's contact equations."""
    return prof.kind == PARAMETRIC


@njit
def profile_curvature(prof, phi):
    """Signed curvature (1/mm, > 0 convex) of the disk profile at the foot φ of a pin (from
    :func:`clearance`): the parallel curve at rg of the trochoid, κ = κ_T / (1 − rg·κ_T); a traced
    disk's spline curve at φ directly (both parametrised along increasing φ)."""
    if prof.kind == TRACED:
        q = math.floor(phi / TWO_PI)
        _, _, dx, dy, ddx, ddy = spline_point(prof, int(q) % prof.nc, phi - TWO_PI * q)
        return -(dx * ddy - dy * ddx) / math.hypot(dx, dy) ** 3
    _, _, dx, dy, ddx, ddy = trochoid(phi, prof.Rg, prof.eg, prof.nc)
    kt = -(dx * ddy - dy * ddx) / math.hypot(dx, dy) ** 3
    return kt / (1.0 - prof.rg * kt)
