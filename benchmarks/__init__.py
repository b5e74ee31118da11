"""Benchmarks of ``cyclo bench`` (speed and memory targets, measured, never asserted in tests).

They run from a checkout: they read ``data/examples`` and the test oracles of ``tests/``.
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

TESTS_DIR = Path(__file__).resolve().parents[1] / "tests"


def test_oracle(name: str):
    """The module ``tests/<name>.py`` of this checkout (e.g. ``fsolve_tca``), imported by path."""
    key = f"cyclo_test_oracle_{name}"
    if key not in sys.modules:
        spec = importlib.util.spec_from_file_location(key, TESTS_DIR / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[key] = module
        spec.loader.exec_module(module)
    return sys.modules[key]
