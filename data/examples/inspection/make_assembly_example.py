"""Write the SYNTHETIC two-disk inspection examples of this directory (not real measurements).

    .venv/bin/python data/examples/inspection/make_assembly_example.py [--out DIR]

Thesis design (Table 2-1: nc = 10, Rp = 30, Rrp = 3, e = 1.1 mm), class-1 set-1 modification
dRp = 0.02, dRrp = 0.03 mm, two disks on eccentrics 180° apart and the output-pin mechanism of the
bundled two-disk example (docs/assemblies.md): nw = 8 output pins rw = 3 mm on Rw = 18 mm in holes
rh = 4.11 mm (10 µm clearance). Part errors are drawn by the Monte Carlo sampler
(``pipelines.model.assembly_sampling``, σ = TZ/6) with the set-1 zones of thesis Table 4-3 for the pin ring
and each disk and the registry's default zones of the assembly errors (``engine.errors.ASSEMBLY_ERRORS``),
then written as a CMM reports them: lengths to 0.1 µm, phases to 0.001″ (arcsec) or 1e-6°.
Deterministic: seed SEED below; re-running rewrites the same bytes.

two_disk/        lot T, 20 reducers, every file CSV: ring holes x/y, pins, disks (D_A, Fp), crank
                 eccentrics (eccentricity deviation per eccentric), output flange pins and disk holes
                 (radial/tangential deviation, diameter), assemblies with disk_serials,
                 flange_serial and phase_deviations_arcsec.
two_disk_aqdef/  lot U, 5 reducers: flange pins as a Q-DAS .dfq (x/y, coded K-lines), disk holes as a
                 .dfq (radial/tangential deviation in µm, uncoded value lines), crank eccentrics as
                 a .dfq, the rest CSV; assemblies with eccentric_phases_deg.

The writers compute every measured value from the drawn errors by the formulas of docs/assemblies.md
and docs/inspection-format.md (not through the ingest), so ``tests/test_ingest_assembly_roundtrip.py``
can compare what the ingest makes of the files with ``engine.assembly_batch.build_assemblies``.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

SEED = 20261216
NC, RP, RRP, E = 10, 30.0, 3.0, 1.1
DRP, DRRP = 0.02, 0.03
DISKS, NW, RW, RW_PIN, RH = 2, 8, 18.0, 3.0, 4.11
#: thesis Table 4-3 set 1 (mm); the assembly errors keep the registry defaults
ZONES = {"A_Rrp": 0.0025, "A_Rp": 0.0015, "Re": 0.0015, "D_A": 0.0122, "Fp": 0.0167, "A_A": 0.0043}
HERE = Path(__file__).resolve().parent
NOTE = f"SYNTHETIC example data written by make_assembly_example.py (seed {SEED}); not real measurements"
CONFIG = f"""# {NOTE}
# Design (thesis Table 2-1), modification (class-1 set 1, thesis §4.5) and output-pin mechanism
# (the bundled two-disk example, docs/assemblies.md) of the example reducers.
[design]
nc = {NC}
Rp = {RP}
Rrp = {RRP}
e = {E}

[modification]
dRp = {DRP}
dRrp = {DRRP}

[assembly]
disks = {DISKS}
nw = {NW}
Rw = {RW}
rw = {RW_PIN}
rh = {RH}

[limits]
ke_arcsec = 150.0
backlash_arcsec = 690.0   # the 10 µm hole clearance adds about 230″ per disk

[sampling]
step_deg = 1.0

# The zones that judge each part of this lot (mm, full widths; a part is outside when |deviation| > TZ/2):
# thesis Table 4-3, class 1 set 1. Traced disk profiles are judged against [form].
[tolerances]
A_Rrp = 0.0025
A_Rp = 0.0015
Re = 0.0015
D_A = 0.0122
Fp = 0.0167
A_A = 0.0043

[form]
profile_pv_mm = 0.005
"""


def draw_errors(seed: int, n: int, disks: int = DISKS, nw: int = NW) -> dict:
    """Errors of n assemblies (the scopes of ``engine.errors.ASSEMBLY_ERRORS``) from the Monte Carlo sampler."""
    from engine.errors import ASSEMBLY_ERRORS
    from pipelines.model.assembly_sampling import assembly_standard_draws

    draws = assembly_standard_draws(seed, 0, n, NC + 1, disks, nw)
    return {name: ASSEMBLY_ERRORS[name].scale(d, ZONES.get(name, ASSEMBLY_ERRORS[name].default_zone_mm))
            for name, d in draws.items()}


def ring_holes(err: dict, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Hole centres 1..np of ring i in the ring frame: radial line at Rp + A_Rp, shifted by Re (DESIGN.md §3)."""
    psi = 2 * math.pi * np.arange(1, NC + 2) / (NC + 1)
    r = RP + err["A_Rp"][i]
    t = psi + math.pi / 2 + err["Re_theta"][i]
    return r * np.cos(psi) + err["Re"][i] * np.cos(t), r * np.sin(psi) + err["Re"][i] * np.sin(t)


