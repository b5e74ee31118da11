"""Sequential feasibility decision of one design point with two failure modes.

The full pass evaluates all N common-random-number reducers and calls the point feasible when the
one-sided Clopper–Pearson upper bound of each mode's failure rate (KE counting interference;
backlash) is ≤ Pc, i.e. when each mode has at most K = ``max_allowed_failures(N, Pc)`` failures.
Fed the reducers in index order, the decision is often known before the end:

- INFEASIBLE as soon as a mode has K + 1 failures: failures only accumulate, so no later reducer
  can bring the full pass's count back to K (K = −1: N cannot demonstrate Pc at all);
- FEASIBLE once every reducer is accounted for, either evaluated or proven by the caller's
  *screen* (a sound bound) not to fail in either mode;
- UNDECIDED otherwise.

Both give the full pass's decision exactly, whatever the draws. Chunks start small and double
(most infeasible points fail within the first few dozen reducers).
"""
from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from ...model.bounds import max_allowed_failures, upper_bound

FEASIBLE, INFEASIBLE, UNDECIDED = "FEASIBLE", "INFEASIBLE", "UNDECIDED"
MODES = ("KE", "backlash")
#: first chunk and largest chunk of the schedule (reducers)
FIRST_CHUNK = 32
MAX_CHUNK = 4096

EvaluateIndices = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
Screen = Callable[[np.ndarray], np.ndarray]


def chunk_schedule(n_total: int, first: int = FIRST_CHUNK, largest: int = MAX_CHUNK) -> Iterator[tuple[int, int]]:
    """(start, stop) of consecutive chunks covering 0..n_total: ``first``, doubling up to ``largest``."""
    if first < 1 or largest < first:
        raise ValueError(f"chunks: need 1 <= first <= largest, got first={first}, largest={largest}")
    start, size = 0, int(first)
    while start < n_total:
        stop = min(n_total, start + size)
        yield start, stop
        start, size = stop, min(2 * size, int(largest))


@dataclass(frozen=True)
class SequentialRecord:
    """The decision at one design point and what it cost.

    ``n_evaluated`` reducers were solved, ``n_screened`` proven safe by the screen, ``n_seen`` =
    both (the prefix of the index order accounted for). ``*_failures`` count the seen reducers;
    ``*_bound`` is upper_bound(failures, N): the full pass's bound when the pass is complete, a
    value the full pass's bound cannot fall below when it stopped early.
    """

    decision: str
    n_total: int
    allowed_failures: int
    pc: float
    confidence: float
    n_seen: int
    n_evaluated: int
    n_screened: int
    ke_failures: int
    backlash_failures: int
    ke_bound: float
    backlash_bound: float
    failed_indices: tuple[int, ...]
    seconds: float = 0.0

    @property
    def is_feasible(self) -> bool:
        return self.decision == FEASIBLE

    @property
    def is_complete(self) -> bool:
        return self.n_seen == self.n_total

    @property
    def reducers_saved(self) -> int:
        """Reducers the full pass solves and this one did not."""
        return self.n_total - self.n_evaluated

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__} | {"reducers_saved": self.reducers_saved}


