"""Fresh verification of a recommendation: does it meet Pc on reducers it was not chosen on?

A design picked as the best of many on the same draws is confirmed on a disjoint stream
(DESIGN.md §8): the recommendation's zones and modification are re-sampled with a seed derived
from the optimisation seed, the key VERIFY_STREAM and an *attempt* number, so every verification
of a run (each repair step, each later ``cyclo verify``) gets draws of its own. By default
N = ``samples_to_demonstrate(Pc)`` reducers (29 956 for 1e-4) with refined maxima (the thesis's
grid is an option). Verdict per mode: PASS when the one-sided Clopper–Pearson upper bound of the
failure rate is ≤ Pc (``pipelines.reliability.bounds.rate_claim``); the recommendation passes when
both modes pass. ``pipelines.optimize.verify`` records one as a ``verify`` run.

An assembly config draws fresh assemblies (``pipelines.assembly_sampling.sample_assemblies``, the same
seeds) and judges them with ``pipelines.reliability.assembly_flags.assembly_mode_flags``, on the maxima
``[verify] maxima`` names (refined by default).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from engine.geometry import Modification

from ..executor import executor_or_local
from ..assembly_sampling import sample_assemblies
from ..reliability.assembly_flags import assembly_mode_flags
from ..reliability.bounds import RateClaim, max_allowed_failures, rate_claim
from ..reliability.sequential import FIRST_CHUNK, chunk_schedule
from ..reliability.screened import MaximaMethod, mode_flags
from ..sampling import Tolerances
from .config import OptimizeConfig

#: SeedSequence spawn key of the verification stream (ASCII "verify")
VERIFY_STREAM = 0x766572696679
#: reducers per verification chunk
CHUNK = 4096


def verification_seed(optimize_seed: int, attempt: int = 0) -> int:
    """A seed of fresh draws for attempt ``attempt``, of another stream than ``optimize_seed``."""
    state = np.random.SeedSequence([int(optimize_seed), VERIFY_STREAM, int(attempt)]).generate_state(1, np.uint32)
    return int(state[0])


@dataclass(frozen=True)
class Verification:
    """A fresh verification: n reducers of stream ``seed``, per-mode claims against Pc."""

    seed: int
    attempt: int
    n: int
    n_interfering: int
    ke: RateClaim
    backlash: RateClaim
    method: str
    seconds: float
    worst_ke_arcsec: float
    worst_backlash_arcsec: float

    @property
    def passed(self) -> bool:
        return self.ke.passed and self.backlash.passed

    @property
    def verdict(self) -> str:
        return "PASS" if self.passed else "FAIL"

    def as_dict(self) -> dict:
        return {"seed": self.seed, "attempt": self.attempt, "n": self.n, "n_interfering": self.n_interfering,
                "ke": self.ke.as_dict(), "backlash": self.backlash.as_dict(), "method": self.method,
                "verdict": self.verdict, "seconds": self.seconds, "worst_ke_arcsec": self.worst_ke_arcsec,
                "worst_backlash_arcsec": self.worst_backlash_arcsec}


def verification_method(config: OptimizeConfig, maxima: str | None = None, step_deg: float | None = None) -> MaximaMethod:
    """How the verification obtains maxima: ``maxima`` or ``[verify] maxima``."""
    i = config.input
    return MaximaMethod(maxima or config.verify_maxima, i.start_deg, i.stop_deg,
                        config.verify_step_deg if step_deg is None else step_deg, config.solver)


def fresh_verification(config: OptimizeConfig, tol: Tolerances, mod: Modification, *, attempt: int,
                       samples: int | None = None, how: MaximaMethod | None = None, seed: int | None = None,
                       executor=None, stop_on_fail: bool = False) -> Verification:
    """Count failures of ``samples`` (default ``config.verify_samples``) fresh reducers of (tol, mod).

    ``stop_on_fail``: stop after the chunk where a mode exceeds the failures n allows (the verdict is
    FAIL whatever the rest hold); the claims are then those of the reducers evaluated (their upper
    bound exceeds the full n's, so they FAIL too).
    """
    t0 = time.perf_counter()
    n = int(config.verify_samples if samples is None else samples)
    how = how or verification_method(config)
    seed = verification_seed(config.seed, attempt) if seed is None else int(seed)
    allowed = max_allowed_failures(n, config.max_failure_rate, config.confidence)
    n_ke = n_bl = n_int = done = 0
    worst_ke = worst_bl = float("nan")
    with executor_or_local(executor, config.threads) as ex:
        for start, stop in chunk_schedule(n, FIRST_CHUNK if stop_on_fail else CHUNK, CHUNK):
            if stop_on_fail and max(n_ke, n_bl) > allowed:
                break
            done = stop
            if config.assembly is None:
                g = ex.sample_geometry(config.design, mod, tol, seed, start, stop - start)
                f = mode_flags(ex, g, how, config.ke_limit_arcsec, config.backlash_limit_arcsec)
            else:
                a = config.assembly
                g = sample_assemblies(config.design, mod, a.disks, a.output(), a.zones(tol), seed, start, stop - start)
                f = assembly_mode_flags(ex, g, how, config.ke_limit_arcsec, config.backlash_limit_arcsec)
            n_ke += int(f.ke.sum())
            n_bl += int(f.backlash.sum())
            n_int += int(f.interfering.sum())
            worst_ke = np.nanmax([worst_ke, f.worst_ke_arcsec]) if not np.isnan(f.worst_ke_arcsec) else worst_ke
            worst_bl = (np.nanmax([worst_bl, f.worst_backlash_arcsec]) if not np.isnan(f.worst_backlash_arcsec)
                        else worst_bl)
    pc, conf = config.max_failure_rate, config.confidence
    return Verification(seed, attempt, done, n_int, rate_claim("KE", n_ke, done, pc, conf),
                        rate_claim("backlash", n_bl, done, pc, conf), how.label, time.perf_counter() - t0,
                        float(worst_ke), float(worst_bl))


