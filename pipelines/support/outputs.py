"""Where a command writes files the user names (``report -o``, ``eol --report``, ``export-case -o``,
``register --plot``): checked before any work, written whole or not at all.

:func:`check_output_file` / :func:`check_output_dir` refuse, with the option's name, an empty path, a
folder that does not exist, a file where a folder is wanted (and the reverse), a device or FIFO, and
a place that cannot be written. :func:`write_output` writes through a temporary file in the same folder
renamed into place, so a full disk (or ``/dev/full``) leaves no partial file and no file is reported
that was not written. Refusals are :class:`OutputError` (exit 2, one line).
"""
from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Callable


class OutputError(ValueError):
    """An output path that cannot be written; the message names the option and the path."""


def _nearest_existing(p: Path) -> Path:
    p = p.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_output_file(path, option: str, suffix: str | None = None, make_folders: bool = False) -> Path:
    """``path`` as a file the command may create or replace, or :class:`OutputError` naming ``option``;
    ``make_folders``: its missing folders will be created (the nearest existing one must be writable)."""
    if path is None or str(path).strip() == "":
        raise OutputError(f"{option}: an empty path: name the file to write")
    p = Path(path)
    if suffix and p.suffix.lower() != suffix:
        raise OutputError(f"{option} {p}: name a {suffix} file")
    try:
        st = os.stat(p)
    except (FileNotFoundError, NotADirectoryError):  # absent, or under a file: said below
        st = None
    except OSError as exc:
        raise OutputError(f"{option} {p}: cannot be written ({exc.strerror})") from None
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise OutputError(f"{option} {p}: is a folder: name a file in it")
        if not stat.S_ISREG(st.st_mode):
            raise OutputError(f"{option} {p}: is a device or FIFO, not a file")
    parent = p.parent if str(p.parent) else Path(".")
    if make_folders and not parent.exists():
        check_output_dir(parent, option)
        return p
    if not parent.is_dir():
        what = "is a file, not a folder" if parent.exists() else "does not exist"
        raise OutputError(f"{option} {p}: the folder {parent} {what}: create it first")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {p}: the folder {parent} cannot be written")
    return p


def check_output_dir(path, option: str) -> Path:
    """``path`` as a folder the command may create (its parent must exist) or write into."""
    if path is None or str(path).strip() == "":
        raise OutputError(f"{option}: an empty path: name the folder to write into")
    p = Path(path)
    try:
        st = os.stat(p)
    except (FileNotFoundError, NotADirectoryError):  # absent, or under a file: said below
        st = None
    except OSError as exc:
        raise OutputError(f"{option} {p}: cannot be written ({exc.strerror})") from None
    if st is not None and not stat.S_ISDIR(st.st_mode):
        raise OutputError(f"{option} {p}: is a file or device, not a folder")
    existing = _nearest_existing(p)
    if not existing.is_dir():
        raise OutputError(f"{option} {p}: {existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {p}: {existing} cannot be written")
    return p


def write_output(path, write: Callable[[Path], object], option: str = "output") -> Path:
    """Call ``write(tmp)`` to make the file, then rename ``tmp`` onto ``path``; on an error (a full disk)
    the temporary file is removed and :class:`OutputError` raised: nothing partial is left."""
    p = Path(path)
    tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp{p.suffix}")
    try:
        write(tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except OSError as exc:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise OutputError(f"{option} {p}: cannot be written ({exc.strerror or exc}): nothing was written") from None
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise
    return p
