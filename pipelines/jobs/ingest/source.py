"""What a reader makes of one input file: its table kind, measurements or assembly rows."""
from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Iterator

from .features import Measurement
from .problems import Loc, Problems

#: a plain decimal number: no NaN, no infinity, no thousands separators, point as decimal mark
NUMBER = re.compile(r"^[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?$")
INTEGER = re.compile(r"^\+?[0-9]+$")
_LINE_END = re.compile(r"\r\n|\r|\n")


@dataclass(frozen=True)
class AssemblyRow:
    """One reducer of an assembly table: which ring, disk(s), crank, pins (hole order) and output
    flange make it, and its eccentrics' phases (docs/inspection-format.md)."""

    reducer_serial: str
    ring_serial: str
    disk_serial: str  # disk 1
    crank_serial: str
    pin_serials: tuple[str, ...]
    loc: Loc  # the row (field None)
    field_names: dict = field(default_factory=dict, compare=False)  # role -> column as written
    #: disks 1..N in order (``(disk_serial,)`` for a one-disk table)
    disk_serials: tuple[str, ...] = ()
    flange_serial: str | None = None  # None: no flange_serial column
    #: (form, values in deg): form ``phase_deviation`` (ε_d) or ``eccentric_phase`` (measured angle of
    #: eccentric d), one value per disk (None where the column's unit is wrong); None: no phase column
    phases: tuple[str, tuple[float, ...] | None] | None = None

    def __post_init__(self):
        if not self.disk_serials:
            object.__setattr__(self, "disk_serials", (self.disk_serial,))

    @property
    def is_assembly(self) -> bool:
        """Whether the row says more than a one-disk reducer with the ideal output."""
        return len(self.disk_serials) != 1 or self.flange_serial is not None or self.phases is not None

    def at(self, role: str) -> Loc:
        return Loc(self.loc.file, self.loc.line, self.field_names.get(role, role))


@dataclass
class ParsedFile:
    """The readable content of one file; ``problems`` holds what was wrong with it."""

    path: str
    sha256: str
    format: str  # "csv" | "aqdef"
    table: str | None = None  # rings, pins, disks, disk_teeth, cranks, assemblies (None: unknown)
    measurements: list[Measurement] = field(default_factory=list)
    #: (part_kind, serial, loc) of every part row read, even where its values were bad
    serials: list[tuple[str, str, Loc]] = field(default_factory=list)
    assemblies: list[AssemblyRow] = field(default_factory=list)
    #: (part_kind, serial) of parts with a bad value here: their completeness is not checked further
    flawed: set = field(default_factory=set)
    #: the file's structure is broken (missing column, unknown table): its parts are not checked further
    incomplete: bool = False
    ignored: list[str] = field(default_factory=list)
    problems: Problems = field(default_factory=Problems)


def physical_lines(text: str) -> list[str]:
    """Lines split at \\n, \\r\\n or \\r only (not at the Unicode separators str.splitlines knows)."""
    lines = re.split(r"\r\n|\r|\n", text)
    return lines[:-1] if lines and lines[-1] == "" else lines


def iter_physical_lines(text: str) -> Iterator[str]:
    """:func:`physical_lines` one at a time (a large file is never held as a list of lines)."""
    start, n = 0, len(text)
    for m in _LINE_END.finditer(text):
        yield text[start:m.start()]
        start = m.end()
    if start < n:
        yield text[start:]


def parse_number(text: str) -> float | None:
    """The float of a plain decimal number, or None (NaN, inf, text, empty)."""
    t = text.strip()
    return float(t) if NUMBER.fullmatch(t) else None


def number_problem(text: str) -> str:
    t = text.strip()
    if not t:
        return "empty: a measured value is required"
    if t.lower() in ("nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "-infinity", "+infinity"):
        return f"{t!r} is not a measured value (leave out parts that were not measured)"
    if re.fullmatch(r"[+-]?[0-9]+,[0-9]+", t):
        return f"{t!r}: use a point as the decimal mark"
    return f"must be a number, got {t!r}"


def parse_timestamp(text: str) -> datetime | None:
    """ISO 8601 or the AQDEF form dd.mm.yyyy/hh:mm:ss; naive times are taken as UTC."""
    t = text.strip()
    for parse in (
        datetime.fromisoformat,
        lambda s: datetime.strptime(s, "%d.%m.%Y/%H:%M:%S"),
        lambda s: datetime.strptime(s, "%d.%m.%Y %H:%M:%S"),
        lambda s: datetime.strptime(s, "%d.%m.%Y/%H:%M"),
    ):
        try:
            ts = parse(t)
        except ValueError:
            continue
        return ts.replace(tzinfo=timezone.utc) if ts.tzinfo is None else ts.astimezone(timezone.utc)
    return None


def serial_problem(text: str) -> str | None:
    """None for a usable serial number, else what is wrong with it."""
    if not text:
        return "empty: every part needs a serial number"
    if ";" in text:
        return f"serial {text!r} must not contain ';' (it separates pin serials)"
    bad = next((c for c in text if unicodedata.category(c) in ("Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp")), None)
    if bad is not None:  # C0/C1 controls, DEL, bidirectional overrides (U+202E), unassigned: not printable safely
        return f"serial {text[:64]!r} contains the control or format character U+{ord(bad):04X}"
    if len(text) > 64:
        return f"serial is {len(text)} characters long, at most 64"
    return None


def utf16_problem(data: bytes) -> str | None:
    """What to say of a UTF-16 or UTF-32 file (a byte-order mark, or NUL bytes between ASCII ones), else None.

    Such files decode as neither UTF-8 nor ISO 8859-1 text that means anything; spreadsheet programs
    write them as "Unicode text".
    """
    boms = ((b"\xff\xfe\x00\x00", "UTF-32"), (b"\x00\x00\xfe\xff", "UTF-32"),
            (b"\xff\xfe", "UTF-16"), (b"\xfe\xff", "UTF-16"))
    head = data[:64]
    found = next((name for bom, name in boms if head.startswith(bom)), None)
    if found is None and len(head) >= 4 and head.count(0) * 3 >= len(head):
        found = "UTF-16"
    if found is None:
        return None
    return f"the file is {found} text, not UTF-8: save it as UTF-8 (CSV UTF-8 in a spreadsheet program)"
