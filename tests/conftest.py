import os
import sys
from pathlib import Path

import pytest
from hypothesis import settings

# CI (.ci/run sets CI=1) runs the property tests on a fixed, reproducible set of examples, so a
# clean clone passes or fails the same way every time; locally they keep exploring new examples.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

TESTS = Path(__file__).resolve().parent
sys.path.insert(0, str(TESTS))  # for tests/naive.py
REFERENCE = TESTS / "data" / "reference"


@pytest.fixture(scope="session")
def reference_dir() -> Path:
    return REFERENCE
