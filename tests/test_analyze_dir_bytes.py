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

import pytest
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
    assert len(got) == len(want) == 34
    for g, w in zip(got, want):
        assert g == w, f"{run}: case {w.split()[0]}: its JSON line changed"


if __name__ == "__main__":  # regenerate the golden hashes (only on the commit whose output they pin)
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        folder = case_directory(Path(tmp) / "cases")
        for run, options in RUNS.items():
            (GOLDEN / f"{run}.sha256").write_text("\n".join(line_hashes(folder, options)) + "\n")
