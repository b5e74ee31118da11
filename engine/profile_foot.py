"""Where measured points lie on the nominal disk profile: each point's trochoid parameter and its
normal deviation (the foot of the perpendicular on the pin-centre trochoid, less rg). Used by the
trace checks (engine/measured_profile.py) and the registration (engine/registration.py)."""
from __future__ import annotations

import numpy as np

from .geometry import Design, Modification


def _nominal(design: Design, modification: Modification | None):
    modification = modification or Modification()
    return design.Rp + modification.dRp, design.Rrp + modification.dRrp, design.e


def foot_parameters(points_mm: np.ndarray, tooth: int, design: Design, modification=None):
    """Local trochoid parameter u and normal deviation (mm, + outside the disk) of a tooth's points."""
    from .profile_numba import trochoid_foot

    Rg, rg, eg = _nominal(design, modification)
    nc = design.nc
    psi = np.arctan2(points_mm[:, 1], points_mm[:, 0])
    guess = np.unwrap(-nc * psi, period=2.0 * np.pi)
    centre = 2.0 * np.pi * tooth + np.pi
    guess += 2.0 * np.pi * np.round((centre - np.median(guess)) / (2.0 * np.pi))
    u = np.empty(len(points_mm))
    dev = np.empty(len(points_mm))
    for i, (x, y) in enumerate(points_mm):
        phi, d, _, _, _ = trochoid_foot(float(x), float(y), float(guess[i]), Rg, eg, nc)
        u[i] = phi - 2.0 * np.pi * tooth
        dev[i] = d + rg
    return u, dev
