"""A small reader of Q-DAS AQDEF transfer files (.dfq, or .dfd header + .dfx values).

No maintained parser library fits (the one on PyPI, ``aqdefreader`` 1.3.0, imports pandas and
chardet without declaring them, prints to stdout, returns negative and point-decimal values as
strings, ignores K0014, and keeps no line numbers), so this module reads the subset the ingest
needs, keeping the line of every field for error messages:

* coded lines ``Kxxxx[/i] text``: ``K0100`` number of characteristics; ``K1xxx`` part fields
  (``K1001`` part number, ``K1002`` description; one part per file); ``K2xxx/i`` fields of
  characteristic i (``K2001`` number, ``K2002`` description, ``K2142`` unit; ``/0`` = all);
  ``K0xxx/i`` value fields of the current value record (``K0001`` value, ``K0002`` attribute,
  ``K0004`` time, ``K0006`` batch, ``K0014`` part ident; ``/0`` = all characteristics).
  A ``K0001/i`` for a characteristic that already has a value in the current record starts a
  new record.
* uncoded value lines: one record per line, characteristics separated by 0x0F, the fields of
  one characteristic by 0x14 (value, attribute, time, event, batch, nest, operator, machine,
  process parameter, gauge). Coded ``K0xxx`` lines after it (e.g. ``K0014/0``) add to it.

Everything else (other K-fields, K5xxx structure) is kept but not interpreted.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

from .problems import Loc, Problems
from .source import physical_lines

KLINE = re.compile(r"^K([0-9]{4})(?:/([0-9]+))?(?:[ \t](.*))?$")
UNCODED_KEYS = ("K0001", "K0002", "K0004", "K0005", "K0006", "K0007", "K0008", "K0010", "K0011", "K0012")
CHAR_SEP, FIELD_SEP = "\x0f", "\x14"


@dataclass(frozen=True)
class KField:
    key: str  # "K2142"
    index: int | None  # the /i, None when absent
    text: str
    loc: Loc


@dataclass
class Characteristic:
    index: int
    fields: dict = field(default_factory=dict)  # key -> KField

    def text(self, key: str) -> str | None:
        f = self.fields.get(key)
        return f.text if f is not None else None

    @property
    def loc(self) -> Loc:
        return min((f.loc for f in self.fields.values()), key=lambda l: (l.file, l.line or 0))


@dataclass
class Record:
    """One value record: one measured part, every characteristic's value fields."""

    loc: Loc
    fields: dict = field(default_factory=dict)  # (key, char index or 0) -> KField

    def get(self, key: str, index: int) -> KField | None:
        return self.fields.get((key, index)) or self.fields.get((key, 0))

    def has_value(self, index: int) -> bool:
        return (("K0001", index)) in self.fields


@dataclass
class AqdefFile:
    paths: tuple[str, ...]
    count: KField | None = None
    part: dict = field(default_factory=dict)  # key -> KField
    characteristics: dict = field(default_factory=dict)  # index -> Characteristic
    records: list = field(default_factory=list)
    problems: Problems = field(default_factory=Problems)


def decode(data: bytes) -> str:
    """UTF-8 if it is, else ISO 8859-1 (the traditional AQDEF encoding)."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def read_aqdef(sources: list[tuple[str, bytes]]) -> AqdefFile:
    """Parse a .dfq, or a .dfd followed by its .dfx (``[(path, bytes), ...]`` in that order)."""
    out = AqdefFile(tuple(p for p, _ in sources))
    for path, data in sources:
        for number, line in enumerate(physical_lines(decode(data)), start=1):
            line = line.rstrip("\r\n")
            if not line.strip():
                continue
            if line[:1] == "K" and line[1:2].isdigit():
                _coded(out, path, number, line)
            else:
                _uncoded(out, path, number, line)
    _check(out)
    return out


def _coded(out: AqdefFile, path: str, number: int, line: str) -> None:
    m = KLINE.match(line)
    if m is None:
        out.problems.add(Loc(path, number), f"not a K-field line (expected 'Kdddd[/i] value'): {line[:40]!r}")
        return
    key = "K" + m.group(1)
    index = int(m.group(2)) if m.group(2) is not None else None
    text = (m.group(3) or "").strip()
    f = KField(key, index, text, Loc(path, number, key + (f"/{index}" if index is not None else "")))
    group = key[1]
    if key == "K0100":
        out.count = f
    elif group == "1":
        if index not in (None, 1):
            out.problems.add(f.loc, "more than one part in one file: give each part type its own file")
            return
        out.part[key] = f
    elif group in ("2", "3", "8"):
        targets = [0] if index in (None, 0) else [index]
        for i in targets:
            out.characteristics.setdefault(i, Characteristic(i)).fields[key] = f
    elif group == "0":
        i = 0 if index is None else index
        record = out.records[-1] if out.records else None
        if key == "K0001" and (record is None or record.has_value(i) or i == 0):
            if i == 0:
                out.problems.add(f.loc, "a measured value needs its characteristic number (K0001/i, i >= 1)")
                return
            record = Record(Loc(path, number))
            out.records.append(record)
        if record is None:
            out.problems.add(f.loc, "value field before the first measured value (K0001): value fields follow their K0001")
            return
        if (key, i) in record.fields:
            first = record.fields[(key, i)].loc
            out.problems.add(f.loc, f"{f.loc.field} given twice for one measured part (first at line {first.line}); "
                             "value fields follow their K0001")
            return
        record.fields[(key, i)] = f


def _uncoded(out: AqdefFile, path: str, number: int, line: str) -> None:
    record = Record(Loc(path, number))
    for i, chunk in enumerate(line.split(CHAR_SEP), start=1):
        for key, text in zip(UNCODED_KEYS, chunk.split(FIELD_SEP)):
            record.fields[(key, i)] = KField(key, i, text.strip(), Loc(path, number, f"{key} of characteristic {i}"))
    out.records.append(record)


def _check(out: AqdefFile) -> None:
    """Structure: K0100 agrees with the characteristics; values only for defined characteristics."""
    shared = out.characteristics.pop(0, None)
    if shared is not None:  # K2xxx/0: a default for every characteristic
        for c in out.characteristics.values():
            for key, f in shared.fields.items():
                c.fields.setdefault(key, f)
    defined = set(out.characteristics)
    if out.count is None:
        out.problems.add(Loc(out.paths[0], None, "K0100"),
                         f"no K0100 (number of characteristics; the file defines {len(defined)}): add 'K0100 {len(defined)}'")
    elif not re.fullmatch(r"[0-9]+", out.count.text):
        out.problems.add(out.count.loc, f"number of characteristics must be an integer, got {out.count.text!r}")
    elif int(out.count.text) != len(defined):
        out.problems.add(out.count.loc, f"says {int(out.count.text)} characteristics, the file defines {len(defined)}")
    reported = set()
    for r in out.records:
        for (key, i), f in r.fields.items():
            if i != 0 and i not in defined and i not in reported:
                reported.add(i)
                out.problems.add(f.loc, f"value for characteristic {i}, which the file does not define (no K2001/{i})")
