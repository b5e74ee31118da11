"""``cyclo analyze --case DIR --json`` writes the same bytes as before its per-case overhead was removed.

The directory mixes every case kind analyze takes: the reference single-disk cases (interferences
included), the bundled examples (the two-disk reducer with output pins), the loaded cases, a traced
single disk and a two-disk assembly with one traced disk. ``tests/data/analyze_golden/*.sha256`` hold the
SHA-256 of every output line written by the per-case path (commit c88594b, before the batched one); a
change of one byte of one line of one case fails here, naming the case.
"""
import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from conftest import REFERENCE
from engine.geometry import Design, Modification
from engine.measured_profile import synthetic_trace
from pipelines.cli import app

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = Path(__file__).parent / "data" / "analyze_golden"
DESIGN, MOD = Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1), Modification(dRp=0.01, dRrp=0.03)


def _traced_cases() -> dict:
    """A traced single disk and a two-disk assembly with output pins whose disk 2 is traced."""
    teeth = [t.tolist() for t in synthetic_trace(DESIGN, MOD, D_A=0.003, Fp=0.004, points_per_tooth=60)]
    base = {"design": {"nc": 10, "Rp": 30.0, "Rrp": 3.0, "e": 1.1}, "modification": {"dRp": 0.01, "dRrp": 0.03},
            "input": {"start_deg": 0.0, "stop_deg": 360.0, "step_deg": 3.0}}
    single = dict(base, errors={"A_Rrp": [0.001 * (i % 3) for i in range(11)], "A_A": 0.001},
                  profile={"teeth": teeth})
    assembly = dict(base, design=dict(base["design"], disks=2),
                    errors={"A_Rrp": [0.001 * (i % 4) for i in range(11)],
                            "disk": [{"D_A": -0.002, "Fp": 0.003, "A_A": 0.0016}, {"A_A": -0.0012}]},
                    output={"nw": 8, "Rw": 18.0, "rw": 3.0, "rh": 4.11}, profiles=[None, {"teeth": teeth}])
    return {"traced_single": single, "traced_two_disk": assembly}


def case_directory(folder: Path) -> Path:
    """Every kind of case in one directory (file names prefixed by their source, sorted as analyze reads them)."""
    folder.mkdir(parents=True, exist_ok=True)
    sources = {"ref": REFERENCE / "cases", "ex": ROOT / "data" / "examples" / "cases",
               "loaded": ROOT / "data" / "examples" / "loaded"}
    for prefix, src in sources.items():
        for path in sorted(src.glob("*.json")):
            shutil.copy(path, folder / f"{prefix}_{path.name}")
    for name, case in _traced_cases().items():
        (folder / f"{name}.json").write_text(json.dumps(case))
    return folder


#: (golden file, options): the grid maxima of every case on both solvers, and the refined maxima on a 10° grid
RUNS = {
    "grid_exact": ["--maxima", "grid"],
    "grid_tpdpm": ["--maxima", "grid", "--solver", "tpdpm", "--step-deg", "5"],
    "refined_exact": ["--step-deg", "10"],
}


def line_hashes(folder: Path, options: list[str]) -> list[str]:
    result = CliRunner().invoke(app, ["analyze", "--case", str(folder), "--json", *options])
    assert result.exit_code == 0, result.output
    return [f"{json.loads(line)['case']} {hashlib.sha256(line.encode()).hexdigest()}"
            for line in result.stdout.splitlines()]


@pytest.mark.parametrize("run", list(RUNS))
def test_directory_json_is_byte_identical_to_the_per_case_path(tmp_path, run):
    got = line_hashes(case_directory(tmp_path / "cases"), RUNS[run])
    want = (GOLDEN / f"{run}.sha256").read_text().splitlines()
    assert len(want) == 34
    # the 34 pinned cases, in their order; bundled cases added since (e.g. loaded examples) are analysed too
    pinned = {w.split()[0] for w in want}
    kept = [g for g in got if g.split()[0] in pinned]
    assert len(kept) == len(want) and len(got) >= len(want)
    for g, w in zip(kept, want):
        assert g == w, f"{run}: case {w.split()[0]}: its JSON line changed"


