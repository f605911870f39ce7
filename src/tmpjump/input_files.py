"""Every file a user names as input is checked before it is read: it exists, it is a regular file
(not a folder, a FIFO, a socket or a device such as ``/dev/zero``) and it is no larger than the
reader can hold; only then are its bytes read, and never more than that bound.

A FIFO given as input would block the reader forever, ``/dev/zero`` would be read until memory
runs out: both are refused here in one line, before any byte is read.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from tmpjump.errors import TMPJumpError

MAX_TEXT_INPUT_BYTES = 256 * 1024 * 1024
"""The largest CSV / text input read, bytes (256 MiB: a measured cycle of 10 million rows)."""




class InputFileError(TMPJumpError):
    """An input file is missing, is not a regular file, or is larger than allowed."""


def _kind(mode: int) -> str:
    """What a non-regular file is, in words."""
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device")):
        if test(mode):
            return name
    return "not a regular file"


def checked_input_file(path: str | Path, what: str, max_bytes: int = MAX_TEXT_INPUT_BYTES) -> Path:
    """``path`` if it names a regular file of at most ``max_bytes`` bytes (symlinks followed).

    Parameters
    ----------
    path : str or Path
        The file the user named.
    what : str
        What the file is for, for the message (``"the cycle CSV"``, ``"the result file"``).
    max_bytes : int
        The largest size accepted, bytes.

    Raises
    ------
    InputFileError
        If it does not exist, is a folder, FIFO, socket or device, or is larger than ``max_bytes``.
    """
    p = Path(path)
    try:
        info = p.stat()  # follows a symlink: what is read is its target
    except FileNotFoundError:
        raise InputFileError(f"{what} {p} does not exist") from None
    except OSError as exc:
        raise InputFileError(f"{what} {p} cannot be read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(info.st_mode):
        raise InputFileError(f"{what} {p} is {_kind(info.st_mode)}, not a regular file")
    if info.st_size > max_bytes:
        raise InputFileError(f"{what} {p} is {info.st_size:,} bytes; at most {max_bytes:,} are read")
    return p


def read_input_bytes(path: str | Path, what: str, max_bytes: int = MAX_TEXT_INPUT_BYTES) -> bytes:
    """The bytes of a checked input file (:func:`checked_input_file`), never more than ``max_bytes``.

    The file is opened without blocking (a FIFO swapped in after the check does not hang the
    read) and read to at most ``max_bytes + 1`` bytes, so a file that grew past the bound after
    the check is refused too.

    Raises
    ------
    InputFileError
        As :func:`checked_input_file`, or if the file grew past ``max_bytes``.
    """
    p = checked_input_file(path, what, max_bytes)
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise InputFileError(f"{what} {p} cannot be read: {exc.strerror or exc}") from None
    with os.fdopen(fd, "rb") as handle:
        if not stat.S_ISREG(os.fstat(handle.fileno()).st_mode):
            raise InputFileError(f"{what} {p} is {_kind(os.fstat(handle.fileno()).st_mode)}, not a regular file")
        data = handle.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise InputFileError(f"{what} {p} is larger than {max_bytes:,} bytes, the most that is read")
    return data


def read_input_text(path: str | Path, what: str, max_bytes: int = MAX_TEXT_INPUT_BYTES,
                    encoding: str = "utf-8-sig") -> str:
    """The text of a checked input file (:func:`read_input_bytes`), decoded with ``encoding``.

    Raises
    ------
    InputFileError
        As :func:`read_input_bytes`, or if the bytes are not text in ``encoding``.
    """
    data = read_input_bytes(path, what, max_bytes)
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as exc:
        raise InputFileError(f"{what} {path} is not {encoding} text (byte {exc.start}: "
                             f"{data[exc.start:exc.start + 1]!r})") from None
