"""Inspection sets written from known part errors (helpers for the test_ingest_* files), and their checks.

The writers compute the measured quantities from the six error models of DESIGN.md §3 by their
own formulas (not through the engine), so comparing the ingested geometry with
``engine.geometry.geometry_from_errors`` of the same errors tests the whole path.
"""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from engine.geometry import Design, Modification

DESIGN = Design(10, 30.0, 3.0, 1.1)
MODIFICATION = Modification(0.02, 0.03)
LENGTH = {"mm": 1.0, "um": 1e-3, "in": 25.4}
ANGLE = {"deg": 1.0, "arcsec": 1 / 3600, "rad": 180 / math.pi}
CONFIG = """[design]
nc = 10
Rp = 30.0
Rrp = 3.0
e = 1.1

[modification]
dRp = 0.02
dRrp = 0.03

[sampling]
step_deg = 30.0
"""


def known_errors(n: int, seed: int = 7, design: Design = DESIGN) -> dict:
    """Errors of n reducers, of the size of thesis Table 4-3 (σ = TZ/6), fixed by ``seed``."""
    rng = np.random.default_rng(seed)
    np_ = design.np
    return {
        "A_Rrp": rng.normal(0, 0.0025 / 6, (n, np_)), "A_Rp": rng.normal(0, 0.0015 / 6, (n, np_)),
        "Re": np.abs(rng.normal(0, 0.0015 / 6, (n, np_))), "Re_theta": rng.uniform(0, 2 * math.pi, (n, np_)),
        "D_A": rng.normal(0, 0.0122 / 6, n), "Fp": rng.normal(0, 0.0167 / 6, n), "A_A": rng.normal(0, 0.0043 / 6, n),
    }


def hole_centres(design: Design, err: dict, i: int):
    """Centres of the holes 1..np of ring i: radial line at Rp + A_Rp, shifted by Re (DESIGN.md §3)."""
    psi = np.array([2 * math.pi * (k + 1) / design.np for k in range(design.np)])
    r = design.Rp + err["A_Rp"][i]
    t = psi + math.pi / 2 + err["Re_theta"][i]
    return r * np.cos(psi) + err["Re"][i] * np.cos(t), r * np.sin(psi) + err["Re"][i] * np.sin(t), psi


def pitch_of_tooth(design: Design, Fp: float) -> list[float]:
    """Cumulative pitch deviation (arc, mm) of teeth 1..nc under the thesis model, Eq. 3.2."""
    nc = design.nc
    et = Fp / (nc / 2)
    return [(k if k <= nc / 2 else nc - k) * et for k in range(nc)]


def csv_text(header: list[str], rows: list[list], comments: tuple[str, ...] = ("# written by a test",)) -> str:
    buf = io.StringIO()
    buf.write("".join(c + "\n" for c in comments))
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def fmt(value: float, factor: float = 1.0) -> str:
    return repr(float(value) / factor)