if __name__ == "__main__":  # regenerate the golden hashes (only on the commit whose output they pin)
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        folder = case_directory(Path(tmp) / "cases")
        for run, options in RUNS.items():
            (GOLDEN / f"{run}.sha256").write_text("\n".join(line_hashes(folder, options)) + "\n")


def _same_case(a, b) -> None:
    from engine.geometry import ARRAY_FIELDS

    assert (a.name, a.path, a.design, a.modification, a.input) == (b.name, b.path, b.design, b.modification, b.input)
    for f in ARRAY_FIELDS:  # bit for bit, not to a tolerance
        assert getattr(a.geometry, f).tobytes() == getattr(b.geometry, f).tobytes(), f
        assert getattr(a.geometry, f).shape == getattr(b.geometry, f).shape, f
    assert a.errors.keys() == b.errors.keys()
    for k, v in a.errors.items():
        assert (v is None and b.errors[k] is None) or np.array_equal(v, b.errors[k]), k
    assert (a.assembly is None) == (b.assembly is None) and (a.loaded is None) == (b.loaded is None)


def test_load_cases_equals_loading_one_by_one(tmp_path):
    from engine.casefile import case_paths, load_case, load_cases

    paths = case_paths(case_directory(tmp_path / "cases"))
    for a, b in zip(load_cases(paths), [load_case(p) for p in paths], strict=True):
        _same_case(a, b)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(-0.004, 0.004), st.floats(0.0, 0.003), st.sampled_from([None, 0.001, -0.002]),
                          st.booleans()), min_size=2, max_size=6))
def test_load_cases_of_one_design_equal_each_case_alone(draws):
    """Cases of one design batched into one geometry: each row is its own case's geometry bit for bit
    (per-pin errors given or null, scalars present or absent)."""
    import tempfile

    from engine.casefile import load_case, load_cases

    with tempfile.TemporaryDirectory() as tmp:
        paths = []
        for i, (a_rp, re, a_a, with_pins) in enumerate(draws):
            errors = {"A_Rp": [a_rp * (k % 3 - 1) for k in range(11)] if with_pins else None,
                      "Re": [re] * 11, "Re_theta": [0.1 * k for k in range(11)], "Fp": abs(a_rp)}
            if a_a is not None:
                errors["A_A"] = a_a
            path = Path(tmp) / f"c{i}.json"
            path.write_text(json.dumps({"design": {"nc": 10, "Rp": 30.0, "Rrp": 3.0, "e": 1.1},
                                        "modification": {"dRp": 0.01, "dRrp": 0.03}, "errors": errors}))
            paths.append(path)
        for a, b in zip(load_cases(paths), [load_case(p) for p in paths], strict=True):
            _same_case(a, b)


def test_a_directory_with_bad_files_names_the_first_as_one_by_one(tmp_path):
    """A geometry error in an early file and a JSON error in a later one: the early file is named (the
    batched build would otherwise meet the JSON error first), exit 2, nothing on stdout."""
    folder = tmp_path / "cases"
    folder.mkdir()
    good = json.loads((REFERENCE / "cases" / "appendix1_set1.json").read_text())
    for i in range(4):
        (folder / f"c{i}.json").write_text(json.dumps(good))
    undercut = json.loads(json.dumps(good))
    undercut["modification"]["dRrp"] = 20.0
    (folder / "c1.json").write_text(json.dumps(undercut))
    (folder / "c3.json").write_text("{not json")
    result = CliRunner().invoke(app, ["analyze", "--case", str(folder), "--json", "--maxima", "grid"])
    assert result.exit_code == 2 and result.stdout == ""
    assert "c1.json" in result.stderr and "modification.dRrp" in result.stderr and "c3.json" not in result.stderr
    # an empty directory given after a directory with a bad file: the bad file is named first
    (tmp_path / "empty").mkdir()
    result = CliRunner().invoke(app, ["analyze", "--case", str(folder), "--case", str(tmp_path / "empty")])
    assert result.exit_code == 2 and "c1.json" in result.stderr
    result = CliRunner().invoke(app, ["analyze", "--case", str(folder / "c0.json"), "--case", str(tmp_path / "empty")])
    assert result.exit_code == 2 and "holds no *.json" in result.stderr
