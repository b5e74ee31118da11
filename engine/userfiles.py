"""Reading the files a user names: one guarded path for every reader (case files, configs, CSV files).

A user file is opened without blocking (a FIFO never hangs), must be a regular file (not a directory,
device, FIFO or socket), no larger than the reader's cap (checked before reading, so ``/dev/zero`` or a
245 MB case file is refused before it costs memory), and UTF-8 text (a byte-order mark allowed;
UTF-16 and Latin-1 refused with what to do). JSON is refused with duplicated keys, integers of more
digits than any measurement has, or nesting deeper than :data:`MAX_JSON_DEPTH`. Every refusal is a
:class:`UserFileError` whose message names the file (the commands print it as one ``error:`` line).

Usage::

    raw = load_user_json(path, "case file")          # dict/list, or UserFileError
    text = read_user_text(path, "config file", MAX_CONFIG_BYTES)
"""
from __future__ import annotations

import errno
import json
import os
import stat
from pathlib import Path

import numpy as np

#: largest case file read, bytes: a trace of 10 teeth × 20 000 points is about 8 MB
MAX_CASE_BYTES = 32 * 2 ** 20
#: largest TOML config read, bytes
MAX_CONFIG_BYTES = 2 ** 20
#: largest CSV file (traces, end-of-line results) read by ``register`` and ``eol``, bytes
MAX_CSV_BYTES = 512 * 2 ** 20
#: deepest nesting of arrays and objects a case file may have (a trace is 4 deep)
MAX_JSON_DEPTH = 32
#: most digits an integer in a JSON file may have (a bigger one is no measurement; it would print as 300 digits)
MAX_INTEGER_DIGITS = 20


class UserFileError(ValueError):
    """A user file that cannot be read as what it should be; the message names the file."""

    def __init__(self, path, message: str):
        super().__init__(f"{path}: {message}")
        self.path, self.message = str(path), message


def _size(n: int) -> str:
    return f"{n / 2 ** 20:.1f} MiB" if n >= 2 ** 20 else f"{n / 1024:.1f} KiB" if n >= 1024 else f"{n} bytes"


def read_user_bytes(path, what: str = "file", max_bytes: int = MAX_CSV_BYTES) -> bytes:
    """The bytes of the regular file ``path`` (at most ``max_bytes``), or :class:`UserFileError`."""
    p = Path(path)
    if str(path) == "":
        raise UserFileError("''", f"an empty path names no {what}")
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise UserFileError(p, f"{what} not found") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise UserFileError(p, f"cannot be read as a {what}: a loop of symbolic links") from None
        if exc.errno == errno.EISDIR:
            raise UserFileError(p, f"is a directory, not a {what}") from None
        raise UserFileError(p, f"cannot be read as a {what} ({exc.strerror})") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise UserFileError(p, f"is a directory, not a {what}")
        if not stat.S_ISREG(st.st_mode):
            kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode)
                    else "a device")
            raise UserFileError(p, f"is {kind}, not a regular file: give the {what} itself")
        if st.st_size > max_bytes:
            raise UserFileError(p, f"is {_size(st.st_size)}; a {what} may hold at most {_size(max_bytes)}")
        chunks, total = [], 0
        while True:
            try:
                chunk = os.read(fd, min(2 ** 20, max_bytes + 1 - total))
            except OSError as exc:
                raise UserFileError(p, f"cannot be read as a {what} ({exc.strerror})") from None
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > max_bytes:
                raise UserFileError(p, f"holds more than {_size(max_bytes)}; a {what} may hold at most that")
        return b"".join(chunks)
    finally:
        os.close(fd)


