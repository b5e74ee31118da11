"""Exact (Clopper–Pearson) binomial bounds of a failure rate and the claim they support.

A failure rate p is *demonstrated* ≤ Pc at confidence c when the one-sided upper Clopper–Pearson
bound of k failures in n reducers is ≤ Pc: p_U = Beta⁻¹(c; k + 1, n − k) (p_U = 1 when k = n),
the high end of the two-sided interval at level 2c − 1 (one-sided 95 % = two-sided 90 %).
Clopper & Pearson, Biometrika 26 (1934) 404–413.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

# scipy.stats.beta.ppf(q, a, b) is scipy.special.betaincinv(a, b, q) (the same Boost quantile, bit for bit:
# tests/test_queries_reliability_scan.py); scipy.special spares every importer scipy.stats (about 1.3 CPU-s)
from scipy.special import betaincinv


def _check(k: int, n: int) -> None:
    if int(n) != n or n < 1:
        raise ValueError(f"n: must be an integer >= 1, got {n!r}")
    if int(k) != k or not 0 <= k <= n:
        raise ValueError(f"k: must be an integer in 0..n ({n}), got {k!r}")


def _check_level(name: str, c: float) -> None:
    if not 0.0 < c < 1.0:
        raise ValueError(f"{name}: must lie in (0, 1), got {c!r}")


def upper_bound(k: int, n: int, confidence: float = 0.95) -> float:
    """One-sided upper Clopper–Pearson bound of the rate after ``k`` failures in ``n`` trials."""
    _check(k, n)
    _check_level("confidence", confidence)
    if k == n:
        return 1.0
    return float(betaincinv(k + 1, n - k, confidence))


def lower_bound(k: int, n: int, confidence: float = 0.95) -> float:
    """One-sided lower Clopper–Pearson bound (0 when k = 0)."""
    _check(k, n)
    _check_level("confidence", confidence)
    if k == 0:
        return 0.0
    return float(betaincinv(k, n - k + 1, 1.0 - confidence))


def clopper_pearson_interval(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Two-sided Clopper–Pearson interval at ``level`` (each tail (1 − level)/2)."""
    _check_level("level", level)
    one_sided = (1.0 + level) / 2.0
    return lower_bound(k, n, one_sided), upper_bound(k, n, one_sided)


def clopper_pearson_arrays(k, n, level: float = 0.95):
    """:func:`clopper_pearson_interval` of many (k, n) at once (numpy arrays; the same values, one
    vectorised quantile call instead of one per row). Rows with a null k or an n < 1 give NaN."""
    import numpy as np

    _check_level("level", level)
    k = np.asarray(k, dtype=float)
    n = np.asarray(n, dtype=float)
    ok = np.isfinite(k) & np.isfinite(n) & (n >= 1)
    if np.any(ok & ((k < 0) | (k > n) | (k != np.floor(k)) | (n != np.floor(n)))):
        raise ValueError("k, n: every k must be an integer in 0..n and every n an integer >= 1")
    one_sided = (1.0 + level) / 2.0
    lower = np.full(k.shape, np.nan)
    upper = np.full(k.shape, np.nan)
    lo = ok & (k > 0)
    lower[ok & (k == 0)] = 0.0
    lower[lo] = betaincinv(k[lo], n[lo] - k[lo] + 1, 1.0 - one_sided)
    up = ok & (k < n)
    upper[ok & (k == n)] = 1.0
    upper[up] = betaincinv(k[up] + 1, n[up] - k[up], one_sided)
    return lower, upper


def max_allowed_failures(n: int, pc: float, confidence: float = 0.95) -> int:
    """Largest k whose upper bound in ``n`` trials is ≤ ``pc``; −1 when even k = 0 is not enough."""
    _check(0, n)
    if not 0.0 < pc <= 1.0:
        raise ValueError(f"pc: must lie in (0, 1], got {pc!r}")
    if upper_bound(0, n, confidence) > pc:
        return -1
    lo, hi = 0, n
    while lo < hi:  # the bound grows with k: bisect for the last k that passes
        mid = (lo + hi + 1) // 2
        if upper_bound(mid, n, confidence) <= pc:
            lo = mid
        else:
            hi = mid - 1
    return lo


def samples_to_demonstrate(pc: float, k: int = 0, confidence: float = 0.95) -> int:
    """Fewest trials n whose upper bound after ``k`` failures is ≤ ``pc``.

    k = 0 has the closed form n = ⌈ln(1 − c)/ln(1 − pc)⌉ (29 956 for pc = 1e-4 at 95 %, the
    "rule of three" 3/pc); k = 1 needs 47 437.
    """
    if not 0.0 < pc < 1.0:
        raise ValueError(f"pc: must lie in (0, 1), got {pc!r}")
    if int(k) != k or k < 0:
        raise ValueError(f"k: must be an integer >= 0, got {k!r}")
    _check_level("confidence", confidence)
    k = int(k)
    lo = k + 1
    hi = max(lo, int(math.ceil(-math.log(1.0 - confidence) / -math.log1p(-pc))))
    while upper_bound(k, hi, confidence) > pc:
        hi *= 2
    while lo < hi:  # the bound falls with n
        mid = (lo + hi) // 2
        if upper_bound(k, mid, confidence) <= pc:
            hi = mid
        else:
            lo = mid + 1
    return lo


def _fmt_rate(p: float) -> str:
    return "0" if p == 0 else f"{p:.2e}"


@dataclass(frozen=True)
class RateClaim:
    """What ``failures`` in ``n`` reducers show about one failure mode's rate against ``target``.

    ``lower``/``upper`` is the two-sided Clopper–Pearson interval at level 2·confidence − 1, so
    ``upper`` is the one-sided bound at ``confidence``; PASS means upper ≤ target.
    """

    mode: str  # "KE" (counting interference) | "backlash" | any label
    n: int
    failures: int
    estimate: float
    lower: float
    upper: float
    target: float
    confidence: float = 0.95

    @property
    def verdict(self) -> str:
        return "PASS" if self.upper <= self.target else "FAIL"

    @property
    def passed(self) -> bool:
        return self.verdict == "PASS"

    def text(self) -> str:
        """One line, e.g. ``backlash: 8 of 2000 reducers failed (4.00e-03 = 4000 ppm); …: FAIL``."""
        level = f"{100 * (2 * self.confidence - 1):g}"
        sign = "≤" if self.passed else ">"
        return (f"{self.mode}: {self.failures} of {self.n} reducers failed ({_fmt_rate(self.estimate)} = "
                f"{self.estimate * 1e6:.0f} ppm); {level} % interval {_fmt_rate(self.lower)}–{_fmt_rate(self.upper)}, "
                f"{100 * self.confidence:g} % upper bound {_fmt_rate(self.upper)} {sign} target "
                f"{_fmt_rate(self.target)}: {self.verdict}")

    def as_dict(self) -> dict:
        return {"mode": self.mode, "n": self.n, "failures": self.failures, "estimate": self.estimate,
                "lower": self.lower, "upper": self.upper, "target": self.target, "confidence": self.confidence,
                "verdict": self.verdict}


def rate_claim(mode: str, failures: int, n: int, target: float, confidence: float = 0.95) -> RateClaim:
    """The :class:`RateClaim` of ``failures`` in ``n`` against ``target`` at one-sided ``confidence``."""
    _check(failures, n)
    lower, upper = clopper_pearson_interval(failures, n, 2.0 * confidence - 1.0)
    return RateClaim(mode, int(n), int(failures), failures / n, lower, upper, float(target), confidence)
