"""Issue 23.7 leftover: an assembly keeps its traces' frame, so a trace turned from the nominal datum is said
at ingest (one warning line naming the disk); a trace on the datum and a single disk are not."""
from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

from typer.testing import CliRunner

from engine import Design, Modification
from engine.measured_profile import synthetic_trace
from pipelines.cli import app
from pipelines.jobs.ingest.traces import write_trace_csv

EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection"
DESIGN, MOD = Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1), Modification(0.02, 0.03)


def _disk(d: Path, serial: str) -> dict:
    lines = [ln for ln in (d / "disks.csv").read_text().splitlines() if not ln.startswith("#")]
    return next(r for r in csv.DictReader(lines) if r["disk_serial"] == serial)


def _ingest(tmp_path, lot: str, serial: str, rotation_rad: float) -> dict:
    d = tmp_path / lot
    shutil.copytree(EXAMPLES / lot, d)
    row = _disk(d, serial)
    write_trace_csv(d / "traces.csv", {serial: synthetic_trace(
        DESIGN, MOD, D_A=float(row["profile_form_deviation_mm"]), Fp=float(row["cumulative_pitch_deviation_mm"]),
        points_per_tooth=200, rotation_rad=rotation_rad)}, unit="um")
    r = CliRunner().invoke(app, ["ingest", str(d), "-c", str(d / "cyclo.toml"), "--lake", str(tmp_path / "lake"),
                                 "--check", "--json"])
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


def test_a_turned_trace_of_an_assembly_disk_is_said(tmp_path):
    warned = _ingest(tmp_path, "two_disk", "D-T01", 0.001)["warnings"]
    assert len(warned) == 1 and warned[0].startswith("disk D-T01: its trace is turned +1.00e-03 rad (30.0 µm at Rp)")
    assert _ingest(tmp_path / "on", "two_disk", "D-T01", 0.0)["warnings"] == []


def test_a_single_disk_is_evaluated_in_its_registered_frame_and_not_warned(tmp_path):
    assert _ingest(tmp_path, "csv", "D-A01", 0.001)["warnings"] == []
