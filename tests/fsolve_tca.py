"""The classic tooth contact analysis (TCA) of the thesis, written plainly: a test oracle.

For every input angle and every pin of the loaded half, scipy.optimize.fsolve on the three
unknowns (φ2, φ, β) — disk rotation, profile parameter, pin-contact angle — from the theoretical
contact (thesis §2.4, Eq. 2.23–2.24); the first contact on each side gives lag and lead. Slow
(about a second per 361 angles); the kernels must agree with it, and ``cyclo bench`` times it.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import fsolve

from engine.geometry import ReducerGeometry


def fsolve_tca(g: ReducerGeometry, input_deg) -> tuple[np.ndarray, np.ndarray]:
    """Lag and lead (rad) of reducer 0 by the classic TCA, one fsolve per pin, side and angle."""
    px, py, pr, Rg, rg, eg, ea, teeth, nc = g.kernel_args(0)
    k_np = (nc + 1) / nc

    def profile(phi):  # point and outward normal, disk frame, with the tooth's pitch rotation
        a, b = phi / nc, phi * k_np
        tx, ty = Rg * np.cos(a) - eg * np.cos(b), -Rg * np.sin(a) + eg * np.sin(b)
        dx, dy = -Rg / nc * np.sin(a) + eg * k_np * np.sin(b), -Rg / nc * np.cos(a) + eg * k_np * np.cos(b)
        L = np.hypot(dx, dy)
        nx, ny = -dy / L, dx / L
        th = teeth[int(np.floor(phi / (2 * np.pi))) % nc]
        c, s = np.cos(th), np.sin(th)
        x, y = tx - rg * nx, ty - rg * ny
        return c * x - s * y, s * x + c * y, c * nx - s * ny, s * nx + c * ny

    lag, lead = [], []
    for phi1 in np.deg2rad(np.asarray(input_deg, dtype=float)):
        ocx, ocy = ea * np.cos(phi1), ea * np.sin(phi1)
        best = {-1: -np.inf, 1: np.inf}
        for i in range(nc + 1):
            psi = np.arctan2(py[i], px[i])
            side = 1 if np.sin(psi - phi1) < 0 else -1  # lag contacts lie ahead of the crank

            def equations(v, i=i):
                phi2, phi, beta = v
                x, y, nx, ny = profile(phi)
                c, s = np.cos(phi2), np.sin(phi2)  # disk turned clockwise by φ2: p = Rot(−φ2)·p_disk + O_c
                fx, fy = c * x + s * y + ocx, -s * x + c * y + ocy
                fnx, fny = c * nx + s * ny, -s * nx + c * ny
                bx, by = np.cos(beta), np.sin(beta)
                return [fx - px[i] - pr[i] * bx, fy - py[i] - pr[i] * by, fnx * by - fny * bx]

            phi0 = -nc * psi - phi1
            x, y, nx, ny = profile(phi0)
            c, s = np.cos(phi1 / nc), np.sin(phi1 / nc)
            beta0 = np.arctan2(-(-s * nx + c * ny), -(c * nx + s * ny))
            sol, _, ok, _ = fsolve(equations, [phi1 / nc, phi0, beta0], full_output=True, xtol=1e-12)
            delta = sol[0] - phi1 / nc
            if ok != 1 or np.sign(delta) != side:
                continue
            best[side] = max(best[side], delta) if side < 0 else min(best[side], delta)
        lag.append(best[-1])
        lead.append(best[1])
    return np.array(lag), np.array(lead)
