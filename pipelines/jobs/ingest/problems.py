"""Collecting every bad value of an inspection set before failing (one message, all problems).

A :class:`Problem` names the file, the line (1-based physical line; ``None`` for the whole
file) and the field (column or AQDEF key). Parsers append to a :class:`Problems` list and carry
on; the caller raises :class:`IngestError` with all of them at the end.
"""
from __future__ import annotations

from dataclasses import dataclass


def printable(text: str) -> str:
    """``text`` with every control or format character (ESC, DEL, C1, U+202E, a vertical tab, U+2028)
    written as its escape, so that no user-supplied byte in a message can move the cursor or end a line."""
    import unicodedata

    return "".join(ascii(c)[1:-1] if unicodedata.category(c)[0] == "C" or unicodedata.category(c) in ("Zl", "Zp")
                   else c for c in str(text))


@dataclass(frozen=True, order=True, slots=True)
class Loc:
    """Where a value came from: file, 1-based line (None = whole file), field."""

    file: str
    line: int | None = None
    field: str | None = None

    def __str__(self) -> str:
        out = self.file
        if self.line is not None:
            out += f", line {self.line}"
        if self.field:
            out += f", field {printable(self.field)}"
        return printable(out) if not out.isprintable() else out


@dataclass(frozen=True)
class Problem:
    loc: Loc
    message: str

    def __str__(self) -> str:
        return f"{self.loc}: {printable(self.message)}"

    def sort_key(self):
        return (self.loc.file, self.loc.line if self.loc.line is not None else -1, self.loc.field or "", self.message)


class Problems(list):
    """A list of :class:`Problem` with a shortcut to add one."""

    def add(self, loc: Loc, message: str) -> None:
        self.append(Problem(loc, message))


class IngestError(ValueError):
    """Bad inspection input; ``problems`` lists every bad value (file, line, field)."""

    def __init__(self, problems: list[Problem]):
        self.problems = sorted(set(problems), key=Problem.sort_key)
        n = len(self.problems)
        head = f"{n} problem{'s' if n != 1 else ''} in the inspection files; nothing was ingested:"
        super().__init__("\n".join([head] + [f"  {p}" for p in self.problems]))
