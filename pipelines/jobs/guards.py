"""Disk and memory a command will need, estimated before it writes anything.

``sample``, ``evaluate`` and ``ingest`` call :func:`check_fits` with their estimate; a run that
cannot fit is refused with the estimate and what is free (:class:`SizeError`, exit 2) instead of
filling the disk or the memory part-way. The estimates are upper bounds from the stored bytes:

* a samples row holds 3·np + nc + 4 doubles and an index (``SAMPLE_VALUE_BYTES`` each, the
  uncompressed size: random doubles do not compress; measured 350 B per row for np = 11, bound 384);
  an assembly of N disks and nw output pins adds, per disk, six doubles and its nc tooth angles, per
  output pin three doubles and per disk and hole three, and ``LIST_BYTES`` of offsets for each of its
  14 list columns and each disk's inner lists (nc = 10: measured 524 B for N = 2 and no output pins,
  bound 732; 1121 B for N = 2, nw = 8, bound 1308; 1719 B for N = 3, nw = 12, bound 2028);
* a results row ``RESULT_ROW_BYTES`` (measured 31 B: constant columns compress; bound 64);
* evaluation holds, per worker slot, ``ANGLE_BYTES`` per input angle (the kernel's five work arrays
  and the grid in deg and rad) — an assembly's kernel ``ASSEMBLY_DISK_ANGLE_BYTES`` per disk and angle
  (each disk's curves and hole interval) and ``ANGLE_BYTES`` for the output's — and a streamed batch
  of samples and results.

The input grid itself is capped at :data:`engine.analysis.MAX_INPUT_ANGLES` angles per reducer.
"""
from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from ..lake import LakeError

SAMPLE_VALUE_BYTES = 8
RESULT_ROW_BYTES = 64
ANGLE_BYTES = 7 * 8
LIST_BYTES = 4
#: the assembly kernel's per-disk work arrays: lag, lead, two contact pins, clearance, two hole ends
ASSEMBLY_DISK_ANGLE_BYTES = 7 * 8
#: list columns of an assembly samples row (pipelines.lake.schema.ASSEMBLY_COLUMNS)
ASSEMBLY_LIST_COLUMNS = 14
#: free disk kept after a run (the manifest, other writers, the file system's own reserve)
DISK_MARGIN_BYTES = 64 * 2 ** 20


class SizeError(LakeError):
    """A command would need more disk or memory than there is."""


@dataclass(frozen=True)
class Need:
    """What a command will write (``disk_bytes``) and hold at its peak (``memory_bytes``)."""

    what: str
    disk_bytes: int = 0
    memory_bytes: int = 0


def sample_row_bytes(nc: int, disks: int = 1, nw: int = 0) -> int:
    """Stored bytes of one samples row of ``disks`` disks and ``nw`` output pins (upper bound; see
    the module docstring); one disk with no output pins is the single-disk row."""
    row = SAMPLE_VALUE_BYTES * (3 * (nc + 1) + nc + 5)
    if disks == 1 and nw == 0:
        return row
    doubles = disks * (6 + nc) + 3 * nw + 3 * disks * nw
    return row + SAMPLE_VALUE_BYTES * doubles + LIST_BYTES * (ASSEMBLY_LIST_COLUMNS + 4 * disks) + 4


def _of(disks: int, nw: int) -> str:
    if disks == 1 and nw == 0:
        return ""
    return f" of {disks} disk{'s' if disks > 1 else ''}" + (f" and {nw} output pins" if nw else "")


def sample_need(samples: int, nc: int, chunk_rows: int, disks: int = 1, nw: int = 0) -> Need:
    """``cyclo sample`` of ``samples`` reducers (assemblies of ``disks`` disks, ``nw`` output pins),
    drawn ``chunk_rows`` at a time."""
    row = sample_row_bytes(nc, disks, nw)
    return Need(f"{samples:,} samples{_of(disks, nw)}", samples * row, 4 * min(samples, chunk_rows) * row)


def evaluate_need(samples: int, nc: int, angles: int, batch_rows: int, slots: int, disks: int = 1,
                  nw: int = 0) -> Need:
    """``cyclo evaluate`` of ``samples`` reducers (assemblies of ``disks`` disks, ``nw`` output pins)
    on ``angles`` input angles, ``slots`` workers."""
    batch = min(samples, batch_rows)
    per_angle = ANGLE_BYTES if disks == 1 and nw == 0 else ANGLE_BYTES + disks * ASSEMBLY_DISK_ANGLE_BYTES
    memory = slots * angles * per_angle + 3 * batch * (sample_row_bytes(nc, disks, nw) + RESULT_ROW_BYTES)
    return Need(f"{samples:,} results{_of(disks, nw)} at {angles:,} angles", samples * RESULT_ROW_BYTES, memory)


def run_shape(parameters: dict) -> dict:
    """``{"disks": N, "nw": nw}`` of a sample run from its recorded parameters (``[assembly]``; one disk,
    no output pins when absent): the keyword arguments of :func:`sample_need` / :func:`evaluate_need`."""
    a = (parameters.get("config") or {}).get("assembly") or {}
    return {"disks": int(a.get("disks") or 1), "nw": int(a.get("nw") or 0)}


def available_bytes() -> int | None:
    """``MemAvailable`` of /proc/meminfo in bytes (None where the system does not say)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def free_disk_bytes(path: Path) -> int:
    """Free bytes of the file system that holds ``path`` (or its nearest existing parent)."""
    p = Path(path).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return shutil.disk_usage(p).free


def _size(n: float) -> str:
    for unit, scale in (("TiB", 2 ** 40), ("GiB", 2 ** 30), ("MiB", 2 ** 20)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n / 1024:.1f} KiB"


def check_fits(need: Need, lake_root: Path) -> None:
    """Raise :class:`SizeError` if ``need`` does not fit on the lake's disk or in the available memory."""
    free = free_disk_bytes(lake_root)
    if need.disk_bytes + DISK_MARGIN_BYTES > free:
        raise SizeError(f"{lake_root}: {need.what} need about {_size(need.disk_bytes)} on disk, "
                        f"{_size(free)} are free there: write fewer, or use a lake (--lake) on a larger disk")
    have = available_bytes()
    if have is not None and need.memory_bytes > have:
        raise SizeError(f"{need.what} need about {_size(need.memory_bytes)} of memory, {_size(have)} are available: "
                        "use a larger step_deg or fewer --batch-rows/threads")
