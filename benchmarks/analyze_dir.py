"""``cyclo analyze --case DIR --json --maxima grid`` per case against the kernel alone (issue 19, item 7).

A directory of ``cases`` single-disk reducers of one design (the thesis design, appendix 1 set 1 with
each pin's radius and position errors moved by a seeded uniform ±2 µm, so no two are alike), 361
angles each, exact solver. All figures are CPU time (wall time is load-sensitive on a shared machine),
per case, best of ``rounds``:

- ``analyze_dir_ms_per_case``: the command (``analyze_command``, stdout captured) on the directory less
  on a directory of one of its cases, in one process (start-up, imports, the JIT cache load cancel);
- ``analyze_dir_kernel_ms_per_case``: the compiled kernel alone on the same cases
  (``engine.analysis.curves`` of each case's reducer record, built beforehand), timed in the same
  process between the command's rounds, so that both see the same load;
- ``analyze_dir_vs_kernel``: their ratio (the target: at most 1.5);
- ``analyze_dir_process_ms_per_case``: the same difference for two ``cyclo analyze`` processes.

``baseline``: the root of another checkout of cyclo (e.g. ``git archive`` of an older commit): the same
in-process measurement runs on its code (``analyze_dir_baseline_*``), the installed cyclo's import hook
set aside so that the other tree is imported.
"""
from __future__ import annotations

import json
import os
import random
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

CASE = Path(__file__).resolve().parents[1] / "data" / "examples" / "cases" / "appendix1_set1.json"

#: put the tree on sys.argv[1] first (the editable install's finder would import this checkout); "" keeps it
_TREE = ("import sys; root = sys.argv.pop(1)\n"
         "if root:\n"
         "    sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in getattr(f, '__module__', '')]\n"
         "    sys.path.insert(0, root)\n")
_OTHER_TREE = _TREE + "sys.argv[0] = 'cyclo'; import runpy; runpy.run_module('pipelines.cli', run_name='__main__')"

#: the in-process measurement (argv: one, many, rounds), written against the API every tree since the
#: per-case path has (load_case, Case.reducer, engine.analysis.curves, analyze_command); prints JSON
_MEASURE = _TREE + """
import contextlib, io, json, time
from pathlib import Path
import numpy as np
from engine.analysis import curves, input_grid_deg
from engine.casefile import case_paths, load_case
from pipelines.commands.analyze import analyze_command
one, many, rounds = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])
def command(folder):
    with contextlib.redirect_stdout(io.StringIO()):
        analyze_command(case=[folder], solver="exact", start_deg=None, stop_deg=None, step_deg=None, as_json=True,
                        plot=None, maxima="grid")
cases = [load_case(p) for p in case_paths(many)]
work = [(c.reducer(), np.deg2rad(input_grid_deg(**c.input))) for c in cases]
def kernel():
    for reducer, grid in work:
        curves(reducer, grid, "exact")
command(one), command(many), kernel()
T = time.process_time
best = {"many": 1e9, "one": 1e9, "kernel": 1e9}
for _ in range(rounds):
    for key, fn in (("many", lambda: command(many)), ("kernel", kernel), ("one", lambda: command(one))):
        t = T(); fn(); best[key] = min(best[key], T() - t)
n = len(work)
print(json.dumps({"command_ms": (best["many"] - best["one"]) / (n - 1) * 1e3, "kernel_ms": best["kernel"] / n * 1e3}))
"""


def write_cases(folder: Path, cases: int, seed: int = 1) -> Path:
    """``cases`` case files ``c0000.json``, … in ``folder``: :data:`CASE` with each pin's A_Rrp and A_Rp
    moved by a uniform ±2 µm draw (``seed``: the same files for the same seed)."""
    folder.mkdir(parents=True, exist_ok=True)
    base = json.loads(CASE.read_text())
    base.pop("name", None)
    rng = random.Random(seed)
    for i in range(cases):
        case = json.loads(json.dumps(base))
        for key in ("A_Rrp", "A_Rp"):
            case["errors"][key] = [(x or 0.0) + rng.uniform(-0.002, 0.002) for x in case["errors"][key]]
        (folder / f"c{i:04d}.json").write_text(json.dumps(case))
    return folder


def _command_cpu_s(folder: Path, tree: Path | None) -> float:
    """CPU seconds (user + system) of one ``cyclo analyze --case folder --json --maxima grid`` process."""
    args = ["analyze", "--case", str(folder), "--json", "--maxima", "grid"]
    cmd = ([sys.executable, "-c", _OTHER_TREE, str(tree), *args] if tree is not None
           else [sys.executable, "-m", "pipelines.cli", *args])
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env={**os.environ, "NUMBA_NUM_THREADS": "1"})
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _per_case_ms(one: Path, many: Path, cases: int, rounds: int, tree: Path | None) -> float:
    _command_cpu_s(one, tree)  # the JIT cache is written (or loaded) before anything is timed
    many_s = min(_command_cpu_s(many, tree) for _ in range(rounds))
    one_s = min(_command_cpu_s(one, tree) for _ in range(rounds))
    return (many_s - one_s) / (cases - 1) * 1e3


def _in_process(one: Path, many: Path, rounds: int, tree: Path | None) -> dict:
    cmd = [sys.executable, "-c", _MEASURE, "" if tree is None else str(tree), str(one), str(many), str(rounds)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env={**os.environ, "NUMBA_NUM_THREADS": "1"})
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench_analyze_dir(cases: int = 500, rounds: int = 3, baseline: str | None = None) -> dict:
    """Per-case CPU ms of analyze on a directory, of the kernel alone, their ratio (and a baseline tree's)."""
    with tempfile.TemporaryDirectory(prefix="cyclo-bench-analyze-dir-") as tmp:
        many = write_cases(Path(tmp, "many"), cases)
        one = Path(tmp, "one")
        one.mkdir()
        (one / "c0000.json").write_text((many / "c0000.json").read_text())
        got = _in_process(one, many, rounds, None)
        result = {"analyze_dir_cases": cases, "analyze_dir_ms_per_case": got["command_ms"],
                  "analyze_dir_kernel_ms_per_case": got["kernel_ms"],
                  "analyze_dir_vs_kernel": got["command_ms"] / got["kernel_ms"],
                  "analyze_dir_process_ms_per_case": _per_case_ms(one, many, cases, min(rounds, 2), None)}
        if baseline is not None:
            base = _in_process(one, many, rounds, Path(baseline))
            result.update({"analyze_dir_baseline_ms_per_case": base["command_ms"],
                           "analyze_dir_baseline_kernel_ms_per_case": base["kernel_ms"],
                           "analyze_dir_baseline_vs_kernel": base["command_ms"] / base["kernel_ms"]})
    return result


if __name__ == "__main__":
    print(json.dumps(bench_analyze_dir(baseline=sys.argv[1] if len(sys.argv) > 1 else None), indent=1))