def write_set(directory: Path, err: dict, *, design: Design = DESIGN, ring_form: str = "xy", pitch: str = "scalar",
              crank: str = "absolute", length_unit: str = "mm", angle_unit: str = "deg", config: bool = True) -> dict:
    """Write rings/pins/disks/(disk_teeth)/cranks/assemblies CSV files of the errors ``err``.

    Reducer i is G-<i> (sorted order = index order) made of R-<i>, D-<i>, C-<i> and pins P-<i>-<hole>.
    Returns {table: path}.
    """
    directory.mkdir(parents=True, exist_ok=True)
    n, np_, lu, au = len(err["D_A"]), design.np, length_unit, angle_unit
    lf, af = LENGTH[lu], ANGLE[au]
    files = {}
    ring_rows = []
    for i in range(n):
        x, y, psi = hole_centres(design, err, i)
        for h in range(np_):
            if ring_form == "xy":
                ring_rows.append([f"R-{i:03d}", h + 1, fmt(x[h], lf), fmt(y[h], lf)])
            else:
                dr = math.hypot(x[h], y[h]) - design.Rp
                dth = (math.atan2(y[h], x[h]) - psi[h] + math.pi) % (2 * math.pi) - math.pi
                ring_rows.append([f"R-{i:03d}", h + 1, fmt(dr, lf), fmt(math.degrees(dth), af)])
    ring_cols = ["x", "y"] if ring_form == "xy" else ["radial_deviation", "angular_deviation"]
    units = [lu, lu] if ring_form == "xy" else [lu, au]
    files["rings"] = _write(directory / "rings.csv", ["ring_serial", "hole"] + [f"{c}_{u}" for c, u in zip(ring_cols, units)], ring_rows)
    files["pins"] = _write(directory / "pins.csv", ["pin_serial", f"diameter_{lu}"],
                           [[f"P-{i:03d}-{h + 1:02d}", fmt(2 * (design.Rrp + err["A_Rrp"][i][h]), lf)]
                            for i in range(n) for h in range(np_)])
    if pitch == "scalar":
        files["disks"] = _write(directory / "disks.csv",
                                ["disk_serial", f"profile_form_deviation_{lu}", f"cumulative_pitch_deviation_{lu}"],
                                [[f"D-{i:03d}", fmt(err["D_A"][i], lf), fmt(err["Fp"][i], lf)] for i in range(n)])
    else:
        files["disks"] = _write(directory / "disks.csv", ["disk_serial", f"profile_form_deviation_{lu}"],
                                [[f"D-{i:03d}", fmt(err["D_A"][i], lf)] for i in range(n)])
        files["disk_teeth"] = _write(directory / "disk_teeth.csv", ["disk_serial", "tooth", f"cumulative_pitch_deviation_{lu}"],
                                     [[f"D-{i:03d}", k + 1, fmt(v, lf)] for i in range(n)
                                      for k, v in enumerate(pitch_of_tooth(design, err["Fp"][i]))])
    if crank == "absolute":
        files["cranks"] = _write(directory / "cranks.csv", ["crank_serial", f"eccentricity_{lu}"],
                                 [[f"C-{i:03d}", fmt(design.e + err["A_A"][i], lf)] for i in range(n)])
    else:
        files["cranks"] = _write(directory / "cranks.csv", ["crank_serial", f"eccentricity_deviation_{lu}"],
                                 [[f"C-{i:03d}", fmt(err["A_A"][i], lf)] for i in range(n)])
    files["assemblies"] = _write(directory / "assemblies.csv",
                                 ["reducer_serial", "ring_serial", "disk_serial", "crank_serial", "pin_serials"],
                                 [[f"G-{i:03d}", f"R-{i:03d}", f"D-{i:03d}", f"C-{i:03d}",
                                   ";".join(f"P-{i:03d}-{h + 1:02d}" for h in range(np_))] for i in range(n)])
    if config:
        (directory / "cyclo.toml").write_text(CONFIG)
    return files


def _write(path: Path, header: list[str], rows: list[list]) -> Path:
    path.write_text(csv_text(header, rows), encoding="utf-8")
    return path


def replace_cell(path: Path, serial: str, column: str, value: str, occurrence: int = 0) -> int:
    """Set ``column`` of the ``occurrence``-th row whose first cell is ``serial``; returns its line."""
    lines = path.read_text().splitlines()
    header_at = next(i for i, l in enumerate(lines) if not l.startswith("#"))
    header = next(csv.reader([lines[header_at]]))
    j = header.index(column)
    seen = 0
    for i in range(header_at + 1, len(lines)):
        cells = next(csv.reader([lines[i]]))
        if cells and cells[0] == serial:
            if seen == occurrence:
                cells[j] = value
                buf = io.StringIO()
                csv.writer(buf, lineterminator="").writerow(cells)
                lines[i] = buf.getvalue()
                path.write_text("\n".join(lines) + "\n")
                return i + 1
            seen += 1
    raise KeyError(serial)


def test_written_set_is_what_the_error_model_says(tmp_path):
    """The helper itself: a hole centre at Rp + A_Rp along ψ_i when Re = 0; diameters 2(Rrp + A_Rrp)."""
    err = known_errors(1)
    err["Re"][:] = 0.0
    files = write_set(tmp_path, err)
    rows = list(csv.DictReader(l for l in files["rings"].read_text().splitlines() if not l.startswith("#")))
    first = rows[0]
    r = math.hypot(float(first["x_mm"]), float(first["y_mm"]))
    assert math.isclose(r, 30.0 + err["A_Rp"][0, 0], rel_tol=0, abs_tol=1e-12)
    assert math.isclose(math.atan2(float(first["y_mm"]), float(first["x_mm"])), 2 * math.pi / 11, abs_tol=1e-9)
    pins = list(csv.DictReader(l for l in files["pins"].read_text().splitlines() if not l.startswith("#")))
    assert len(pins) == 11 and math.isclose(float(pins[3]["diameter_mm"]), 2 * (3.0 + err["A_Rrp"][0, 3]))


def test_thesis_pitch_model_peaks_at_half_the_teeth():
    values = pitch_of_tooth(DESIGN, 0.01)
    assert values[0] == 0 and max(values) == values[5] and math.isclose(values[5], 0.01)