@dataclass
class SequentialPass:
    """Incremental decision: :meth:`feed` batches of flags in index order, read :attr:`decision`."""

    n_total: int
    pc: float
    confidence: float = 0.95
    allowed_failures: int = field(init=False)
    n_seen: int = field(init=False, default=0)
    n_evaluated: int = field(init=False, default=0)
    n_screened: int = field(init=False, default=0)
    ke_failures: int = field(init=False, default=0)
    backlash_failures: int = field(init=False, default=0)
    failed: list = field(init=False, default_factory=list)

    def __post_init__(self):
        if int(self.n_total) != self.n_total or self.n_total < 1:
            raise ValueError(f"n_total: must be an integer >= 1, got {self.n_total!r}")
        self.allowed_failures = max_allowed_failures(int(self.n_total), self.pc, self.confidence)

    @property
    def decision(self) -> str:
        k = self.allowed_failures
        if self.ke_failures > k or self.backlash_failures > k:
            return INFEASIBLE
        if self.n_seen == self.n_total:
            return FEASIBLE
        return UNDECIDED

    @property
    def remaining(self) -> int:
        return self.n_total - self.n_seen

    def feed(self, ke_fail, backlash_fail, *, indices=None, screened: int = 0) -> str:
        """Account for the next reducers in index order.

        ``ke_fail``/``backlash_fail``: flags of the evaluated ones; ``screened``: how many more of
        this batch the screen proved safe (no flags); ``indices``: ids of the evaluated ones, for
        the record of failures. Returns the decision.
        """
        ke = np.asarray(ke_fail, dtype=bool).ravel()
        bl = np.asarray(backlash_fail, dtype=bool).ravel()
        if ke.shape != bl.shape:
            raise ValueError(f"flags: KE has {ke.size} reducers, backlash {bl.size}")
        count = ke.size + int(screened)
        if screened < 0 or count > self.remaining:
            raise ValueError(f"feed: {count} reducers given, only {self.remaining} of {self.n_total} remain")
        self.n_seen += count
        self.n_evaluated += ke.size
        self.n_screened += int(screened)
        self.ke_failures += int(ke.sum())
        self.backlash_failures += int(bl.sum())
        if indices is not None:
            idx = np.asarray(indices, dtype=np.int64).ravel()
            if idx.shape != ke.shape:
                raise ValueError(f"indices: {idx.size} given for {ke.size} flags")
            self.failed.extend(int(i) for i in idx[ke | bl])
        return self.decision

    def record(self, seconds: float = 0.0) -> SequentialRecord:
        n = int(self.n_total)
        return SequentialRecord(
            decision=self.decision, n_total=n, allowed_failures=self.allowed_failures, pc=float(self.pc),
            confidence=float(self.confidence), n_seen=self.n_seen, n_evaluated=self.n_evaluated,
            n_screened=self.n_screened, ke_failures=self.ke_failures, backlash_failures=self.backlash_failures,
            ke_bound=upper_bound(min(self.ke_failures, n), n, self.confidence),
            backlash_bound=upper_bound(min(self.backlash_failures, n), n, self.confidence),
            failed_indices=tuple(sorted(self.failed)), seconds=seconds,
        )


def full_pass_decision(ke_fail, backlash_fail, pc: float, confidence: float = 0.95) -> str:
    """The reference: FEASIBLE iff each mode's upper bound over all reducers is ≤ ``pc``."""
    ke = np.asarray(ke_fail, dtype=bool)
    bl = np.asarray(backlash_fail, dtype=bool)
    n = ke.size
    ok = upper_bound(int(ke.sum()), n, confidence) <= pc and upper_bound(int(bl.sum()), n, confidence) <= pc
    return FEASIBLE if ok else INFEASIBLE


def run_sequential(evaluate_indices: EvaluateIndices, n_total: int, pc: float, *, confidence: float = 0.95,
                   screen: Screen | None = None, first_chunk: int = FIRST_CHUNK,
                   max_chunk: int = MAX_CHUNK) -> SequentialRecord:
    """Decide one design point over reducers 0..n_total−1, stopping once decided.

    Parameters
    ----------
    evaluate_indices : idx (int64 array) -> (ke_fail, backlash_fail) bool arrays of len(idx); the
        KE flag must count interference.
    screen : idx -> bool array, True where a *proven* bound shows the reducer fails in neither
        mode; those are not evaluated. An unsound screen makes the decision unsound.
    first_chunk, max_chunk : the doubling chunk schedule.
    """
    t0 = time.perf_counter()
    state = SequentialPass(n_total, pc, confidence)
    for start, stop in chunk_schedule(int(n_total), first_chunk, max_chunk):
        if state.decision != UNDECIDED:
            break
        idx = np.arange(start, stop, dtype=np.int64)
        if screen is not None:
            safe = np.asarray(screen(idx), dtype=bool)
            if safe.shape != idx.shape:
                raise ValueError(f"screen: returned {safe.size} flags for {idx.size} reducers")
            idx = idx[~safe]
        if idx.size:
            ke, bl = evaluate_indices(idx)
        else:
            ke = bl = np.zeros(0, bool)
        state.feed(ke, bl, indices=idx, screened=(stop - start) - idx.size)
    return state.record(time.perf_counter() - t0)
