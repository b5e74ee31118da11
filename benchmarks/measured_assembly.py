"""Measured disk profiles in a two-disk assembly: accuracy and speed against points per tooth.

The bundled two-disk, output-pin case (data/examples/cases/two_disk_output_pins.json) with each disk
replaced by a synthetic trace of its own parametric profile (its D_A and Fp) at 50–400 points per
tooth; the output's largest |Δlag|, |Δlead| over 0–360° by 1° against the parametric assembly (arcsec,
exact and TPDPM), the median ms per 361-angle analysis and its median ratio to the parametric
assembly's (the two run alternately), and the refined maxima (1° grid) against the parametric refined
maxima with their cost; and :func:`masking`: a material-removing waviness on disk 1's trace, alone
and in the two-disk assembly. ``python -m benchmarks.measured_assembly``.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from engine.analysis import input_grid_deg
from engine.assembly import analyze_assembly
from engine.assembly_batch import evaluate_assemblies
from engine.assembly_measured import measured_assembly_maxima
from engine.casefile import load_case
from engine.measured_profile import measured_profile, synthetic_trace

from .measured import _paired_ms

CASE = Path(__file__).resolve().parents[1] / "data" / "examples" / "cases" / "two_disk_output_pins.json"
POINTS_PER_TOOTH = (50, 100, 200, 400)


def run(repeat: int = 7) -> list[dict]:
    case = load_case(CASE)
    g = case.assembly
    disks = json.loads(CASE.read_text())["errors"]["disk"]
    grid = input_grid_deg(0.0, 360.0, 1.0)
    rows = []
    for solver in ("exact", "tpdpm"):
        ref = analyze_assembly(g, grid, solver)
        ref_max = evaluate_assemblies(g, grid, solver, refine=True)
        for n in POINTS_PER_TOOTH:
            profiles = [measured_profile(synthetic_trace(case.design, case.modification, D_A=e["D_A"], Fp=e["Fp"],
                                                         points_per_tooth=n), case.design, case.modification)
                        for e in disks]
            got = analyze_assembly(g, grid, solver, profiles=profiles)
            err = max(np.nanmax(np.abs(got.lag_arcsec - ref.lag_arcsec)),
                      np.nanmax(np.abs(got.lead_arcsec - ref.lead_arcsec)))
            ms, ratio = _paired_ms(lambda: analyze_assembly(g, grid, solver, profiles=profiles),
                                   lambda: analyze_assembly(g, grid, solver), repeat)
            row = {"solver": solver, "points_per_tooth": n, "max_error_arcsec": float(err), "ms": ms,
                   "ratio": ratio}
            if solver == "exact" or n == 200:
                m = measured_assembly_maxima(g, profiles, grid, solver)
                r_ms, r_ratio = _paired_ms(lambda: measured_assembly_maxima(g, profiles, grid, solver),
                                           lambda: evaluate_assemblies(g, grid, solver, refine=True), 3)
                row.update(refined_ke_diff_arcsec=m["max_ke_arcsec"] - float(ref_max["max_ke_arcsec"][0]),
                           refined_backlash_diff_arcsec=m["max_backlash_arcsec"]
                           - float(ref_max["max_backlash_arcsec"][0]),
                           refined_ms=r_ms, refined_ratio=r_ratio, n_evaluations=m["n_evaluations"])
            rows.append(row)
    return rows


def _wavy(design, modification, errors: dict, amplitude_mm: float, waves: int = 3):
    """A trace of the disk's parametric profile with up to ``amplitude_mm`` of material removed radially,
    ``waves`` waves per tooth (phase shifted by tooth), 400 points per tooth."""
    teeth = synthetic_trace(design, modification, D_A=errors["D_A"], Fp=errors["Fp"], points_per_tooth=400)
    out = []
    for k, t in enumerate(teeth):
        s = np.linspace(0.0, 1.0, t.shape[0])
        radial = t / np.linalg.norm(t, axis=1)[:, None]
        out.append(t - (amplitude_mm * 0.5 * (1.0 + np.sin(2.0 * np.pi * waves * s + k)))[:, None] * radial)
    return measured_profile(out, design, modification)


def masking(amplitudes_mm=(0.001, 0.002, 0.004)) -> list[dict]:
    """Refined max KE and backlash (exact, 1° grid) of disk 1 alone (same output pins) and of the two-disk
    case, parametric and with disk 1 on a wavy trace."""
    from engine.assembly import OutputDesign, assembly_from_errors

    case, raw = load_case(CASE), json.loads(CASE.read_text())
    disks, o = raw["errors"]["disk"], raw["output"]
    pins = {k: raw["errors"][k] for k in ("A_Rrp", "A_Rp", "Re", "Re_theta")}
    one = assembly_from_errors(case.design, case.modification, disks=1, disk_errors=disks[:1],
                               output=OutputDesign(o["nw"], o["Rw"], o["rw"], o["rh"]),
                               output_errors={k: v[:1] if k in ("A_Rh", "A_Th", "A_rh") else v
                                              for k, v in o["errors"].items()}, **pins)
    grid = input_grid_deg(0.0, 360.0, 1.0)
    rows = []
    for amplitude in amplitudes_mm:
        wavy = _wavy(case.design, case.modification, disks[0], amplitude)
        for name, g, profiles in (("disk 1 alone", one, [wavy]), ("two disks", case.assembly, [wavy, None])):
            p = evaluate_assemblies(g, grid, "exact", refine=True)
            m = measured_assembly_maxima(g, profiles, grid)
            rows.append({"assembly": name, "waviness_um": amplitude * 1e3,
                         "parametric_ke": float(p["max_ke_arcsec"][0]), "wavy_ke": m["max_ke_arcsec"],
                         "parametric_backlash": float(p["max_backlash_arcsec"][0]),
                         "wavy_backlash": m["max_backlash_arcsec"], "interfering": m["is_interfering"]})
    return rows


if __name__ == "__main__":
    for row in run() + masking():
        print(json.dumps(row))
