"""The files and folders a command writes: checked before the work starts.

Every subcommand checks each of its output paths here at the start of its ``run``, before any
simulation, build or validation, so that a typo or an unwritable place ends the command at once
with one line (exit status 2), not after minutes of work with a traceback. The checks:

* a figure's name must end in a format matplotlib writes (``.png``, ``.pdf``, ``.svg``, ...);
* a file must not be an existing folder (or anything but a regular file: a device, a FIFO);
* a folder must not be an existing file;
* the nearest existing folder on the way must let us create a file in it, tried for real with a
  probe file that is removed at once (permission bits do not tell: root ignores them, and a
  read-only or full file system refuses files whatever they say).

A failure later, while writing (the disk fills up meanwhile), is an :class:`OutputPathError` too:
the atomic writers of :mod:`tmpjump.file_io` raise it.
"""

from __future__ import annotations

import os
import tempfile
from functools import lru_cache
from pathlib import Path

from tmpjump.errors import OutputPathError

PROBE_PREFIX = ".tmpjump-write-test-"


@lru_cache(maxsize=1)
def figure_formats() -> tuple[str, ...]:
    """The file name extensions of the figure formats matplotlib writes (without the dot)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(sorted(FigureCanvasBase.get_supported_filetypes()))


def check_figure_file(path: str | Path, flag: str) -> Path:
    """A figure file that can be written: a supported format, a file name, a writable folder."""
    p = Path(path)
    if _is(p, flag, Path.is_dir):
        raise OutputPathError(f"{flag} {p}: is a folder; give a file name")
    suffix = p.suffix.lower().lstrip(".")
    formats = figure_formats()
    if suffix not in formats:
        shown = f".{suffix}" if suffix else "(no extension)"
        raise OutputPathError(f"{flag} {p}: unsupported figure format {shown}; use a name ending in "
                              + ", ".join(f".{f}" for f in formats))
    return check_output_file(p, flag)


def check_output_file(path: str | Path, flag: str) -> Path:
    """A file that can be written (created or replaced) at ``path``; raise OutputPathError if not."""
    p = Path(path)
    if _is(p, flag, Path.is_dir):
        raise OutputPathError(f"{flag} {p}: is a folder; give a file name")
    if _is(p, flag, Path.exists) and not _is(p, flag, Path.is_file):
        raise OutputPathError(f"{flag} {p}: exists and is not a regular file")
    _check_can_create_in(p.parent, flag, p)
    return p


def check_output_folder(path: str | Path, flag: str) -> Path:
    """A folder that exists or can be made at ``path``, and in which files can be created."""
    p = Path(path)
    if _is(p, flag, Path.exists) and not _is(p, flag, Path.is_dir):
        raise OutputPathError(f"{flag} {p}: is a file, not a folder")
    _check_can_create_in(p, flag, p)
    return p


def _is(path: Path, flag: str, test) -> bool:
    try:
        return bool(test(path))
    except OSError as exc:  # e.g. a folder on the way that we may not look into
        raise OutputPathError(f"{flag} {path}: cannot look at it: {exc.strerror}") from None


def _check_can_create_in(folder: Path, flag: str, target: Path) -> None:
    """The nearest existing folder at or above ``folder`` must take a new file (the folders
    missing below it are made when the output is written)."""
    existing = folder
    while not _is(existing, flag, Path.exists) and existing.parent != existing:
        existing = existing.parent
    if not _is(existing, flag, Path.is_dir):
        raise OutputPathError(f"{flag} {target}: {existing} is a file, not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=PROBE_PREFIX, dir=existing)
    except OSError as exc:
        raise OutputPathError(f"{flag} {target}: cannot write in {existing}: {exc.strerror}") from None
    os.close(fd)
    os.unlink(probe)
