"""Refusing an FMU archive that could write outside the folder it is extracted to ("zip slip").

An FMU is a zip file that every importer extracts: fmpy, and libcosim's own unpacker, which
writes an entry named ``../../../x`` outside its extraction folder. :func:`check_fmu_archive`
looks at the entry names and types only, before any importer sees the file, and refuses entries
with a ``..`` component, absolute names (``/x``, ``\\x``, ``C:x``) and symbolic links.
"""

from __future__ import annotations

import re
import stat
import zipfile
from pathlib import Path

from tmpjump.errors import TMPJumpError

_DRIVE = re.compile(r"^[A-Za-z]:")


class UnsafeFMUError(TMPJumpError):
    """An FMU file that is not a zip archive, or has an entry that would land outside its folder."""


def entry_problem(info: zipfile.ZipInfo) -> str | None:
    """Why one archive entry is unsafe to extract ('is a symbolic link', ...), or None if it is safe."""
    name = info.filename
    if name.startswith(("/", "\\")) or _DRIVE.match(name):
        return "is an absolute path"
    if ".." in re.split(r"[/\\]", name):
        return "has a '..' component"
    if stat.S_ISLNK(info.external_attr >> 16):
        return "is a symbolic link"
    return None


def check_fmu_archive(path: Path | str) -> None:
    """Raise UnsafeFMUError unless ``path`` is a zip archive whose entries all stay inside it.

    Parameters
    ----------
    path : Path or str
        The .fmu file.

    Raises
    ------
    UnsafeFMUError
        One line naming the file, the first bad entry, what is wrong with it, and how many are bad.
    """
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as archive:
            entries = archive.infolist()
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise UnsafeFMUError(f"{path} is not an FMU (not a readable zip archive: {exc})") from exc
    bad = [(info.filename, problem) for info in entries if (problem := entry_problem(info)) is not None]
    if bad:
        name, problem = bad[0]
        more = f" (and {len(bad) - 1} more unsafe entries)" if len(bad) > 1 else ""
        raise UnsafeFMUError(f"{path} is refused: its entry {name!r} {problem}, so extracting it could "
                             f"write outside the FMU's folder{more}")
