"""The one gate every FMU and SSP archive passes before anything reads or extracts it.

An FMU (and an SSP) is a zip file that importers extract: fmpy, and libcosim's own unpacker, which
writes an entry named ``../../../x`` outside its extraction folder and crashes on an absolute name.
:func:`check_archive` refuses, in one line naming the file, the entry and the reason, and before
any byte is extracted:

* a file that is not a regular file of at most :data:`MAX_ARCHIVE_BYTES` (a FIFO, ``/dev/zero``:
  :mod:`tmpjump.input_files`), or not a readable zip archive;
* more than :data:`MAX_ENTRIES` entries or a central directory larger than
  :data:`MAX_DIRECTORY_BYTES`, read from the end record *before* the directory is parsed (parsing
  200,000 entries alone takes seconds);
* entry names that would land outside the extraction folder ("zip slip": a ``..`` component, an
  absolute name ``/x``, ``\\x``, ``C:x``), with a backslash (a folder separator on Windows only, so
  the same name extracts to different places), or given twice;
* symbolic links, device files, FIFOs and sockets (only regular files and folders are allowed);
* encrypted entries (no importer can read them);
* a total uncompressed size above :data:`MAX_TOTAL_BYTES`, or an entry of at least
  :data:`RATIO_FLOOR_BYTES` that expands more than :data:`MAX_RATIO` times (a zip bomb);
* in an SSP, any FMU inside it that fails these checks.

The sizes above are what the central directory *claims*. An archive whose data disagree with its
directory (another length, a wrong CRC, a local header naming another file than the directory) is
caught by :func:`_verify_entries`, which decompresses every entry once into nothing, never past the
declared size, before any importer sees the file.

The limits are generous for a real FMU: ours are 0.2 to 0.9 MB with 18 to 107 entries, compressed
about 3 times (no entry more than 8 times); an FMU with large tables or a bundled runtime is some
hundred MB.
"""

from __future__ import annotations

import re
import stat
import struct
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from tmpjump.errors import TMPJumpError
from tmpjump.input_files import InputFileError, checked_input_file

MAX_ARCHIVE_BYTES = 2 * 1024 ** 3
"""The largest archive file opened, bytes (2 GiB)."""
MAX_TOTAL_BYTES = 2 * 1024 ** 3
"""The largest total uncompressed size of all entries, bytes (2 GiB)."""
MAX_ENTRIES = 10_000
"""The most entries an archive may hold (an FMU for every platform has under a hundred)."""
MAX_DIRECTORY_BYTES = 16 * 1024 ** 2
"""The largest central directory, bytes (10,000 entries with 1 KiB names fit)."""
MAX_RATIO = 200.0
"""The largest uncompressed-to-compressed size ratio of an entry of at least :data:`RATIO_FLOOR_BYTES`
(text and binaries compress 2 to 20 times; deflate's own limit is about 1032)."""
RATIO_FLOOR_BYTES = 1024 ** 2
"""Entries below this uncompressed size (1 MiB) are not held to :data:`MAX_RATIO`: a small file of
zeros is harmless however well it compresses."""
_CHUNK = 1024 ** 2

_DRIVE = re.compile(r"^[A-Za-z]:")
_EOCD = struct.Struct("<4s4H2LH")
_ZIP64_LOCATOR = struct.Struct("<4sLQL")
_ZIP64_EOCD = struct.Struct("<4sQ2H2L4Q")
_ALLOWED_TYPES = (0, stat.S_IFREG, stat.S_IFDIR)
"""File types an entry may carry in its Unix mode (0: no Unix mode, e.g. written on Windows)."""


class UnsafeArchiveError(TMPJumpError):
    """An FMU or SSP file that is not a zip archive, or that is unsafe to extract (the message says why)."""


UnsafeFMUError = UnsafeArchiveError
"""The name callers of an FMU use for :class:`UnsafeArchiveError`."""


@dataclass(frozen=True)
class ArchiveSummary:
    """What the gate found in an archive it let through.

    Attributes
    ----------
    entries : int
        Number of entries.
    total_bytes : int
        Total uncompressed size, bytes.
    """

    entries: int
    total_bytes: int


