"""A copy of the example CSV lot (data/examples/inspection/csv) with three planted faults.

    python data/examples/inspection/plant_faults.py DEST     # writes the faulty lot into DEST

* reducer G-A007: the pin in hole 7 is 60 µm too large in diameter (radius +30 µm): interference;
* reducer G-A003: disk D-A03 has a cumulative pitch deviation Fp of 80 µm: KE;
* reducer G-A012: every pin is 20 µm too small in diameter (radius −10 µm): backlash.
"""
from __future__ import annotations

import shutil
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parent / "csv"
BIG_PIN_REDUCER, PITCH_REDUCER, SMALL_PINS_REDUCER = "G-A007", "G-A003", "G-A012"
PITCH_DISK = "D-A03"


def _edit(path: Path, fn) -> None:
    lines = path.read_text(encoding="utf-8").splitlines()
    path.write_text("\n".join(fn(line) for line in lines) + "\n", encoding="utf-8")


def _pins_of(folder: Path, reducer: str) -> list[str]:
    for line in (folder / "assemblies.csv").read_text(encoding="utf-8").splitlines():
        if line.startswith(reducer + ","):
            return line.split(",")[4].split(";")
    raise KeyError(reducer)


def make_fault_lot(dest: Path) -> dict:
    """Write the faulty lot into ``dest``; returns {reducer serial: the part that causes its failure}."""
    shutil.copytree(EXAMPLE, dest)
    big_pin = _pins_of(dest, BIG_PIN_REDUCER)[6]
    small = set(_pins_of(dest, SMALL_PINS_REDUCER))

    def pins(line: str) -> str:
        serial, _, value = line.partition(",")
        if serial == big_pin:
            return f"{serial},{float(value) + 0.060:.4f}"
        if serial in small:
            return f"{serial},{float(value) - 0.020:.4f}"
        return line

    def disks(line: str) -> str:
        cells = line.split(",")
        return f"{PITCH_DISK},{cells[1]},0.0800" if cells[0] == PITCH_DISK else line

    _edit(dest / "pins.csv", pins)
    _edit(dest / "disks.csv", disks)
    return {BIG_PIN_REDUCER: big_pin, PITCH_REDUCER: PITCH_DISK, SMALL_PINS_REDUCER: sorted(small)[0]}


if __name__ == "__main__":
    import sys

    if len(sys.argv) != 2:
        sys.exit("usage: python plant_faults.py DEST (a directory that does not exist yet)")
    what = {BIG_PIN_REDUCER: "pin {} (hole 7) 60 µm too large in diameter", PITCH_REDUCER: "disk {} with Fp = 80 µm",
            SMALL_PINS_REDUCER: "all 11 pins 20 µm too small in diameter (e.g. {})"}
    for reducer, part in make_fault_lot(Path(sys.argv[1])).items():
        print(f"{reducer}: {what[reducer].format(part)}")
