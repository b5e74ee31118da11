"""Write the SYNTHETIC inspection examples of this directory (not real measurements).

    .venv/bin/python data/examples/inspection/make_examples.py [--out DIR]

Thesis design (Table 2-1: nc = 10, Rp = 30, Rrp = 3, e = 1.1 mm) with the class-1 set-1
modification dRp = 0.02, dRrp = 0.03 mm (with dRp = 0.01 the nominal backlash, 808″, is above the
500″ limit and every reducer would fail); part errors drawn as in the thesis Monte Carlo (σ = TZ/6,
DESIGN.md §5) with the set-1 optimal zones of thesis Table 4-3 (mm): pin radius 0.0025, hole radial position 0.0015,
hole position degree 0.0015, profile D_A 0.0122, Fp 0.0167, crank 0.0043. Values are rounded
to 0.1 µm as a CMM reports them. Deterministic: seed SEED below; re-running rewrites the same
bytes.

csv/    lot A, 20 reducers, every file in the CSV layout (docs/inspection-format.md); disks
        D-A16..D-A20 give per-tooth pitch deviations (disk_teeth.csv) instead of Fp; two spare
        pins are measured but in no reducer.
aqdef/  lot B, 5 reducers: ring holes as a Q-DAS .dfq (radial/angular deviation, uncoded value
        lines), pin diameters as a .dfd + .dfx pair (coded K0001/K0014 lines), the rest CSV.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

SEED = 20240315
NC, RP, RRP, E = 10, 30.0, 3.0, 1.1
DRP, DRRP = 0.02, 0.03
TZ = {"A_Rrp": 0.0025, "A_Rp": 0.0015, "Re": 0.0015, "D_A": 0.0122, "Fp": 0.0167, "A_A": 0.0043}
HERE = Path(__file__).resolve().parent
NOTE = f"SYNTHETIC example data written by make_examples.py (seed {SEED}); not real measurements"
CONFIG = f"""# {NOTE}
# Design (thesis Table 2-1) and modification (class-1 set 1, thesis §4.5) of the example reducers.
[design]
nc = {NC}
Rp = {RP}
Rrp = {RRP}
e = {E}

[modification]
dRp = {DRP}
dRrp = {DRRP}

[limits]
ke_arcsec = 150.0
backlash_arcsec = 500.0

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


def draw_errors(rng: np.random.Generator, n: int) -> dict:
    np_ = NC + 1
    s = {k: v / 6.0 for k, v in TZ.items()}
    return {
        "A_Rrp": rng.normal(0, s["A_Rrp"], (n, np_)),
        "A_Rp": rng.normal(0, s["A_Rp"], (n, np_)),
        "Re": np.abs(rng.normal(0, s["Re"], (n, np_))),
        "Re_theta": rng.uniform(0, 2 * math.pi, (n, np_)),
        "D_A": rng.normal(0, s["D_A"], n),
        "Fp": rng.normal(0, s["Fp"], n),
        "A_A": rng.normal(0, s["A_A"], n),
    }


