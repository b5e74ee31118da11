"""README's quality-engineer sequences run as written, in README's order, after ``./run main`` (issue 22.5).

The commands are read from README.md itself (the two-disk lot, the traced lot, the quickstart), so a
change to README that breaks a sequence fails here. ``./run main`` is stood in for by what it leaves that
these sequences meet: the nightly's ingest and evaluation of the bundled lots (``[nightly] optimize =
false``: the optimisations write no lot). Everything runs in a temporary directory with its own lake
(``data/`` is a link to the repository's, read only); ``cyclo optimize`` lines are skipped (minutes of
CPU; ``./run main`` runs the two-disk one).
"""
from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
#: the README blocks of the sequences, each found by a line it holds, in README's order
BLOCKS = ("inspection/two_disk -c", "traced/traces.csv", "plant_faults.py lot-c", "cyclo show G-A007")


def readme_commands() -> list[str]:
    """The shell commands of the sequences' ```bash blocks, comments dropped, in README's order."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```bash\n(.*?)```", text, re.S)
    chosen = [b for b in blocks if any(key in b for key in BLOCKS)]
    assert len(chosen) == len(BLOCKS), "a README sequence moved: update BLOCKS"
    commands = []
    for block in chosen:
        for line in block.splitlines():
            line = line.split(" #")[0].strip()
            if line and not line.startswith("#"):
                commands.append(line)
    return commands


def _newest(lake: Path, kind: str) -> str:
    runs = Lake(lake).runs(kind=kind).sort("committed_at_utc")
    return runs["run_id"][-1]


@pytest.mark.slow
def test_readme_quality_engineer_sequences_run_as_written_after_run_main(tmp_path, monkeypatch):
    (tmp_path / "data").symlink_to(ROOT / "data")
    lake = tmp_path / "lake"
    monkeypatch.chdir(tmp_path)
    env = {"CYCLO_LAKE": str(lake), "COLUMNS": "200"}

    def cyclo(args: list[str]):
        r = runner.invoke(app, args, env=env)
        assert r.exit_code == 0, f"cyclo {shlex.join(args)} -> exit {r.exit_code}\n{r.output}"
        return r.output

    # what ./run main leaves for these sequences: the nightly's lots csv and aqdef, ingested and evaluated
    cyclo(["nightly", "--config", "data/examples/nightly.toml", "--set", "nightly.optimize=false",
           "--set", "nightly.report_dir=\"out/reports\""])
    assert {json.loads(p)["lot"] for p in Lake(lake).runs(kind="ingest")["parameters_json"]} == {"csv", "aqdef"}
    outputs = {}
    for line in readme_commands():
        args = shlex.split(line)
        if args[0] == "python":
            subprocess.run([sys.executable, *args[1:]], check=True, cwd=tmp_path, capture_output=True)
            continue
        assert args[0] == "cyclo", line
        if args[1] == "optimize":
            continue
        placeholders = {"INGEST_RUN_OF_C": "ingest", "RUN": "ingest", "EVALUATE_RUN": "evaluate"}
        args = [_newest(lake, placeholders[a]) if a in placeholders else a for a in args[1:]]
        outputs[line] = cyclo(args)

    said = "\n".join(outputs.values())
    lots = {json.loads(p)["lot"] for p in Lake(lake).runs(kind="ingest")["parameters_json"]}
    assert lots == {"csv", "aqdef", "two_disk", "A-traced", "C-2024-12"}  # unique names, none ignored
    assert "already ingested as run" in said and "lot 'csv'" in said
    evaluated = next(v for k, v in outputs.items() if k.startswith("cyclo evaluate INGEST_RUN_OF_C"))
    assert "verdict: FAIL: 3 of 20 reducers fail" in evaluated
    shown = next(v for k, v in outputs.items() if k.startswith("cyclo show G-A007"))
    assert "lot C-2024-12" in shown.splitlines()[0] and "this serial is in 3 runs" in shown
    assert (tmp_path / "g7.png").stat().st_size > 0 and (tmp_path / "g12.json").is_file()
    assert (tmp_path / "out" / "reports" / "index.html").is_file() and (tmp_path / "lot.xlsx").is_file()
    assert (tmp_path / "predicted-vs-measured.html").is_file()
