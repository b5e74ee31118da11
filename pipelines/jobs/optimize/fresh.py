"""Fresh verification of a recommendation: an acceptance-sampling plan on reducers it was not chosen on.

A design picked as the best of many on the same draws is confirmed on a disjoint stream
(DESIGN.md §8): the recommendation's zones and modification are re-sampled with a seed derived
from the optimisation seed, the key VERIFY_STREAM and an *attempt* number (and, for a re-run of a
recorded run, the run id), so every verification of a run (each repair step, each later
``cyclo verify``) gets draws of its own — never the same stream twice, so no verdict is had by
redrawing one stream — and no two runs' re-runs share their draws.

The verdict comes from a declared single sampling plan (n, c) per failure mode
(:meth:`OptimizeConfig.verification_plan`, ``pipelines.jobs.reliability.plan``): a mode is accepted when
at most c of the n fresh reducers fail it (KE counting interference; backlash); the
recommendation passes when both modes are accepted. A design at the LTPD (Pc) passes with
probability ≤ β / max_attempts, one at the AQL (margin·Pc) with probability ≥ 1 − α. Since
B(c; n, LTPD) ≤ β_attempt, accepting is the same as the one-sided Clopper–Pearson bound at
1 − β_attempt being ≤ LTPD, so each mode's claim (estimate, interval) is stated at that level.

Cost: reducers are judged in chunks in index order, and the verification is *curtailed*: it stops
FAIL as soon as a mode has c + 1 failures (failures only accumulate); refined maxima are screened by
proven bounds (``pipelines.jobs.reliability.screened.mode_flags``: a reducer whose bounds decide both
modes is not refined). Flags are those of the fully refined maxima either way.

An assembly config draws fresh assemblies (``pipelines.model.assembly_sampling.sample_assemblies``, the same
seeds) and judges them with ``pipelines.jobs.reliability.assembly_flags.assembly_mode_flags``, on the maxima
``[verify] maxima`` names (refined by default).
"""
from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass

import numpy as np

from engine.geometry import Modification

from ...executor import executor_or_local
from ...model.bounds import RateClaim, rate_claim
from ..reliability.plan import SamplingPlan
from ..reliability.sequential import FIRST_CHUNK, chunk_schedule
from ..reliability.screened import MaximaMethod
from ...model.sampling import Tolerances
from .config import OptimizeConfig

#: SeedSequence spawn key of the verification stream (ASCII "verify")
VERIFY_STREAM = 0x766572696679
#: reducers per verification chunk
CHUNK = 4096


def key_entropy(key: str) -> int:
    """The 256-bit integer of sha256(``key``): a verified recommendation's share of a verification seed."""
    return int.from_bytes(hashlib.sha256(key.encode()).digest(), "big")


def recommendation_key(design, modification, zones: dict) -> str:
    """What a re-run verifies, as canonical text: the design, the modification and the zones (mm)."""
    return json.dumps({"design": [design.nc, design.Rp, design.Rrp, design.e],
                       "modification": [float(modification.dRp), float(modification.dRrp)],
                       "zones": {k: (None if v is None else float(v)) for k, v in sorted(zones.items())}},
                      sort_keys=True, separators=(",", ":"))


def verification_seed(optimize_seed: int, attempt: int = 0, key: str | None = None) -> int:
    """A seed of fresh draws for attempt ``attempt``, of another stream than ``optimize_seed``.

    ``key``: the recommendation verified again (``cyclo verify RUN``, the nightly's verify stage,
    ``--method subset``): :func:`recommendation_key` of its design, modification and zones. Its sha256 joins
    the entropy, so the k-th re-run of two different recommendations draws two different streams even when
    both were optimised with the same seed (before, it depended on the seed and the attempt only, and every
    recommendation's k-th re-run drew the same reducers). It is the content, not the run id, so the same
    seed still gives the same table (a nightly rerun on a fresh lake, local threads or Dask). Without it
    (the optimisation's own attempts) the seed is a function of ``optimize_seed`` and ``attempt`` as before.
    """
    entropy = [int(optimize_seed), VERIFY_STREAM, int(attempt)]
    if key is not None:
        entropy.append(key_entropy(key))
    state = np.random.SeedSequence(entropy).generate_state(1, np.uint32)
    return int(state[0])


