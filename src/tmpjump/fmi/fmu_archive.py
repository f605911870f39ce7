"""Writing an FMU archive reproducibly: the one zip writer of every FMU the project builds.

Entries are sorted by name, carry one fixed time stamp and fixed permissions, and are deflated, so that
building twice from the same inputs gives byte-identical FMUs; the file is written under a temporary
name and renamed, so that a failed build never leaves a truncated FMU behind.
"""

from __future__ import annotations

import io
import os
import zipfile
from collections.abc import Mapping
from pathlib import Path

ZIP_DATE = (2024, 1, 1, 0, 0, 0)
"""The time stamp of every entry (zip's dates are local times without a zone: a fixed one is reproducible)."""


def entry_mode(name: str) -> int:
    """Unix permissions of an entry: binaries are executable (some importers ``dlopen`` only those)."""
    return 0o755 if name.startswith("binaries/") else 0o644


def archive_bytes(entries: Mapping[str, bytes]) -> bytes:
    """The zip archive of ``entries`` (archive name -> content), reproducibly."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = entry_mode(name) << 16
            archive.writestr(info, entries[name])
    return buffer.getvalue()


def write_fmu_archive(path: Path, entries: Mapping[str, bytes]) -> Path:
    """Write ``entries`` as the FMU ``path`` (parents created, replaced atomically); returns ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".partial")
    partial.write_bytes(archive_bytes(entries))
    os.replace(partial, path)
    return path