def circle_xy(radial: np.ndarray, tangential: np.ndarray, nw: int = NW, rw: float = RW):
    """Centres of pins / holes m = 1..nw: radius Rw + radial, shifted ``tangential`` counter-clockwise."""
    chi = 2 * math.pi * np.arange(1, nw + 1) / nw
    r = rw + radial
    return r * np.cos(chi) - tangential * np.sin(chi), r * np.sin(chi) + tangential * np.cos(chi)


def mm(v: float) -> str:
    return f"{v:.4f}"


def write(path: Path, lines: list[str], quiet: bool = False) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    if not quiet:
        print(f"wrote {path}")


def serials(prefix: str, n: int, disks: int = DISKS) -> dict:
    """The part serials of lot ``prefix``: reducer k's ring, pins, disks, crank and flange."""
    np_ = NC + 1
    return {"reducer": [f"G-{prefix}{k + 1:03d}" for k in range(n)], "ring": [f"R-{prefix}{k + 1:02d}" for k in range(n)],
            "pins": [[f"P-{prefix}{k * np_ + h + 1:04d}" for h in range(np_)] for k in range(n)],
            "disks": [[f"D-{prefix}{k * disks + d + 1:02d}" for d in range(disks)] for k in range(n)],
            "crank": [f"C-{prefix}{k + 1:02d}" for k in range(n)], "flange": [f"F-{prefix}{k + 1:02d}" for k in range(n)]}


def common_csv(err: dict, s: dict, out: Path, quiet: bool) -> None:
    """rings.csv (x/y), pins.csv and disks.csv (D_A, Fp of each disk) of a lot."""
    head = [f"# {NOTE}"]
    rings = head + ["# hole centres in the ring frame: origin on the crank axis, hole 11 on +x, counter-clockwise",
                    "ring_serial,hole,x_mm,y_mm"]
    pins, disks = head + ["pin_serial,diameter_mm"], head + ["disk_serial,profile_form_deviation_mm,"
                                                             "cumulative_pitch_deviation_mm"]
    for k, ring in enumerate(s["ring"]):
        x, y = ring_holes(err, k)
        rings += [f"{ring},{h + 1},{mm(x[h])},{mm(y[h])}" for h in range(NC + 1)]
        pins += [f"{p},{mm(2 * (RRP + err['A_Rrp'][k, h]))}" for h, p in enumerate(s["pins"][k])]
        disks += [f"{d},{mm(err['D_A'][k, j])},{mm(err['Fp'][k, j])}" for j, d in enumerate(s["disks"][k])]
    for name, lines in (("rings", rings), ("pins", pins), ("disks", disks)):
        write(out / f"{name}.csv", lines, quiet)


def assemblies_csv(s: dict, phases: list[str], phase_column: str, out: Path, quiet: bool) -> None:
    lines = [f"# {NOTE}", "# disk_serials: disk 1 (eccentric at 0°) first; pin_serials in hole order",
             f"reducer_serial,ring_serial,disk_serials,crank_serial,flange_serial,{phase_column},pin_serials"]
    for k, g in enumerate(s["reducer"]):
        lines.append(f"{g},{s['ring'][k]},{';'.join(s['disks'][k])},{s['crank'][k]},{s['flange'][k]},{phases[k]},"
                     + ";".join(s["pins"][k]))
    write(out / "assemblies.csv", lines, quiet)


