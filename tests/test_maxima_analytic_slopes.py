"""The screen's slopes from the foot normal (engine.contact_numba.clearance_gradient) are the clearance's
derivatives, and the bounds built on them stay above the maxima of a dense scan.

engine.maxima_numba.evaluate_point used to take every slope d/dφ1 as a difference quotient (a forward one
for every pin at δ = 0, a central one of two more solves for the lag and lead pins); it now takes them
from the foot's outward normal of the solves already made (∂g/∂φ1 = (∂g/∂δ)/nc − ∇_P g · dO_c/dφ1), and
keeps a quotient only where the foot is not a regular one. Checked here against central differences of
the clearance itself (which the old code's slopes approximate to ~1e-8 / ~1e-5), on reducers with errors
up to three times the thesis zones, pitch error included, and the bounded screen's upper bounds against
0.02° scans.
"""
from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from engine.analysis import input_grid_deg
from engine.batch import evaluate
from engine.contact_numba import clearance, clearance_gradient, disk_profile, prepare, reducer_at
from engine.exact_numba import exact_angle, exact_work
from engine.geometry import Design, Modification
from engine.maxima import maxima
from engine.maxima_numba import N_OBJ, Points, evaluate_point
from engine.profile_numba import nominal_contact_parameter
from engine.records import single_disk_batch
from pipelines.model.sampling import Tolerances, sample_geometry

DESIGN = Design(10, 30.0, 3.0, 1.1)
#: class 1 set 1's 1e-4 recommendation (mm)
REC = (0.002, 0.001, 0.001, 0.012, 0.010, 0.005)
EPS = 1e-6  # rad: central differences of the clearance, error ~EPS²·g''' and ~1e-16·g/EPS
SETTINGS = settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
ARCSEC = math.pi / 180.0 / 3600.0


def _reducers(seed: int, scale: float, n: int, mod=(0.02, 0.03)):
    tol = Tolerances(*(scale * z for z in REC))
    g = sample_geometry(DESIGN, Modification(*mod), tol, seed, count=n)
    return g, single_disk_batch(g, slice(0, g.n))


def _g(prof, px, py, r, ea, phi1, delta):
    """The clearance at input φ1 and output φ1/nc + δ (the foot from the nominal start)."""
    guess = nominal_contact_parameter(px, py, phi1, prof.nc) - prof.nc * delta
    return clearance(prof, px, py, r, ea * math.cos(phi1), ea * math.sin(phi1), phi1 / prof.nc + delta, guess)[0]


def _central(prof, px, py, r, ea, phi1, delta):
    return (_g(prof, px, py, r, ea, phi1 + EPS, delta) - _g(prof, px, py, r, ea, phi1 - EPS, delta)) / (2 * EPS)


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1), scale=st.sampled_from([1.0, 3.0]),
       angles=st.lists(st.floats(0.0, 2 * math.pi), min_size=4, max_size=4))
def test_analytic_slopes__equal_central_differences_of_the_clearance(seed, scale, angles):
    g, batch = _reducers(seed, scale, 3)
    regular = total = 0
    for i in range(g.n):
        red = reducer_at(batch, i)
        prepare(red)
        prof, ring, ea = disk_profile(red, 0), red.ring, red.disks.ea[0]
        npins = ring.x.shape[0]
        work = exact_work(npins)
        m = len(angles)
        pt = Points(np.array(angles), np.empty((m, N_OBJ)), np.empty((m, N_OBJ)), np.empty((m, N_OBJ), np.int64),
                    np.empty((m, npins)), np.empty((m, npins)), np.empty((m, npins), np.int64))
        for c, phi1 in enumerate(angles):
            evaluate_point(prof, ring, ea, work, pt, c)
            # every pin's clearance slope at δ = 0
            for j in range(npins):
                want = _central(prof, ring.x[j], ring.y[j], ring.r[j], ea, phi1, 0.0)
                assert abs(pt.dg[c, j] - want) <= 2e-5 * (1.0 + abs(want)), (i, phi1, j)
                ocx, ocy = ea * math.cos(phi1), ea * math.sin(phi1)
                guess = nominal_contact_parameter(ring.x[j], ring.y[j], phi1, prof.nc)
                gg, phi, k, dg = clearance(prof, ring.x[j], ring.y[j], ring.r[j], ocx, ocy, phi1 / prof.nc, guess)
                regular += clearance_gradient(prof, ring.x[j], ring.y[j], ring.r[j], ocx, ocy, phi1 / prof.nc, phi, k,
                                              gg, dg)[2]
                total += 1
            if not math.isfinite(pt.val[c, 0]):
                continue
            # the lag's slope dδ−/dφ1 = −(∂g/∂φ1)/(∂g/∂δ) of the lag pin: against the implicit function's
            # own difference quotient, the lag at φ1 ± ε (an independent path: two more exact solves)
            w2 = exact_work(npins)
            lp = exact_angle(prof, ring, ea, phi1 + 1e-6, w2, False)
            lm = exact_angle(prof, ring, ea, phi1 - 1e-6, w2, False)
            if lp[2] == lm[2] and lp[3] == lm[3] and pt.br[c, 2] >= 0:  # one branch on both sides
                d_lag = (lp[0] - lm[0]) / 2e-6
                d_lead = (lp[1] - lm[1]) / 2e-6
                assert abs(pt.der[c, 0] - d_lag) <= 1e-4 * (abs(d_lag) + 1e-3), (i, phi1)
                assert abs(pt.der[c, 2] - (d_lead - d_lag)) <= 1e-4 * (abs(d_lead - d_lag) + 1e-3), (i, phi1)
    assert regular >= 0.75 * total  # most feet are regular ones (the rest keep a quotient): the analytic path is tested


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1), scale=st.sampled_from([1.0, 2.2, 3.0]),
       mod=st.sampled_from([(0.02, 0.03), (0.042, 0.05), (0.0, 0.009)]))
def test_screen_bounds__stay_above_a_dense_scan(seed, scale, mod):
    """The bounded 15° screen (the first stage of every exact decision) and the full refinement give
    upper bounds at least the maxima of a 0.02° scan (18 001 angles) on every reducer."""
    g, _ = _reducers(seed, scale, 4, mod)
    dense = evaluate(g, input_grid_deg(0.0, 360.0, 0.02))
    for screen in (maxima(g, 0.0, 360.0, grid_step_deg=15.0, ke_limit_arcsec=1e-3, backlash_limit_arcsec=1e6,
                          refine=False),
                   maxima(g, 0.0, 360.0)):
        ub_ke = np.asarray(screen["max_ke_bound_arcsec"])
        ub_bl = np.asarray(screen["max_backlash_bound_arcsec"])
        lb_g = np.asarray(screen["min_clearance_bound_mm"])
        ok = ~np.asarray(dense["is_interfering"], bool)
        assert np.all(ub_ke[ok] >= np.asarray(dense["max_ke_arcsec"])[ok] - 1e-6)
        assert np.all(ub_bl[ok] >= np.asarray(dense["max_backlash_arcsec"])[ok] - 1e-6)
        assert np.all(lb_g <= np.asarray(dense["min_clearance_mm"]) + 1e-12)
