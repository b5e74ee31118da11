"""The kernels also run as plain Python (NUMBA_DISABLE_JIT=1, for coverage and debugging) with the
same answers as the compiled ones (the stumpy habit)."""
import json
import os
import subprocess
import sys

import numpy as np

from conftest import REFERENCE
from engine.analysis import analyze, input_grid_deg
from engine.casefile import load_case

CASE = REFERENCE / "cases" / "appendix1_set1.json"
SCRIPT = f"""
import json, numba
from engine.analysis import analyze, input_grid_deg
from engine.casefile import load_case
assert numba.config.DISABLE_JIT
g = load_case({str(CASE)!r}).geometry
grid = input_grid_deg(0, 360, 30)
print(json.dumps({{s: analyze(g, grid, s).lag_arcsec.tolist() + analyze(g, grid, s).lead_arcsec.tolist()
                  for s in ("exact", "tpdpm")}}))
"""


def test_plain_python_kernels_match_compiled():
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, check=True)
    plain = json.loads(out.stdout)
    g = load_case(CASE).geometry
    grid = input_grid_deg(0, 360, 30)
    for solver in ("exact", "tpdpm"):
        a = analyze(g, grid, solver)
        np.testing.assert_allclose(plain[solver], a.lag_arcsec.tolist() + a.lead_arcsec.tolist(), atol=1e-9)