def decode_user_text(path, data: bytes, what: str = "file") -> str:
    """``data`` as UTF-8 text (a byte-order mark dropped), or :class:`UserFileError` saying the encoding."""
    head = data[:4096]
    if head[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise UserFileError(path, f"is UTF-16 text: save the {what} as UTF-8")
    if b"\x00" in head:
        even, odd = head[0::2].count(0), head[1::2].count(0)
        if max(even, odd) > 0.4 * (len(head) // 2) and min(even, odd) < 0.1 * (len(head) // 2):
            raise UserFileError(path, f"is UTF-16 text: save the {what} as UTF-8")
        raise UserFileError(path, f"holds NUL bytes: a binary file, not a text {what}")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise UserFileError(path, f"line {line}, column {column}: byte 0x{data[exc.start]:02x} is not UTF-8 "
                            f"(Latin-1 or another code page?): save the {what} as UTF-8") from None


def read_user_text(path, what: str = "file", max_bytes: int = MAX_CSV_BYTES) -> str:
    """:func:`read_user_bytes` then :func:`decode_user_text`."""
    return decode_user_text(path, read_user_bytes(path, what, max_bytes), what)


class _Duplicate(ValueError):
    pass


def _pairs(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise _Duplicate(k)
        out[k] = v
    return out


def _integer(text: str):
    digits = len(text.lstrip("-"))
    if digits > MAX_INTEGER_DIGITS:
        raise _TooLong(digits)
    return int(text)


class _TooLong(ValueError):
    pass


_OPENERS = np.frombuffer(b"[{", dtype=np.uint8)
_CLOSERS = np.frombuffer(b"]}", dtype=np.uint8)


def _depth(text: str) -> int:
    """Deepest nesting of ``[``/``{`` outside strings (a linear scan; strings removed first)."""
    import re

    stripped = re.sub(r'"(?:[^"\\]|\\.)*"', "", text)
    codes = np.frombuffer(stripped.encode("utf-8", "surrogatepass"), dtype=np.uint8)
    step = np.isin(codes, _OPENERS).astype(np.int64) - np.isin(codes, _CLOSERS)
    return int(np.cumsum(step).max(initial=0))  # the running depth, as a scan of the brackets counts it


def parse_user_json(path, text: str, what: str = "case file"):
    """Decode JSON ``text`` of ``path``: duplicated keys, huge integers, deep nesting refused."""
    # a text with at most MAX_JSON_DEPTH brackets in all (a parametric case file has about ten) cannot nest
    # deeper: the scan (a regex and two passes, about 0.3 ms a case file) is only for the others
    if text.count("[") + text.count("{") > MAX_JSON_DEPTH and (deepest := _depth(text)) > MAX_JSON_DEPTH:
        raise UserFileError(path, f"nested {deepest} deep; a {what} is at most {MAX_JSON_DEPTH} deep")
    try:
        return json.loads(text, object_pairs_hook=_pairs, parse_int=_integer)
    except json.JSONDecodeError as exc:
        raise UserFileError(path, f"line {exc.lineno}, column {exc.colno}: invalid JSON: {exc.msg}") from None
    except _Duplicate as exc:
        raise UserFileError(path, f"key {str(exc)[:60]!r} given twice in one object: keep one") from None
    except _TooLong as exc:
        raise UserFileError(path, f"an integer of {exc.args[0]} digits: no dimension or error has more than "
                            f"{MAX_INTEGER_DIGITS}") from None
    except RecursionError:
        raise UserFileError(path, f"nested too deeply; a {what} is at most {MAX_JSON_DEPTH} deep") from None


def load_user_json(path, what: str = "case file", max_bytes: int = MAX_CASE_BYTES):
    """Read, decode and parse the JSON file ``path`` (see the module docstring), or :class:`UserFileError`."""
    return parse_user_json(path, read_user_text(path, what, max_bytes), what)


def load_user_toml(path, what: str = "config file", max_bytes: int = MAX_CONFIG_BYTES) -> dict:
    """Read, decode and parse the TOML file ``path``, or :class:`UserFileError` (TOML refuses duplicated keys)."""
    import tomllib

    text = read_user_text(path, what, max_bytes)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UserFileError(path, f"not valid TOML: {exc}") from None
    except RecursionError:
        raise UserFileError(path, f"nested too deeply to be a {what}") from None
    except ValueError as exc:  # an integer past Python's 4 300-digit limit
        raise UserFileError(path, f"not a valid {what}: {str(exc).split(';')[0][:120]}") from None
