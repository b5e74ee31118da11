"""A Monte Carlo of the loaded analysis over a config's tolerance zones (docs/loaded.md): per reducer the
loaded summary, and the rates P(LM > limit), P(K < limit), P(p0 > allowable) with 95 % Clopper–Pearson
intervals. The reducers are the config's common-random-number draws (``pipelines.model.sampling``), so the same
seed gives the same table. A library function; the lake run of the same summaries is ``cyclo evaluate`` with
``[loaded]`` (``pipelines.jobs.evaluate``, rates: ``queries/loaded_reliability.sql``).
"""
from __future__ import annotations

import numpy as np

from engine.loaded import LoadedSpec, loaded_summaries
from engine.records import single_disk_batch

from ..model.bounds import clopper_pearson_interval
from ..model.sampling import sample_geometry

SUMMARY_KEYS = ("max_lost_motion_arcmin", "min_rigidity_Nm_per_arcmin", "max_hertz_pressure_MPa",
                "max_contact_force_N", "min_loaded_pins", "is_preloaded", "preload_N", "n_unsolved_angles")


def loaded_monte_carlo(config, spec: LoadedSpec, samples: int, seed: int, input_deg) -> dict[str, np.ndarray]:
    """Per reducer (samples 0..samples−1 of ``seed``) the loaded summary over ``input_deg`` (grid maxima):
    :func:`engine.loaded.loaded_summaries`, one compiled loop over the reducers."""
    design, mod, tol = config.design.engine(), config.modification.engine(), config.tolerances.engine()
    g = sample_geometry(design, mod, tol, seed, 0, samples)
    out = loaded_summaries(single_disk_batch(g), input_deg, spec, design.Rp)
    return {k: out[k] for k in SUMMARY_KEYS}


def loaded_rates(table: dict, *, lost_motion_arcmin=None, min_rigidity_Nm_per_arcmin=None,
                 allowable_hertz_MPa=None, level: float = 0.95) -> dict:
    """Failures per loaded mode (an unsolved reducer fails every mode) with the Clopper–Pearson interval."""
    n = int(table["max_lost_motion_arcmin"].size)
    unsolved = table["n_unsolved_angles"] > 0
    modes = {}
    for name, key, limit, worse in (("lost_motion", "max_lost_motion_arcmin", lost_motion_arcmin, np.greater),
                                    ("rigidity", "min_rigidity_Nm_per_arcmin", min_rigidity_Nm_per_arcmin, np.less),
                                    ("hertz", "max_hertz_pressure_MPa", allowable_hertz_MPa, np.greater)):
        if limit is None:
            continue
        fail = unsolved | worse(np.nan_to_num(table[key], nan=np.inf if worse is np.greater else -np.inf), limit)
        k = int(fail.sum())
        lo, hi = clopper_pearson_interval(k, n, level)
        modes[name] = {"limit": limit, "failures": k, "n": n, "rate": k / n, "ci_low": lo, "ci_high": hi,
                       "level": level}
    return modes
