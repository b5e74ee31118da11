"""Random batches of assemblies for the batch and maxima tests (reproducible from a seed)."""
from __future__ import annotations

import numpy as np

from engine.assembly import OutputDesign
from engine.assembly_batch import build_assemblies
from engine.geometry import Design, Modification

DESIGN = Design(10, 30.0, 3.0, 1.1)
MODIFICATION = Modification(0.01, 0.03)
OUTPUT = OutputDesign(8, 18.0, 3.0, 4.11)


def random_assemblies(seed: int, n: int, disks: int, output: bool = True, phase_zone_rad: float = 0.004,
                      scale: float = 1.0):
    """n assemblies of the thesis design with class-1-like zones (× ``scale``) on every error."""
    rng = np.random.default_rng(seed)
    u = lambda tz, shape: rng.uniform(-scale * tz / 2, scale * tz / 2, shape)
    npins, nw = DESIGN.np, OUTPUT.nw
    errors = dict(A_Rrp=u(0.005, (n, npins)), A_Rp=u(0.003, (n, npins)), Re=np.abs(u(0.003, (n, npins))),
                  Re_theta=rng.uniform(0, 2 * np.pi, (n, npins)), D_A=u(0.012, (n, disks)), Fp=u(0.016, (n, disks)),
                  A_A=u(0.004, (n, disks)), crank_phase_error_rad=rng.uniform(-phase_zone_rad / 2, phase_zone_rad / 2,
                                                                             (n, disks)))
    if output:
        errors.update(A_Rw=u(0.004, (n, nw)), A_Tw=u(0.004, (n, nw)), A_rw=u(0.004, (n, nw)),
                      A_Rh=u(0.004, (n, disks, nw)), A_Th=u(0.004, (n, disks, nw)), A_rh=u(0.004, (n, disks, nw)))
    return build_assemblies(DESIGN, MODIFICATION, disks, OUTPUT if output else None, errors, n=n)
