"""The one place that sets numba's jit defaults (the sgkit habit).

Every kernel is ``@njit(cache=True, nogil=True)``: compiled once per machine into
``__pycache__`` and releasing the GIL so batch work can run on threads.
Set ``NUMBA_DISABLE_JIT=1`` to run the kernels as plain Python (coverage, debugging).
"""
from numba import njit as _njit

JIT_OPTIONS = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")


def njit(fn=None, **overrides):
    """``numba.njit`` with the project defaults; usable bare or with overrides."""
    options = {**JIT_OPTIONS, **overrides}
    if fn is None:
        return lambda f: _njit(**options)(f)
    return _njit(**options)(fn)
