"""The files and folders a command writes: one rule for every output flag, checked before the work starts.

The rule (:data:`OUTPUT_RULE`, printed by ``tmpjump --help``):

* a path given on the command line is relative to the current folder;
* a FILE flag (``--csv``, ``--plot``, ``--out x.ssp``, ...) writes into a folder that exists: a
  missing folder is refused, so that a typo cannot create a tree of folders;
* a DIR flag (``--out DIR``, ``--reports DIR``, ``--plot-dir DIR``) creates that one folder if it
  is missing, inside a folder that exists;
* a default output is under the output root (:func:`tmpjump.paths.output_root`: the clone when
  tmpjump runs from one, else the current folder), in ``build/`` or ``reports/``, whose folders
  are made as needed.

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

OUTPUT_RULE = """\
Outputs: a path you give is relative to the current folder. A FILE must go into a folder that
exists; a DIR is created if missing, inside a folder that exists. Defaults go to build/ and
reports/ of the clone tmpjump runs from (installed from a wheel: of the current folder).
"""

DEFAULT_OUTPUT_FOLDERS = ("build", "reports")
"""The folders of the output root that hold the default outputs (made with their parents)."""


def is_default_output(path: str | Path) -> bool:
    """True if ``path`` is inside one of the output root's default output folders."""
    from tmpjump.paths import output_root

    root = output_root().resolve()
    target = Path(path).resolve()
    return any(target.is_relative_to(root / name) for name in DEFAULT_OUTPUT_FOLDERS)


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
    _check_can_create_in(p.parent, flag, p, missing_allowed=0)
    return p


def check_output_folder(path: str | Path, flag: str) -> Path:
    """A folder that exists or can be made at ``path`` (only it, in a folder that exists), in which
    files can be created."""
    p = Path(path)
    if _is(p, flag, Path.exists) and not _is(p, flag, Path.is_dir):
        raise OutputPathError(f"{flag} {p}: is a file, not a folder")
    _check_can_create_in(p, flag, p, missing_allowed=1)
    return p


def _is(path: Path, flag: str, test) -> bool:
    try:
        return bool(test(path))
    except OSError as exc:  # e.g. a folder on the way that we may not look into
        raise OutputPathError(f"{flag} {path}: cannot look at it: {exc.strerror}") from None


def _check_can_create_in(folder: Path, flag: str, target: Path, missing_allowed: int) -> None:
    """The nearest existing folder at or above ``folder`` must take a new file.

    At most ``missing_allowed`` folders may be missing on the way (they are made when the output
    is written), any number for a default output (:func:`is_default_output`).
    """
    existing, missing = folder, 0
    while not _is(existing, flag, Path.exists) and existing.parent != existing:
        existing, missing = existing.parent, missing + 1
    if missing > missing_allowed and not is_default_output(target):
        absent = folder
        for _ in range(missing - 1):
            absent = absent.parent
        raise OutputPathError(f"{flag} {target}: the folder {absent} does not exist (create it first, "
                              "or check the path for a typo)")
    if not _is(existing, flag, Path.is_dir):
        raise OutputPathError(f"{flag} {target}: {existing} is a file, not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=PROBE_PREFIX, dir=existing)
    except OSError as exc:
        raise OutputPathError(f"{flag} {target}: cannot write in {existing}: {exc.strerror}") from None
    os.close(fd)
    os.unlink(probe)