def _file_type_name(mode: int) -> str:
    for test, name in ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return f"of unknown file type {stat.S_IFMT(mode):#o}"


def entry_problem(info: zipfile.ZipInfo) -> str | None:
    """Why one archive entry is unsafe to extract ('is a symbolic link', ...), or None if it is safe."""
    name = info.filename
    if name.startswith(("/", "\\")) or _DRIVE.match(name):
        return "is an absolute path"
    if ".." in re.split(r"[/\\]", name):
        return "has a '..' component"
    if "\\" in name:
        return "has a backslash (a folder separator on Windows only)"
    mode = info.external_attr >> 16
    if stat.S_IFMT(mode) not in _ALLOWED_TYPES:
        return f"is {_file_type_name(mode)}"
    if info.flag_bits & 0x1:
        return "is encrypted"
    if info.file_size >= RATIO_FLOOR_BYTES and info.file_size > MAX_RATIO * max(info.compress_size, 1):
        ratio = info.file_size / max(info.compress_size, 1)
        return (f"expands {ratio:,.0f} times ({info.compress_size:,} to {info.file_size:,} bytes; "
                f"at most {MAX_RATIO:g} times for entries of 1 MiB or more)")
    return None


def _directory_claims(f: BinaryIO) -> tuple[int, int] | None:
    """(entries, central directory bytes) from an archive's end record, without parsing the directory;
    None if there is no end record (not a zip archive)."""
    f.seek(0, 2)
    size = f.tell()
    tail_start = max(0, size - (_EOCD.size + 0xFFFF))
    f.seek(tail_start)
    tail = f.read()
    at = tail.rfind(b"PK\x05\x06")
    if at < 0 or len(tail) - at < _EOCD.size:
        return None
    _sig, _disk, _cd_disk, _n_disk, entries, cd_bytes, _cd_offset, _comment = _EOCD.unpack_from(tail, at)
    locator_at = tail_start + at - _ZIP64_LOCATOR.size
    if locator_at >= 0:  # a zip64 archive keeps the true counts in its own end record
        f.seek(locator_at)
        locator = f.read(_ZIP64_LOCATOR.size)
        if locator[:4] == b"PK\x06\x07":
            _sig, _disk, offset, _disks = _ZIP64_LOCATOR.unpack(locator)
            f.seek(min(offset, size))
            record = f.read(_ZIP64_EOCD.size)
            if len(record) == _ZIP64_EOCD.size and record[:4] == b"PK\x06\x06":
                fields = _ZIP64_EOCD.unpack(record)
                entries, cd_bytes = max(entries, fields[7]), max(cd_bytes, fields[8])
    return entries, cd_bytes


def _refuse(label: str, what: str, reason: str) -> UnsafeArchiveError:
    return UnsafeArchiveError(f"{label} is refused as an {what}: {reason}")


def check_archive(path: Path | str, what: str = "FMU") -> ArchiveSummary:
    """Raise UnsafeArchiveError unless ``path`` is a zip archive that is safe to extract.

    Checks, in this order, and stops at the first problem: the file itself, the entry count and
    directory size from the end record, every entry's name, type, encryption and compression ratio,
    the total size, the entries' data against the directory (:func:`_verify_entries`), and in an
    SSP each FMU inside it the same way.

    Parameters
    ----------
    path : Path or str
        The .fmu or .ssp file.
    what : str
        ``"FMU"`` or ``"SSP"``, for the message.

    Returns
    -------
    ArchiveSummary
        Entries and total uncompressed size of an archive that passed.

    Raises
    ------
    UnsafeArchiveError
        One line naming the file, the first bad entry or limit, what is wrong, and how many entries
        are bad.
    """
    path = Path(path)
    try:
        checked_input_file(path, f"the {what}", MAX_ARCHIVE_BYTES)
    except InputFileError as exc:
        raise UnsafeArchiveError(str(exc)) from None
    try:
        with open(path, "rb") as f:
            return _check_zip(f, str(path), what)
    except OSError as exc:
        raise UnsafeArchiveError(f"{path} cannot be read: {exc.strerror or exc}") from None


