"""The assembly table of the CSV layout: which parts make each reducer (docs/inspection-format.md).

Columns: ``reducer_serial, ring_serial, crank_serial, pin_serials`` and either ``disk_serial`` (one
disk) or ``disk_serials`` (disks 1..N, separated by ``;``); for assemblies (docs/assemblies.md) also
``flange_serial`` (the output flange) and the eccentrics' phases, one per disk separated by ``;``, as
``phase_deviations_<angle unit>`` (ε_d) or ``eccentric_phases_<angle unit>`` (the measured angle of
eccentric d, nominally 360°·(d−1)/N). Every bad cell is a problem at its line and column.
"""
from __future__ import annotations

from .problems import Loc
from .source import AssemblyRow, ParsedFile, number_problem, parse_number, serial_problem
from .units import check_unit, normalise_unit, to_canonical, unit_names

#: the columns every assembly table has (the disk column may be ``disk_serials`` instead)
ASSEMBLY_COLUMNS = ("reducer_serial", "ring_serial", "disk_serial", "crank_serial", "pin_serials")
OPTIONAL_COLUMNS = ("disk_serials", "flange_serial", "note")
#: phase column prefix -> form of :attr:`AssemblyRow.phases`
PHASE_FORMS = {"phase_deviations": "phase_deviation", "eccentric_phases": "eccentric_phase"}


def _header_problem(out: ParsedFile, line: int, column: str, message: str) -> None:
    out.problems.add(Loc(out.path, line, column), message)
    out.incomplete = True


def _phase_column(out: ParsedFile, header_line: int, columns: list, written: list):
    """(position, form, unit) of the phase column, or None; header problems are collected."""
    found = []
    for j, c in enumerate(columns):
        for prefix, form in PHASE_FORMS.items():
            if c == prefix or c.startswith(prefix + "_"):
                unit = normalise_unit(c[len(prefix) + 1:]) if c != prefix else ""
                msg = (f"column {written[j]!r} states no unit: name it {prefix}_<unit> with an angle unit "
                       f"({unit_names('angle')})") if not unit else check_unit(unit, "angle")
                if msg:
                    _header_problem(out, header_line, written[j], msg)
                found.append((j, form, None if msg else unit))
    if len(found) > 1:
        _header_problem(out, header_line, ", ".join(written[j] for j, _, _ in found),
                        "give the eccentrics' phases once: phase_deviations_<unit> or eccentric_phases_<unit>")
    return found[0] if len(found) == 1 else None


def _serial_list(out: ParsedFile, loc: Loc, text: str, what: str) -> tuple[str, ...] | None:
    items = [s.strip() for s in text.split(";")]
    if items == [""]:
        out.problems.add(loc, f"empty: list the {what} serials in order, separated by ';'")
        return None
    if any(not s for s in items):
        out.problems.add(loc, f"has an empty {what} serial (two ';' in a row or a trailing ';')")
        return None
    return tuple(items)


def read_assemblies(out: ParsedFile, rows, header_line: int, columns: list, written: list, cells_of) -> None:
    """The assembly rows of a CSV file into ``out.assemblies``; ``cells_of(path, line, text, problems)``
    splits a line (None when it is not valid CSV)."""
    path, p = out.path, out.problems
    phase = _phase_column(out, header_line, columns, written)
    for j, c in enumerate(columns):
        if c not in ASSEMBLY_COLUMNS and c not in OPTIONAL_COLUMNS and (phase is None or j != phase[0]) \
                and not c.startswith(tuple(PHASE_FORMS)):
            _header_problem(out, header_line, written[j],
                            f"unknown column {written[j]!r} (an assembly file has: {', '.join(ASSEMBLY_COLUMNS)}, note;"
                            " for several disks disk_serials instead of disk_serial, flange_serial, and "
                            "phase_deviations_<unit> or eccentric_phases_<unit>)")
    has = set(columns)
    if "disk_serial" in has and "disk_serials" in has:
        _header_problem(out, header_line, "disk_serial, disk_serials", "give disk_serial (one disk) or disk_serials, not both")
        return
    disk_column = "disk_serials" if "disk_serials" in has else "disk_serial"
    missing = [c for c in ASSEMBLY_COLUMNS if c not in has and not (c == "disk_serial" and disk_column in has)]
    if missing:
        _header_problem(out, header_line, ", ".join(missing), f"missing column{'s' if len(missing) > 1 else ''}")
        return
    position = {c: j for j, c in reversed(list(enumerate(columns)))}
    roles = [c for c in ASSEMBLY_COLUMNS if c != "disk_serial"] + [disk_column] \
        + (["flange_serial"] if "flange_serial" in has else [])
    names = {c: written[position[c]] for c in roles}
    names.setdefault("disk_serial", names[disk_column])
    if phase is not None:
        names["phases"] = written[phase[0]]
    for number, text in rows:
        cells = cells_of(path, number, text, p)
        if cells is None:
            continue
        if len(cells) != len(columns):
            p.add(Loc(path, number), f"has {len(cells)} fields, the header (line {header_line}) has {len(columns)}")
            continue
        values, ok = {}, True
        singles = ["reducer_serial", "ring_serial", "crank_serial"] + (["disk_serial"] if disk_column == "disk_serial" else []) \
            + (["flange_serial"] if "flange_serial" in has else [])
        for c in singles:
            values[c] = cells[position[c]]
            msg = serial_problem(values[c])
            if msg:
                p.add(Loc(path, number, names[c]), msg)
                ok = False
        pins = _serial_list(out, Loc(path, number, names["pin_serials"]), cells[position["pin_serials"]], "pin")
        disks = (values.get("disk_serial"),) if disk_column == "disk_serial" else \
            _serial_list(out, Loc(path, number, names["disk_serials"]), cells[position["disk_serials"]], "disk")
        if disks is not None and disk_column == "disk_serials":
            for s in disks:
                msg = serial_problem(s)
                if msg:
                    p.add(Loc(path, number, names["disk_serials"]), msg)
                    disks = None
                    break
        phases = None
        if phase is not None and phase[2] is None:
            phases = (phase[1], None)  # a phase column whose unit is reported: no follow-on problems
        elif phase is not None:
            phases = _phases(out, Loc(path, number, names["phases"]), cells[phase[0]], phase[1], phase[2])
            ok = ok and phases is not None
        if ok and pins is not None and disks is not None:
            out.assemblies.append(AssemblyRow(
                values["reducer_serial"], values["ring_serial"], disks[0], values["crank_serial"], pins,
                Loc(path, number), dict(names), disks, values.get("flange_serial"), phases,
            ))


def _phases(out: ParsedFile, loc: Loc, text: str, form: str, unit: str):
    """(form, phases in deg) of one cell, or None (reported)."""
    items = [s.strip() for s in text.split(";")]
    values = []
    for item in items:
        v = parse_number(item)
        if v is None:
            out.problems.add(loc, f"{number_problem(item)} (one angle per disk, separated by ';')")
            return None
        values.append(to_canonical(v, unit, "angle"))
    return form, tuple(values)