def hole_centres(err: dict, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Hole centres of ring i in the ring frame (DESIGN.md §3 pin error model)."""
    psi = 2 * math.pi * np.arange(1, NC + 2) / (NC + 1)
    r = RP + err["A_Rp"][i]
    shift = psi + math.pi / 2 + err["Re_theta"][i]
    return r * np.cos(psi) + err["Re"][i] * np.cos(shift), r * np.sin(psi) + err["Re"][i] * np.sin(shift)


def per_tooth_pitch(rng: np.random.Generator) -> np.ndarray:
    """Cumulative pitch deviation of teeth 1..nc (tooth 1 the reference, 0): closed random walk."""
    single = rng.normal(0, TZ["Fp"] / 6.0 / 2.0, NC)
    single -= single.mean()  # the pitches close round the disk
    return np.concatenate([[0.0], np.cumsum(single)[:-1]])


def mm(v: float) -> str:
    return f"{v:.4f}"


def write(path: Path, lines: list[str]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {path}")


def lot_a(rng: np.random.Generator, root: Path) -> None:
    n, out = 20, root / "csv"
    err = draw_errors(rng, n)
    head = [f"# {NOTE}"]
    rings = head + ["# hole centres in the ring frame: origin on the crank axis, hole 11 on +x, counter-clockwise",
                    "ring_serial,hole,x_mm,y_mm,measured_at"]
    pins = head + ["pin_serial,diameter_mm"]
    disks = head + ["# Fp empty: the disk's per-tooth pitch deviations are in disk_teeth.csv",
                    "disk_serial,profile_form_deviation_mm,cumulative_pitch_deviation_mm"]
    teeth = head + ["# cumulative pitch deviation of each tooth, arc length at Rp - Rrp, counter-clockwise positive",
                    "disk_serial,tooth,cumulative_pitch_deviation_mm"]
    cranks = head + ["crank_serial,eccentricity_mm"]
    assemblies = head + ["# pin_serials: the pins of holes 1..11, in hole order", 
                         "reducer_serial,ring_serial,disk_serial,crank_serial,pin_serials"]
    pin_count = n * (NC + 1) + 2
    order = rng.permutation(pin_count)  # pins are taken from the measured lot in random order
    pin_radius = np.empty(pin_count)
    for k in range(n):
        x, y = hole_centres(err, k)
        ring = f"R-A{k + 1:02d}"
        day = 4 + k // 10
        rings += [f"{ring},{h + 1},{mm(x[h])},{mm(y[h])},2024-03-{day:02d}T{8 + k % 10:02d}:{5 * h:02d}:00Z"
                  for h in range(NC + 1)]
        slots = order[k * (NC + 1):(k + 1) * (NC + 1)]
        pin_radius[slots] = RRP + err["A_Rrp"][k]
        disk = f"D-A{k + 1:02d}"
        if k < 15:
            disks.append(f"{disk},{mm(err['D_A'][k])},{mm(err['Fp'][k])}")
        else:
            disks.append(f"{disk},{mm(err['D_A'][k])},")
            teeth += [f"{disk},{t + 1},{mm(v)}" for t, v in enumerate(per_tooth_pitch(rng))]
        cranks.append(f"C-A{k + 1:02d},{mm(E + err['A_A'][k])}")
        assemblies.append(f"G-A{k + 1:03d},{ring},{disk},C-A{k + 1:02d},"
                          + ";".join(f"P-A{s + 1:04d}" for s in slots))
    for s in order[n * (NC + 1):]:  # spares, measured but not assembled
        pin_radius[s] = RRP + rng.normal(0, TZ["A_Rrp"] / 6.0)
    pins += [f"P-A{s + 1:04d},{mm(2 * pin_radius[s])}" for s in range(pin_count)]
    for name, lines in (("rings", rings), ("pins", pins), ("disks", disks), ("disk_teeth", teeth),
                        ("cranks", cranks), ("assemblies", assemblies)):
        write(out / f"{name}.csv", lines)
    write(out / "cyclo.toml", CONFIG.splitlines())


def lot_b(rng: np.random.Generator, root: Path) -> None:
    n, out = 5, root / "aqdef"
    np_ = NC + 1
    err = draw_errors(rng, n)
    psi = 2 * math.pi * np.arange(1, np_ + 1) / np_
    # rings.dfq: 2·np characteristics (radial deviation in µm, angular deviation in arcsec)
    dfq = [f"K0100 {2 * np_}", "K1001/1 RING-NC10-RP30", f"K1002/1 {NOTE}"]
    for h in range(np_):
        for j, (name, unit) in enumerate((("radial_deviation", "µm"), ("angular_deviation", "arcsec"))):
            c = 2 * h + j + 1
            dfq += [f"K2001/{c} {c}", f"K2002/{c} hole_{h + 1:02d}_{name}", f"K2142/{c} {unit}"]
    for k in range(n):
        x, y = hole_centres(err, k)
        r, ang = np.hypot(x, y), np.arctan2(y, x)
        dang = (ang - psi + math.pi) % (2 * math.pi) - math.pi
        chunks = []
        for h in range(np_):
            stamp = f"05.03.2024/{9 + k:02d}:{3 * h:02d}:00"
            chunks.append("\x14".join([f"{(r[h] - RP) * 1000:.2f}", "0", stamp]))
            chunks.append("\x14".join([f"{math.degrees(dang[h]) * 3600:.3f}", "0", stamp]))
        dfq.append("\x0f".join(chunks))
        dfq.append(f"K0014/0 R-B{k + 1:02d}")
    write(out / "rings.dfq", dfq)
    # pins.dfd + pins.dfx: one characteristic, coded values
    write(out / "pins.dfd", ["K0100 1", "K1001/1 PIN-D6", f"K1002/1 {NOTE}",
                             "K2001/1 1", "K2002/1 diameter", "K2142/1 mm"])
    dfx, assemblies = [], [f"# {NOTE}", "reducer_serial,ring_serial,disk_serial,crank_serial,pin_serials"]
    for k in range(n):
        serials = []
        for h in range(np_):
            s = f"P-B{k * np_ + h + 1:04d}"
            serials.append(s)
            dfx += [f"K0001/1 {2 * (RRP + err['A_Rrp'][k, h]):.4f}", f"K0004/1 06.03.2024/10:{k * np_ + h:02d}:00",
                    f"K0014/1 {s}"]
        assemblies.append(f"G-B{k + 1:03d},R-B{k + 1:02d},D-B{k + 1:02d},C-B{k + 1:02d}," + ";".join(serials))
    write(out / "pins.dfx", dfx)
    write(out / "disks.csv", [f"# {NOTE}", "disk_serial,profile_form_deviation_um,cumulative_pitch_deviation_um"]
          + [f"D-B{k + 1:02d},{err['D_A'][k] * 1000:.2f},{err['Fp'][k] * 1000:.2f}" for k in range(n)])
    write(out / "cranks.csv", [f"# {NOTE}", "crank_serial,eccentricity_deviation_mm"]
          + [f"C-B{k + 1:02d},{mm(err['A_A'][k])}" for k in range(n)])
    write(out / "assemblies.csv", assemblies)
    write(out / "cyclo.toml", CONFIG.splitlines())


def main(root: Path = HERE) -> None:
    rng = np.random.default_rng(SEED)
    lot_a(rng, Path(root))
    lot_b(rng, Path(root))


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=HERE, help="directory to write csv/ and aqdef/ into (default: here)")
    main(parser.parse_args().out)