def _check_zip(f: BinaryIO, label: str, what: str) -> ArchiveSummary:
    """:func:`check_archive` of an open archive; ``label`` names it in messages."""
    claims = _directory_claims(f)
    if claims is None:
        raise UnsafeArchiveError(f"{label} is not an {what} (not a readable zip archive: no end of central "
                                 "directory record)")
    entries, cd_bytes = claims
    if entries > MAX_ENTRIES:
        raise _refuse(label, what, f"it claims {entries:,} entries; at most {MAX_ENTRIES:,} are allowed")
    if cd_bytes > MAX_DIRECTORY_BYTES:
        raise _refuse(label, what, f"its central directory is {cd_bytes:,} bytes; at most "
                                   f"{MAX_DIRECTORY_BYTES:,} are allowed")
    f.seek(0)
    try:
        with zipfile.ZipFile(f) as archive:
            infos = archive.infolist()
            if len(infos) > MAX_ENTRIES:
                raise _refuse(label, what, f"it holds {len(infos):,} entries; at most {MAX_ENTRIES:,} are allowed")
            _check_entries(label, what, infos)
            total = sum(i.file_size for i in infos)
            if total > MAX_TOTAL_BYTES:
                raise _refuse(label, what, f"its entries expand to {total:,} bytes; at most {MAX_TOTAL_BYTES:,} "
                                           "are allowed (a zip bomb?)")
            _verify_entries(archive, label, what)
            if what == "SSP":  # libcosim and fmpy extract the FMUs inside an SSP as well
                for info in infos:
                    if info.filename.lower().endswith(".fmu"):
                        with archive.open(info) as inner:
                            _check_zip(inner, f"{label}:{info.filename}", "FMU")  # type: ignore[arg-type]
    except UnsafeArchiveError:
        raise  # a ValueError too, but already the reason
    except (zipfile.BadZipFile, zipfile.LargeZipFile, ValueError, EOFError, NotImplementedError) as exc:
        raise UnsafeArchiveError(f"{label} is not an {what} (not a readable zip archive: {exc})") from None
    return ArchiveSummary(entries=len(infos), total_bytes=total)


def _check_entries(label: str, what: str, infos: list[zipfile.ZipInfo]) -> None:
    bad = [(info.filename, problem) for info in infos if (problem := entry_problem(info)) is not None]
    seen: set[str] = set()
    for info in infos:
        key = info.filename.rstrip("/")
        if key in seen:
            bad.append((info.filename, "is given twice (importers disagree on which one wins)"))
        seen.add(key)
    if bad:
        name, problem = bad[0]
        more = f" (and {len(bad) - 1} more unsafe entries)" if len(bad) > 1 else ""
        raise _refuse(label, what, f"its entry {name!r} {problem}, so extracting it is unsafe{more}")


def _verify_entries(archive: zipfile.ZipFile, label: str, what: str) -> None:
    """Decompress every entry once, discarding the bytes, and check them against the directory.

    Python's zip reader stops an entry at its declared size, checks its CRC over those bytes and
    that its local header names the same file as the directory; an entry whose data disagree with
    the directory (another length, another CRC, another name) is refused here, so what importers
    extract is what the checks above judged. Memory use is one block (1 MiB); time is bounded by
    :data:`MAX_TOTAL_BYTES`.

    Raises
    ------
    UnsafeArchiveError
        Naming the first entry whose data disagree with the directory.
    """
    for info in archive.infolist():
        if info.is_dir():
            continue
        try:
            with archive.open(info) as stream:
                while stream.read(_CHUNK):
                    pass
        except (zipfile.BadZipFile, OSError, ValueError, EOFError, NotImplementedError, RuntimeError,
                zlib.error) as exc:
            raise _refuse(label, what, f"its entry {info.filename!r} does not match the archive's directory "
                                       f"({exc})") from None


def check_fmu_archive(path: Path | str) -> ArchiveSummary:
    """:func:`check_archive` of an FMU."""
    return check_archive(path, "FMU")


def check_ssp_archive(path: Path | str) -> ArchiveSummary:
    """:func:`check_archive` of an SSP archive."""
    return check_archive(path, "SSP")
