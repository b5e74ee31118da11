"""An independent, slow implementation of the loaded model (docs/loaded.md), from the equations.

Plain numpy + scipy: the pin-centre trochoid written out, each pin's foot by a dense scan and
``brentq`` on the foot condition, the clearance's derivative dc/dδ by central differences, Johnson's
eq. 4.45 inverted by ``brentq``, and the torque balance Σ F_i·dc_i/dδ = T solved by ``brentq`` on the
output rotation. It never calls the engine's kernels; it reads only the geometry arrays.
Ideal output, parametric disks without pitch error (each disk at crank φ1 + offset, output shift).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq


def trochoid(phi, Rg, eg, nc):
    k = (nc + 1.0) / nc
    x = Rg * np.cos(phi / nc) - eg * np.cos(phi * k)
    y = -Rg * np.sin(phi / nc) + eg * np.sin(phi * k)
    dx = -Rg / nc * np.sin(phi / nc) + eg * k * np.sin(phi * k)
    dy = -Rg / nc * np.cos(phi / nc) + eg * k * np.cos(phi * k)
    ddx = -Rg / nc ** 2 * np.cos(phi / nc) + eg * k * k * np.cos(phi * k)
    ddy = Rg / nc ** 2 * np.sin(phi / nc) - eg * k * k * np.sin(phi * k)
    return x, y, dx, dy, ddx, ddy


class Disk:
    def __init__(self, Rg, rg, eg, nc, ea, crank_offset=0.0, output_shift=0.0):
        self.Rg, self.rg, self.eg, self.nc, self.ea = Rg, rg, eg, nc, ea
        self.crank_offset, self.output_shift = crank_offset, output_shift

    def foot(self, c, phi0):
        """(φ foot, signed distance of c to the trochoid, positive outside the disk)."""
        Rg, eg, nc = self.Rg, self.eg, self.nc
        grid = phi0 + np.linspace(-2.5, 2.5, 4001)
        x, y, *_ = trochoid(grid, Rg, eg, nc)
        i = int(np.argmin((c[0] - x) ** 2 + (c[1] - y) ** 2))

        def f(p):
            tx, ty, dx, dy, _, _ = trochoid(p, Rg, eg, nc)
            return (c[0] - tx) * dx + (c[1] - ty) * dy

        h = grid[1] - grid[0]
        a, b = grid[i] - h, grid[i] + h
        phi = brentq(f, a, b, xtol=1e-15, rtol=4 * np.finfo(float).eps) if f(a) * f(b) < 0 else grid[i]
        tx, ty, dx, dy, _, _ = trochoid(phi, Rg, eg, nc)
        L = math.hypot(dx, dy)
        return phi, ((c[0] - tx) * (-dy) + (c[1] - ty) * dx) / L

    def clearance(self, P, r, phi1, x):
        """(clearance mm, foot φ) of the pin (centre P, radius r) with the disk at its coordinate x."""
        phi_d = phi1 + self.crank_offset
        oc = self.ea * np.array([math.cos(phi_d), math.sin(phi_d)])
        ang = phi_d / self.nc + x
        u = np.asarray(P) - oc
        c = np.array([math.cos(ang) * u[0] - math.sin(ang) * u[1], math.sin(ang) * u[0] + math.cos(ang) * u[1]])
        phi0 = -self.nc * math.atan2(P[1], P[0]) - phi_d
        phi, d = self.foot(c, phi0)
        return d + self.rg - r, phi

    def curvature(self, phi):
        """Signed curvature of the disk profile (parallel curve at rg inside the trochoid), convex > 0."""
        _, _, dx, dy, ddx, ddy = trochoid(phi, self.Rg, self.eg, self.nc)
        rho_t = math.hypot(dx, dy) ** 3 / -(dx * ddy - dy * ddx)
        return 1.0 / (rho_t - self.rg)


def johnson(w, R, R1, R2, c1, c2, L):
    if w <= 0:
        return 0.0
    E = 1.0 / (math.pi * (c1 + c2))

    def approach(P):
        a = math.sqrt(4 * P * R / (math.pi * E))
        return P * (c1 * (2 * math.log(4 * R1 / a) - 1) + c2 * (2 * math.log(4 * R2 / a) - 1)) - w

    return L * brentq(approach, 1e-14, 1e5, xtol=1e-16, rtol=1e-15)


def palmgren(w, L):
    return (w * L ** 0.8 / 3.84e-5) ** (1 / 0.9) if w > 0 else 0.0


class Model:
    """Pins (x, y, r per pin), disks, law settings; torque in N·mm, rotations rad."""

    def __init__(self, px, py, pr, disks, L, E_pin=206000.0, nu_pin=0.3, E_disk=206000.0, nu_disk=0.3,
                 law="johnson", cap=30.0):
        self.px, self.py, self.pr, self.disks = px, py, pr, disks
        self.L, self.law, self.cap = L, law, cap
        self.c1 = (1 - nu_pin ** 2) / (math.pi * E_pin)
        self.c2 = (1 - nu_disk ** 2) / (math.pi * E_disk)
        self.E = 1.0 / (math.pi * (self.c1 + self.c2))

    def pin_state(self, disk, j, phi1, x, h=1e-7):
        P, r = (self.px[j], self.py[j]), self.pr[j]
        g, phi = disk.clearance(P, r, phi1, x)
        arm = (disk.clearance(P, r, phi1, x + h)[0] - disk.clearance(P, r, phi1, x - h)[0]) / (2 * h)
        if g >= 0:
            return 0.0, arm, 0.0, g
        kappa = disk.curvature(phi)
        R = 1.0 / (1.0 / r + kappa)
        R2 = min(1.0 / abs(kappa), self.cap)
        F = johnson(-g, R, min(r, self.cap), R2, self.c1, self.c2, self.L) if self.law == "johnson" else \
            palmgren(-g, self.L)
        p0 = math.sqrt(F / self.L * self.E / (math.pi * R))
        return F, arm, p0, g

    def torque(self, phi1, y):
        total = 0.0
        for disk in self.disks:
            x = y - disk.output_shift
            for j in range(len(self.px)):
                F, arm, _, _ = self.pin_state(disk, j, phi1, x)
                total += F * arm
        return total

    def rotation(self, phi1, T, span=5e-4):
        """Output rotation (rad) at torque T (N·mm); T = 0 only for a preloaded reducer."""
        def f(y):
            return self.torque(phi1, y) - T

        while f(-span) <= 0 or f(span) >= 0:  # τ decreases with y
            span *= 2
        return brentq(f, -span, span, xtol=1e-15, rtol=4 * np.finfo(float).eps)

    def forces(self, phi1, y):
        """(forces (N, np), p0 (N, np)) at output rotation y."""
        F = np.zeros((len(self.disks), len(self.px)))
        p = np.zeros_like(F)
        for d, disk in enumerate(self.disks):
            for j in range(len(self.px)):
                F[d, j], _, p[d, j], _ = self.pin_state(disk, j, phi1, y - disk.output_shift)
        return F, p


def model_of_geometry(g, i=0, L=10.0, law="johnson", cap=None):
    """The naive model of reducer ``i`` of an engine.geometry.ReducerGeometry (no pitch error)."""
    assert np.all(g.tooth_angle_rad[i] == 0.0)
    disk = Disk(g.profile_Rg_mm[i], g.profile_rg_mm[i], g.profile_eg_mm[i], g.nc, g.crank_eccentricity_mm[i])
    return Model(g.pin_x_mm[i], g.pin_y_mm[i], g.pin_radius_mm[i], [disk], L, law=law,
                 cap=g.profile_Rg_mm[i] if cap is None else cap)
