"""The sequential / screened decision replays recorded failure flags exactly like the full pass."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipelines.model.bounds import max_allowed_failures, upper_bound
from pipelines.jobs.reliability.sequential import (
    FEASIBLE, INFEASIBLE, UNDECIDED, SequentialPass, chunk_schedule, full_pass_decision, run_sequential,
)


class Replay:
    """evaluate_indices over recorded flags; remembers which reducers it was asked for."""

    def __init__(self, ke, bl):
        self.ke, self.bl = np.asarray(ke, bool), np.asarray(bl, bool)
        self.asked = []

    def __call__(self, idx):
        self.asked.append(np.array(idx))
        return self.ke[idx], self.bl[idx]


def sound_screen(ke, bl, coverage, seed):
    """Proves safe a random share ``coverage`` of the reducers that fail in neither mode."""
    safe = ~(np.asarray(ke) | np.asarray(bl)) & (np.random.default_rng(seed).random(len(ke)) < coverage)
    return lambda idx: safe[idx]


@st.composite
def recorded(draw):
    n = draw(st.integers(1, 3000))
    pc = draw(st.sampled_from([1e-3, 2e-3, 5e-3, 1e-2, 3e-2]))
    k = max_allowed_failures(n, pc)
    kind = draw(st.sampled_from(["random", "at_limit", "one_over_last", "late", "clean"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    ke = np.zeros(n, bool)
    bl = np.zeros(n, bool)
    if kind == "random":
        p = draw(st.floats(0.0, 0.02))
        ke, bl = rng.random(n) < p, rng.random(n) < p
    elif kind == "at_limit" and k >= 0:
        # exactly K failures in each mode: feasible, and decided only at the end
        ke[rng.choice(n, size=min(k, n), replace=False)] = True
        bl[rng.choice(n, size=min(k, n), replace=False)] = True
    elif kind == "one_over_last" and 0 <= k < n:
        # K backlash failures anywhere before the last reducer, which fails too: infeasible at the end
        bl[rng.choice(n - 1, size=min(k, n - 1), replace=False)] = True
        bl[n - 1] = True
    elif kind == "late":
        late = rng.integers(max(0, n - 5), n, size=draw(st.integers(0, 4)))
        bl[late] = True
    coverage = draw(st.sampled_from([0.0, 0.5, 1.0]))
    return ke, bl, pc, coverage, draw(st.integers(0, 1000))


@settings(max_examples=400, deadline=None)
@given(recorded(), st.sampled_from([(1, 1), (32, 4096), (7, 64)]))
def test_sequential_and_screened_equal_full_pass(case, chunks):
    ke, bl, pc, coverage, seed = case
    replay = Replay(ke, bl)
    rec = run_sequential(replay, len(ke), pc, screen=sound_screen(ke, bl, coverage, seed),
                         first_chunk=chunks[0], max_chunk=chunks[1])
    assert rec.decision == full_pass_decision(ke, bl, pc)
    asked = np.concatenate(replay.asked) if replay.asked else np.zeros(0, int)
    assert rec.n_evaluated == asked.size == np.unique(asked).size  # no reducer solved twice
    assert rec.n_evaluated + rec.reducers_saved == len(ke)
    assert rec.n_seen == rec.n_evaluated + rec.n_screened
    assert rec.ke_failures == int(ke[:rec.n_seen].sum()) and rec.backlash_failures == int(bl[:rec.n_seen].sum())
    if rec.is_feasible:
        assert rec.is_complete
        assert rec.ke_bound == upper_bound(int(ke.sum()), len(ke)) <= pc
    else:
        assert max(rec.ke_bound, rec.backlash_bound) > pc


def test_class1_like_draws_save_most_reducers():
    """Infeasible points whose first failure is early stop after a chunk or two."""
    n, pc = 29956, 1e-4  # K = 0
    rng = np.random.default_rng(7)
    saved, total = 0, 0
    for _ in range(50):
        p = rng.choice([2e-2, 5e-3, 1e-3])
        ke, bl = rng.random(n) < p / 4, rng.random(n) < p
        rec = run_sequential(Replay(ke, bl), n, pc)
        assert rec.decision == full_pass_decision(ke, bl, pc) == INFEASIBLE
        first = int(np.flatnonzero(ke | bl)[0])
        assert rec.n_evaluated <= 2 * first + 32  # the chunk that holds the first failure ends before 2·first + 32
        saved += rec.reducers_saved
        total += n
    assert saved / total > 0.8


def test_clean_point_needs_every_reducer_unless_screened():
    n, pc = 29956, 1e-4
    ke = bl = np.zeros(n, bool)
    plain = run_sequential(Replay(ke, bl), n, pc)
    assert plain.decision == FEASIBLE and plain.n_evaluated == n and plain.reducers_saved == 0
    screened = run_sequential(Replay(ke, bl), n, pc, screen=sound_screen(ke, bl, 0.9, 1))
    assert screened.decision == FEASIBLE
    assert screened.n_screened > 0.85 * n and screened.n_evaluated == n - screened.n_screened


def test_too_few_reducers_decided_without_evaluating():
    replay = Replay(np.zeros(1000, bool), np.zeros(1000, bool))
    rec = run_sequential(replay, 1000, 1e-4)  # 1000 reducers cannot show 1e-4
    assert rec.decision == INFEASIBLE and rec.allowed_failures == -1 and rec.n_evaluated == 0


def test_incremental_pass_states():
    s = SequentialPass(100, 0.05)
    k = s.allowed_failures
    assert k >= 1
    assert s.feed(np.zeros(50, bool), np.zeros(50, bool)) == UNDECIDED
    flags = np.zeros(k + 1, bool)
    flags[:] = True
    assert s.feed(flags, np.zeros(k + 1, bool), indices=np.arange(50, 51 + k)) == INFEASIBLE
    assert s.record().failed_indices == tuple(range(50, 51 + k))
    with pytest.raises(ValueError):
        s.feed(np.zeros(100, bool), np.zeros(100, bool))


def test_chunk_schedule_doubles_and_covers():
    chunks = list(chunk_schedule(1000, 32, 256))
    sizes = [b - a for a, b in chunks]
    assert sizes[:4] == [32, 64, 128, 256] and max(sizes) == 256
    assert chunks[0][0] == 0 and chunks[-1][1] == 1000
    assert all(a == b for (_, a), (b, _) in zip(chunks, chunks[1:]))
