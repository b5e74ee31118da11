"""Write the SYNTHETIC traced example: profile traces of ten disks of the csv/ lot and end-of-line
results of its reducers (not real measurements; seed below).

Each trace is the disk's parametric profile (its D_A and per-tooth pitch from csv/) with a form
waviness added along the radius (0.5 µm amplitude, 3 waves per tooth), 200 points per tooth, the
disk off centre by about 0.5 µm. Two disks carry a planted, larger waviness that the parametric
D_A/Fp description cannot hold (PLANTED: amplitude and teeth), so the report's form-deviation view
has something to show. The end-of-line results are cyclo's exact prediction (on the trace where
there is one; maxima over the continuous input angle) with a synthetic rig: +2″ KE bias, 1″ noise;
−4″ backlash bias, 2″ noise.

    python data/examples/inspection/make_traced_example.py [--out DIR]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from engine import Design, Modification
from engine.maxima import maxima
from engine.measured_maxima import measured_maxima
from engine.measured_profile import synthetic_trace
from pipelines.jobs.ingest import load_inspection
from pipelines.jobs.ingest.traces import write_trace_csv

SEED = 20261216
HERE = Path(__file__).resolve().parent
DESIGN, MOD = Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1), Modification(0.02, 0.03)
TRACED = tuple(f"D-A{i:02d}" for i in range(1, 11))
#: disk -> (waviness amplitude mm, waves per tooth, 1-based teeth) planted on top of the common waviness
PLANTED = {"D-A04": (0.006, 3, range(1, 11)), "D-A08": (0.010, 6, range(3, 6))}
BASE_WAVINESS_MM = 0.0005
HEADER = "# SYNTHETIC example data written by make_traced_example.py (seed {}); not real measurements\n"


def main(out: Path) -> None:
    rng = np.random.default_rng(SEED)
    out.mkdir(parents=True, exist_ok=True)
    parts = load_inspection([HERE / "csv"], DESIGN, MOD)
    teeth_by_serial = {}
    for serial in TRACED:
        disk = parts.parts.disks[serial]
        teeth = synthetic_trace(DESIGN, MOD, D_A=disk.profile_form_deviation_mm, tooth_angle_rad=disk.tooth_angle_rad,
                                points_per_tooth=200, centre_mm=tuple(rng.normal(0.0, 0.0005, 2)))
        amplitude, waves, planted_teeth = PLANTED.get(serial, (0.0, 1, ()))
        wavy = []
        for k, t in enumerate(teeth, start=1):
            s = np.linspace(0.0, 1.0, len(t))
            radial = t / np.linalg.norm(t, axis=1)[:, None]
            w = BASE_WAVINESS_MM * np.sin(2 * np.pi * (3 * s + rng.uniform()))
            if k in planted_teeth:
                w = w + amplitude * np.sin(np.pi * s) * np.sin(2 * np.pi * waves * s)
            wavy.append(t + w[:, None] * radial)
        teeth_by_serial[serial] = wavy
    traces = write_trace_csv(out / "traces.csv", teeth_by_serial)
    traces.write_text(HEADER.format(SEED) + traces.read_text())
    lot = load_inspection([HERE / "csv", traces], DESIGN, MOD)
    lines = [HEADER.format(SEED).rstrip("\n"), "reducer_serial,max_ke_arcsec,max_backlash_arcsec,test_rig,tested_at"]
    for i, (serial, row) in enumerate(zip(lot.serials, lot.reducers.rows)):
        # the rig sees the whole input turn: the maxima over the continuous angle
        profile = lot.traces.profiles.get(row.disk_serial)
        if profile is None:
            m = {k: float(v[0]) for k, v in maxima(lot.geometry[i]).items() if k != "method"}
        else:
            m = measured_maxima(lot.geometry[i], profile)
        ke = m["max_ke_arcsec"] + 2.0 + rng.normal(0.0, 1.0)
        bl = m["max_backlash_arcsec"] - 4.0 + rng.normal(0.0, 2.0)
        lines.append(f"{serial},{ke:.2f},{bl:.2f},EOL-rig-1,2026-12-{1 + i % 5:02d}T08:{10 + i:02d}:00Z")
    (out / "eol.csv").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE / "traced")
    main(parser.parse_args().out)
