"""Memory needed to ingest a set of files, checked before any file is read.

Ingest holds every measured value as Python objects until the run is written: about
``BYTES_PER_INPUT_BYTE`` bytes of memory per byte of CSV (peak RSS of `cyclo ingest` of a generated
50 MB pins file, 2.6 million pins: 2.9 GiB, 59x; 70 leaves a margin). A set that would not fit in the memory available now is refused with
the estimate, instead of running the machine out of memory.
"""
from __future__ import annotations

from pathlib import Path

from ..guards import available_bytes  # noqa: F401  (tests replace budget.available_bytes)

#: peak resident memory per input byte (measured, see the module docstring, with a margin)
BYTES_PER_INPUT_BYTE = 70
#: the same for an assembly lot (several disks, output pins and holes: issue 23 measured 94x for a
#: two-disk lot with output pins), with a margin
ASSEMBLY_BYTES_PER_INPUT_BYTE = 120


def memory_problem(paths: list[Path], assembly: bool = False) -> str | None:
    """What to tell the user if ingesting ``paths`` (of an assembly lot: ``assembly``) needs more memory than
    is available, else None."""
    size = sum(p.stat().st_size for p in paths)
    factor = ASSEMBLY_BYTES_PER_INPUT_BYTE if assembly else BYTES_PER_INPUT_BYTE
    need, have = size * factor, available_bytes()
    if have is None or need <= have:
        return None
    gib = 2 ** 30
    return (f"{size / 2 ** 20:.1f} MB of inspection files need about {need / gib:.1f} GiB of memory to ingest "
            f"(about {factor}x their size), {have / gib:.1f} GiB are available: ingest the lot in "
            "parts or on a machine with more memory")
