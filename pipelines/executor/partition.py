"""Cutting work into partitions (contiguous reducer / sample-index ranges) and joining results.

Partition sizes change only speed: every reducer is evaluated independently and the sampler's
draws depend only on (seed, sample index, variable), so any cut gives bit-identical results.
"""
from __future__ import annotations

import numpy as np

from engine.geometry import ARRAY_FIELDS, ReducerGeometry

#: reducers per partition when sized automatically: ≥ MIN_ROWS (task overhead), ≤ MAX_ROWS (a few MB)
MIN_ROWS = 64
MAX_ROWS = 8192
PARTITIONS_PER_SLOT = 4


def partition_rows_for(n: int, slots: int, rows: int = 0, min_rows: int = MIN_ROWS) -> int:
    """Rows per partition: ``rows`` if > 0, else about PARTITIONS_PER_SLOT partitions per slot."""
    if rows > 0:
        return int(rows)
    target = -(-int(n) // max(1, PARTITIONS_PER_SLOT * int(slots)))
    return int(min(MAX_ROWS, max(min_rows, target)))


def ranges(start: int, count: int, rows: int) -> list[tuple[int, int]]:
    """``(start_i, count_i)`` covering start..start+count−1 in pieces of at most ``rows``."""
    if rows < 1:
        raise ValueError(f"partition_rows: must be >= 1, got {rows}")
    return [(lo, min(rows, start + count - lo)) for lo in range(start, start + count, rows)]


def concat_geometry(parts: list[ReducerGeometry]) -> ReducerGeometry:
    """One geometry of ``parts`` in order (same nc)."""
    if len(parts) == 1:
        return parts[0]
    nc = {p.nc for p in parts}
    if len(nc) != 1:
        raise ValueError(f"partitions of different designs (nc {sorted(nc)}) cannot be joined")
    return ReducerGeometry(nc.pop(), *(np.concatenate([getattr(p, f) for p in parts]) for f in ARRAY_FIELDS))


def concat_summaries(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """``engine.batch.evaluate`` outputs of consecutive partitions as one output."""
    if len(parts) == 1:
        return parts[0]
    return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
