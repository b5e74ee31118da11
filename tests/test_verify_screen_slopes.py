"""The screen's contact-pin slopes from two clearance solves equal the three-solve ones (engine.maxima_numba._dg_dphi).

The bounded screen of every verified reducer needs, at each grid angle, ∂g/∂φ1 at fixed δ (a central
difference) and ∂g/∂δ of the lag and lead pins. ∂g/∂δ is now the mean of the envelope theorem's values at
φ1 ± ε instead of a third solve at φ1; this checks it against that third solve (its naive twin: within 1e-6, the
feet themselves converge to 1e-7 rad), the central
difference bit for bit, and the tooth, on reducers with errors three times the thesis zones.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from engine.contact_numba import clearance, disk_profile, prepare, reducer_at
from engine.exact_numba import exact_work, exact_angle
from engine.geometry import Design, Modification
from engine.maxima_numba import FD_STEP_RAD, _dg_dphi
from engine.profile_numba import nominal_contact_parameter
from engine.records import single_disk_batch
from pipelines.model.sampling import Tolerances, sample_geometry

WIDE = Tolerances(A_Rrp=0.0075, A_Rp=0.0045, Re=0.0045, D_A=0.0366, Fp=0.05, A_A=0.0129)


def _three_solves(prof, px, py, r, ea, phi1, delta):
    """The slopes as computed before: a clearance solve at φ1 − ε, φ1 + ε and φ1 (each from the nominal start)."""
    out = []
    for phi in (phi1 + FD_STEP_RAD, phi1 - FD_STEP_RAD, phi1):
        guess = nominal_contact_parameter(px, py, phi, prof.nc) - prof.nc * delta
        out.append(clearance(prof, px, py, r, ea * math.cos(phi), ea * math.sin(phi), phi / prof.nc + delta, guess))
    (gp, _, _, _), (gm, _, _, _), (_, _, k, dg) = out
    return (gp - gm) / (2.0 * FD_STEP_RAD), dg, k


@pytest.mark.parametrize("seed", [1, 2])
def test_two_solve_slopes__equal_the_three_solve_ones(seed):
    g = sample_geometry(Design(10, 30.0, 3.0, 1.1), Modification(0.02, 0.03), WIDE, seed, count=6)
    batch = single_disk_batch(g, slice(0, g.n))
    checked = 0
    for i in range(g.n):
        red = reducer_at(batch, i)
        prepare(red)
        prof, ring, ea = disk_profile(red, 0), red.ring, red.disks.ea[0]
        work = exact_work(ring.x.shape[0])
        for phi1 in np.deg2rad(np.arange(0.0, 360.0, 7.5)):
            lag, lead, pin_lag, pin_lead, _ = exact_angle(prof, ring, ea, phi1, work, False)
            if math.isnan(lag) or math.isnan(lead):
                continue
            phi_m, phi_p = phi1 - FD_STEP_RAD, phi1 + FD_STEP_RAD
            fd = (phi_m, phi_p, ea * math.cos(phi_m), ea * math.sin(phi_m), ea * math.cos(phi_p), ea * math.sin(phi_p))
            for pin, delta in ((pin_lag - 1, lag), (pin_lead - 1, lead)):
                px, py, r = ring.x[pin], ring.y[pin], ring.r[pin]
                gphi, dg, k = _dg_dphi(prof, px, py, r, fd, delta)
                gphi3, dg3, k3 = _three_solves(prof, px, py, r, ea, phi1, delta)
                assert gphi == gphi3  # the same two solves, bit for bit
                assert abs(dg - dg3) <= 1e-6 * abs(dg3)  # the feet converge to FOOT_TOL 1e-7 rad: dg carries ~1e-7 either way
                assert k == k3 or k == -1  # -1 only where ±ε face two teeth (no branch: the larger bound)
                checked += 1
    assert checked > 200
