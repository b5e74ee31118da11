"""An assembly's repair step moves along the failing assemblies' margin gradient per unit weight, as one disk's.

Before, an assembly whose fresh verification failed backed off uniformly (every zone TZ ← TZ_lo + 0.9·(TZ − TZ_lo),
the weight-10 pin radius as much as the cheap zones). Now ``pipelines.jobs.optimize.repair.recommend`` gives the failing
fresh assemblies' margins and their slopes in the zones (``AssemblyMargins``) to the one back-off rule of
``pipelines.jobs.optimize.margin.back_off``.
"""
from __future__ import annotations

import numpy as np

from pipelines.jobs.optimize.config import optimize_config
from pipelines.jobs.optimize.problem import ToleranceProblem
from pipelines.jobs.optimize.repair import MARGIN_BACK_OFF, AssemblyMargins, recommend
from pipelines.settings.config import load_config


def _problem():
    c = optimize_config(load_config(assignments=[
        "optimize.max_failure_rate=0.05", "assembly.disks=2", "sampling.step_deg=30.0", "verify.maxima=\"grid\"",
        "verify.step_deg=30.0", "optimize.max_repairs=1"]))
    return c, ToleranceProblem(c)


def test_assembly_repair_step__moves_along_the_failing_assemblies_margin_gradient_not_uniformly():
    c, p = _problem()
    x = p.upper.copy()  # every zone at its upper bound: the first fresh verification fails
    rec = recommend(p, x, verify=True)
    v0, v1 = rec.verifications[0], rec.verifications[1]
    assert v0.verdict == "FAIL" and rec.steps == 1 and rec.back_off == MARGIN_BACK_OFF
    z0, z1 = np.array(v0.zones), np.array(v1.zones)
    k = len(p.zone_names)
    lo = p.lower[:k]
    assert np.all(z1 <= z0 + 1e-15) and np.any(z1 < z0 - 1e-15)  # the zones only shrink
    # not the uniform rule: that keeps share r = [optimize] repair_factor of every zone's span above its lower
    # bound (less at most one grid step by the rounding down); here some zone keeps another share
    span0 = z0 - lo
    moved = span0 > 0
    share = (z1 - lo)[moved] / span0[moved]
    step = np.array([c.zone_step_mm if c.assembly.registry[n].unit == "mm" else c.zone_step_mm / c.design.e
                     for n in p.zone_names])[moved]
    uniform = (share >= c.repair_factor - step / span0[moved] - 1e-9) & (share <= c.repair_factor + 1e-9)
    assert not uniform.all()
    # the weight-10 pin radius gives up less of its span than the cheapest zone that moved most
    assert share[0] > share.min()
    # the repair is steered by the failing assemblies: at the repaired zones fewer of them fail (redrawn alone)
    ls = AssemblyMargins(p)
    bad = np.unique(np.concatenate(v0.failed))
    x1 = x.copy()
    x1[:k] = z1
    x0 = x.copy()
    x0[:k] = z0

    def failing(xx):
        m = ls._margins(xx, v0.seed, bad)
        m = np.nan_to_num(m, nan=-1.0)
        return int(((m[:, 0] < 0) | (m[:, 1] < 0) | (m[:, 2] < 0)).sum())

    assert failing(x0) > 0 and failing(x1) < failing(x0)
    assert rec.objective_mm < v0.objective_mm and rec.objective_mm == v1.objective_mm
