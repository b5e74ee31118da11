"""The one place that sets numba's jit defaults (the sgkit habit).

Every kernel is ``@njit(cache=True, nogil=True)``: compiled once per machine and releasing the GIL
so batch work can run on threads. numba's on-disk cache notices edits to a kernel's own module but
not to the modules it calls into, so a stale kernel could survive an upgrade; the cache therefore
lives in a directory named after a hash of every engine source file and the numba version
(``~/.cache/cyclo/numba/<hash>``; base directory from ``CYCLO_NUMBA_CACHE`` or ``NUMBA_CACHE_DIR``).
Set ``NUMBA_DISABLE_JIT=1`` to run the kernels as plain Python (coverage, debugging).
"""
import hashlib
import os
from pathlib import Path

import numba
from numba import njit as _njit

JIT_OPTIONS = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")


def engine_source_digest() -> str:
    """sha256 of the numba version and every engine/*.py file: the identity of the compiled kernels."""
    h = hashlib.sha256(numba.__version__.encode())
    for path in sorted(Path(__file__).resolve().parent.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _cache_dir() -> str:
    base = os.environ.get("CYCLO_NUMBA_CACHE") or numba.config.CACHE_DIR
    if not base:
        base = os.path.join(os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "cyclo", "numba")
    return os.path.join(base, engine_source_digest()[:16])


# must be set before the first @njit(cache=True) decoration chooses its cache locator
numba.config.CACHE_DIR = _cache_dir()


def njit(fn=None, **overrides):
    """``numba.njit`` with the project defaults; usable bare or with overrides."""
    options = {**JIT_OPTIONS, **overrides}
    if fn is None:
        return lambda f: _njit(**options)(f)
    return _njit(**options)(fn)
