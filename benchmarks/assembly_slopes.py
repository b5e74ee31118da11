"""Local sensitivity slopes of the bundled two-disk example (docs/assemblies.md), by central differences.

Each error of ``engine.errors.ASSEMBLY_ERRORS`` is moved on the example
(``data/examples/cases/two_disk_output_pins.json``, 1° grid, exact): a per-disk error on one disk,
an output-pin error on every output pin, a hole error on every hole of one disk. Slopes are ″/µm
(″/mrad for ``crank_phase_error_rad``); the same move on disk 1 alone (same output pins) shows where
the second disk cancels an error and where it adds. Run: ``python -m benchmarks.assembly_slopes``.
Slopes of a maximum are one-sided where the maximising angle changes: read them as local.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from engine.assembly import OutputDesign
from engine.assembly_batch import build_assemblies, evaluate_assemblies
from engine.geometry import Design, Modification

CASE = Path(__file__).resolve().parents[1] / "data" / "examples" / "cases" / "two_disk_output_pins.json"
PIN_ERRORS = ("A_Rw", "A_Tw", "A_rw")
HOLE_ERRORS = ("A_Rh", "A_Th", "A_rh")
DISK_ERRORS = ("D_A", "Fp", "A_A", "crank_phase_error_rad")


def _errors(case: dict, disks: int, ideal: bool) -> dict:
    e = {k: np.asarray(case["errors"][k], float)[None] for k in ("A_Rrp", "A_Rp", "Re", "Re_theta")}
    for k in DISK_ERRORS:
        e[k] = np.array([[d.get(k, 0.0) for d in case["errors"]["disk"][:disks]]])
    if not ideal:
        o = case["output"]["errors"]
        e.update({k: np.asarray(o[k], float)[None] for k in PIN_ERRORS})
        e.update({k: np.asarray(o[k], float)[None, :disks] for k in HOLE_ERRORS})
    return e


def assembly_slopes(h_mm: float = 0.001, h_rad: float = 1e-4, ideal: bool = False) -> list[dict]:
    """One row per (error, disk): slopes of max KE and max backlash, two disks and disk 1 alone."""
    case = json.loads(CASE.read_text())
    d = case["design"]
    design = Design(d["nc"], d["Rp"], d["Rrp"], d["e"])
    mod = Modification(case["modification"]["dRp"], case["modification"]["dRrp"])
    o = case["output"]
    output = None if ideal else OutputDesign(o["nw"], o["Rw"], o["rw"], o["rh"])
    grid = np.arange(0.0, 360.0 + 1e-9, 1.0)

    def slope(disks: int, name: str, disk: int | None, h: float) -> tuple[float, float]:
        values = []
        for sign in (1, -1):
            e = {k: v.copy() for k, v in _errors(case, disks, ideal).items()}
            if disk is None:
                e[name][0] += sign * h
            else:
                e[name][0, disk] += sign * h
            r = evaluate_assemblies(build_assemblies(design, mod, disks, output, e, n=1), grid)
            values.append((r["max_ke_arcsec"][0], r["max_backlash_arcsec"][0]))
        (k1, b1), (k2, b2) = values
        per = 1e-3  # per µm (mm errors), per mrad (rad errors)
        return (k1 - k2) / (2 * h) * per, (b1 - b2) / (2 * h) * per

    moves = [(k, d) for k in DISK_ERRORS for d in (0, 1)]
    if not ideal:
        moves += [(k, None) for k in PIN_ERRORS] + [(k, d) for k in HOLE_ERRORS for d in (0, 1)]
    rows = []
    for name, disk in moves:
        h = h_rad if name == "crank_phase_error_rad" else h_mm
        ke2, bl2 = slope(2, name, disk, h)
        row = {"error": name, "disk": None if disk is None else disk + 1, "ke_two": ke2, "bl_two": bl2,
               "ke_alone": None, "bl_alone": None}
        if disk in (0, None) and name != "crank_phase_error_rad":
            row["ke_alone"], row["bl_alone"] = slope(1, name, disk, h)
        rows.append(row)
    return rows


if __name__ == "__main__":
    for ideal in (False, True):
        print("output:", "ideal" if ideal else "output pins", "(″/µm; crank phase ″/mrad)")
        for r in assembly_slopes(ideal=ideal):
            alone = "" if r["ke_alone"] is None else f"  | disk 1 alone KE {r['ke_alone']:+8.3f} BL {r['bl_alone']:+8.3f}"
            print(f"  {r['error']:>22} disk {r['disk'] or 'all pins'}: KE {r['ke_two']:+8.3f} BL {r['bl_two']:+8.3f}{alone}")