@dataclass(frozen=True)
class Verification:
    """A fresh verification: the plan, what ``n`` reducers of stream ``seed`` showed, and the verdict.

    ``n`` is the number of reducers judged: ``plan.n``, or fewer when the verification was curtailed
    (a mode exceeded c, FAIL whatever the rest hold). ``ke``/``backlash`` state each mode's count with
    its estimate and Clopper–Pearson interval (level 1 − 2β_attempt) over those ``n`` reducers.
    """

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
    plan: SamplingPlan | None = None
    zones: tuple = ()  # the judged design's zones, in the config's zone order (each in its error's unit)
    modification: tuple = ()  # (dRp, dRrp) mm
    objective_mm: float = float("nan")  # f = Σ w·TZ of the judged zones
    failed: tuple = ()  # with collect_failed: per mode (KE, backlash) the failing indices of the stream

    @property
    def is_curtailed(self) -> bool:
        return self.plan is not None and self.n < self.plan.n

    def mode_verdict(self, claim: RateClaim) -> str:
        """PASS when the plan accepts the mode: at most c failures in all n reducers."""
        if self.plan is None:
            return claim.verdict
        return "PASS" if not self.is_curtailed and self.plan.accepts(claim.failures) else "FAIL"

    @property
    def passed(self) -> bool:
        return self.mode_verdict(self.ke) == "PASS" and self.mode_verdict(self.backlash) == "PASS"

    @property
    def verdict(self) -> str:
        return "PASS" if self.passed else "FAIL"

    def mode_text(self, claim: RateClaim) -> str:
        """One line per mode: the count against c, the estimate and its interval, the mode's verdict."""
        p = self.plan
        level = f"{100 * (2 * claim.confidence - 1):g}"
        head = (f"{claim.mode}: {claim.failures} of {claim.n:,} fresh reducers failed"
                + (f" (curtailed: c = {p.c} exceeded after {claim.n:,} of {p.n:,})" if self.is_curtailed else
                   f" (accept at most c = {p.c})" if p is not None else ""))
        est = (f"estimate {claim.estimate:.2e}, {level} % Clopper–Pearson interval "
               f"{claim.lower:.2e}–{claim.upper:.2e}")
        return f"{head}; {est}: {self.mode_verdict(claim)}"

    def as_dict(self) -> dict:
        modes = {}
        for name, claim in (("ke", self.ke), ("backlash", self.backlash)):
            modes[name] = claim.as_dict() | {"verdict": self.mode_verdict(claim),
                                             "acceptance_number": None if self.plan is None else self.plan.c}
        return {"seed": self.seed, "attempt": self.attempt, "n": self.n, "n_interfering": self.n_interfering,
                **modes, "method": self.method, "verdict": self.verdict, "seconds": self.seconds,
                "worst_ke_arcsec": self.worst_ke_arcsec, "worst_backlash_arcsec": self.worst_backlash_arcsec,
                "plan": None if self.plan is None else self.plan.as_dict(), "is_curtailed": self.is_curtailed,
                "objective_mm": self.objective_mm}


def verification_method(config: OptimizeConfig, maxima: str | None = None, step_deg: float | None = None) -> MaximaMethod:
    """How the verification obtains maxima: ``maxima`` or ``[verify] maxima``."""
    i = config.input
    return MaximaMethod(maxima or config.verify_maxima, i.start_deg, i.stop_deg,
                        config.verify_step_deg if step_deg is None else step_deg, config.solver)


def fresh_verification(config: OptimizeConfig, tol: Tolerances, mod: Modification, *, attempt: int,
                       samples: int | None = None, how: MaximaMethod | None = None, seed: int | None = None,
                       executor=None, stop_on_fail: bool = True, plan: SamplingPlan | None = None,
                       on_chunk=None, collect_failed: bool = False) -> Verification:
    """Judge fresh reducers of (tol, mod) by the verification plan (``config.verification_plan()``).

    ``samples``: n (default: the plan's; a larger n keeps the LTPD and risks with its own c, a smaller
    one raises ``ValueError``: it cannot demonstrate the claim). ``plan``: a plan to use instead
    (e.g. one of ``config.verification_plan(attempts=...)``). ``stop_on_fail`` (curtailment, on by
    default): stop after the chunk where a mode exceeds c. ``on_chunk(done, n)``: progress.
    ``collect_failed``: keep the failing reducers' indices per mode (the repair's back-off uses them).
    """
    t0 = time.perf_counter()
    plan = plan or config.verification_plan(samples=samples)
    if samples is not None and plan.n != samples:
        raise ValueError(f"samples: {samples} differs from the plan's n = {plan.n}")
    n = plan.n
    how = how or verification_method(config)
    seed = verification_seed(config.seed, attempt) if seed is None else int(seed)
    n_ke = n_bl = n_int = done = 0
    failed_ke, failed_bl = [], []
    worst_ke = worst_bl = float("nan")
    with executor_or_local(executor, config.threads) as ex:
        for start, stop in chunk_schedule(n, FIRST_CHUNK if stop_on_fail else CHUNK, CHUNK):
            if stop_on_fail and max(n_ke, n_bl) > plan.c:
                break
            done = stop
            f = config.reducer.sample_flags(ex, config.design, mod, tol, seed, start, stop - start, how,
                                            config.ke_limit_arcsec, config.backlash_limit_arcsec)
            n_ke += int(f.ke.sum())
            n_bl += int(f.backlash.sum())
            if collect_failed:
                failed_ke.extend((start + np.flatnonzero(f.ke)).tolist())
                failed_bl.extend((start + np.flatnonzero(f.backlash)).tolist())
            n_int += int(f.interfering.sum())
            worst_ke = np.nanmax([worst_ke, f.worst_ke_arcsec]) if not np.isnan(f.worst_ke_arcsec) else worst_ke
            worst_bl = (np.nanmax([worst_bl, f.worst_backlash_arcsec]) if not np.isnan(f.worst_backlash_arcsec)
                        else worst_bl)
            if on_chunk is not None:
                on_chunk(done, n)
    ltpd, conf = plan.ltpd, 1.0 - plan.consumer_risk
    zones = [tol.as_dict()[k] for k in config.zone_names]
    return Verification(seed, attempt, done, n_int, rate_claim("KE", n_ke, done, ltpd, conf),
                        rate_claim("backlash", n_bl, done, ltpd, conf), how.label, time.perf_counter() - t0,
                        float(worst_ke), float(worst_bl), plan, tuple(float(z) for z in zones),
                        (float(mod.dRp), float(mod.dRrp)),
                        float(sum(config.weights[k] * z for k, z in zip(config.zone_names, zones))),
                        (np.array(failed_ke, np.int64), np.array(failed_bl, np.int64)) if collect_failed else ())