def csv_lot(err: dict, prefix: str, out: Path, quiet: bool = False) -> None:
    """A lot in the CSV layout only (deviation forms for the flange and the holes)."""
    n, disks = err["D_A"].shape
    nw = err["A_Rw"].shape[1]
    s = serials(prefix, n, disks)
    common_csv(err, s, out, quiet)
    head = [f"# {NOTE}"]
    cranks = head + ["# eccentric d drives disk d; eccentricity deviation A_A = ea - e", "crank_serial,eccentric,"
                     "eccentricity_deviation_mm"]
    flanges = head + ["# output pins in the flange frame: pin nw on +x, counter-clockwise; tangential deviation "
                      "counter-clockwise +", "flange_serial,pin,radial_deviation_mm,tangential_deviation_mm,diameter_mm"]
    holes = head + ["# holes in each disk's hole frame: hole nw on +x, counter-clockwise",
                    "disk_serial,hole,radial_deviation_mm,tangential_deviation_mm,diameter_mm"]
    phases = []
    for k in range(n):
        cranks += [f"{s['crank'][k]},{d + 1},{mm(err['A_A'][k, d])}" for d in range(disks)]
        flanges += [f"{s['flange'][k]},{m + 1},{mm(err['A_Rw'][k, m])},{mm(err['A_Tw'][k, m])},"
                    f"{mm(2 * (RW_PIN + err['A_rw'][k, m]))}" for m in range(nw)]
        for d, disk in enumerate(s["disks"][k]):
            holes += [f"{disk},{m + 1},{mm(err['A_Rh'][k, d, m])},{mm(err['A_Th'][k, d, m])},"
                      f"{mm(2 * (RH + err['A_rh'][k, d, m]))}" for m in range(nw)]
        phases.append(";".join(f"{math.degrees(v) * 3600:.3f}" for v in err["crank_phase_error_rad"][k]))
    for name, lines in (("cranks", cranks), ("flanges", flanges), ("disk_holes", holes)):
        write(out / f"{name}.csv", lines, quiet)
    assemblies_csv(s, phases, "phase_deviations_arcsec", out, quiet)
    write(out / "cyclo.toml", CONFIG.splitlines(), quiet)


def _characteristics(names_units: list[tuple[str, str]], part: str) -> list[str]:
    lines = [f"K0100 {len(names_units)}", f"K1001/1 {part}", f"K1002/1 {NOTE}"]
    for c, (name, unit) in enumerate(names_units, start=1):
        lines += [f"K2001/{c} {c}", f"K2002/{c} {name}", f"K2142/{c} {unit}"]
    return lines


def aqdef_lot(err: dict, prefix: str, out: Path, quiet: bool = False) -> None:
    """A lot whose flange pins (x/y, coded), disk holes (µm, uncoded) and crank eccentrics are AQDEF."""
    n, disks = err["D_A"].shape
    nw = err["A_Rw"].shape[1]
    s = serials(prefix, n, disks)
    common_csv(err, s, out, quiet)
    flange = _characteristics([(f"pin_{m + 1:02d}_{q}", "mm") for m in range(nw) for q in ("x", "y", "diameter")],
                              "FLANGE-NW8")
    for k in range(n):
        x, y = circle_xy(err["A_Rw"][k], err["A_Tw"][k], nw)
        values = [v for m in range(nw) for v in (x[m], y[m], 2 * (RW_PIN + err["A_rw"][k, m]))]
        for c, v in enumerate(values, start=1):
            flange += [f"K0001/{c} {v:.4f}", f"K0004/{c} 07.03.2024/09:{k:02d}:00"]
        flange.append(f"K0014/0 {s['flange'][k]}")
    write(out / "flanges.dfq", flange, quiet)
    holes = _characteristics([(f"disk hole {m + 1:02d} {q}", "µm") for m in range(nw)
                              for q in ("radial deviation", "tangential deviation", "diameter")], "DISK-NC10")
    for k in range(n):
        for d, disk in enumerate(s["disks"][k]):
            chunks = []
            for m in range(nw):
                vals = (err["A_Rh"][k, d, m], err["A_Th"][k, d, m], 2 * (RH + err["A_rh"][k, d, m]))
                chunks += ["\x14".join([f"{v * 1000:.1f}", "0", f"08.03.2024/10:{k:02d}:{d:02d}"]) for v in vals]
            holes += ["\x0f".join(chunks), f"K0014/0 {disk}"]
    write(out / "disk_holes.dfq", holes, quiet)
    cranks = _characteristics([(f"eccentric_{d + 1}_eccentricity", "mm") for d in range(disks)], "CRANK-E1.1")
    for k in range(n):
        for d in range(disks):
            cranks.append(f"K0001/{d + 1} {E + err['A_A'][k, d]:.4f}")
        cranks.append(f"K0014/0 {s['crank'][k]}")
    write(out / "cranks.dfq", cranks, quiet)
    phases = [";".join(f"{math.degrees(2 * math.pi * d / disks + v):.6f}"
                       for d, v in enumerate(err["crank_phase_error_rad"][k])) for k in range(n)]
    assemblies_csv(s, phases, "eccentric_phases_deg", out, quiet)
    write(out / "cyclo.toml", CONFIG.splitlines(), quiet)


def main(root: Path = HERE) -> None:
    root = Path(root)
    csv_lot(draw_errors(SEED, 20), "T", root / "two_disk")
    aqdef_lot(draw_errors(SEED + 1, 5), "U", root / "two_disk_aqdef")


if __name__ == "__main__":
    import argparse
    import sys

    sys.path.insert(0, str(HERE.parents[2]))  # the repository root, for engine and pipelines
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=HERE, help="directory to write two_disk/ and two_disk_aqdef/ into")
    main(parser.parse_args().out)
