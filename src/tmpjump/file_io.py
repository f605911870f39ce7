"""Files of the design studies: atomic writes of CSV, JSON and figures; reading a user's CSV.

"Atomic": every file is written to a temporary file in the same directory and renamed onto its
name only when complete, so that a failing or interrupted command leaves no half-written
output (and an older complete file stays as it was). The file gets the permissions any other
tool would give it: those of the file it replaces, else what the user's umask leaves of
``rw-rw-rw-`` (the temporary file itself is created owner-only). A failure to write (a full
disk, a folder that became read-only) is an :class:`tmpjump.errors.OutputPathError` naming
the file.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Sequence

from tmpjump.errors import OutputPathError, TMPJumpError


class StudyInputError(TMPJumpError):
    """A study's input file is missing or malformed."""


LINE = "__line__"
"""Key of a CSV row's line number in the rows of :func:`read_csv_table`."""


def _umask() -> int:
    """The process's umask, read without changing it where the system allows (Linux)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)  # elsewhere: set and restore (not thread-safe, but cheap and brief)
    os.umask(mask)
    return mask


def output_mode(target: Path) -> int:
    """The permission bits a written file gets: the replaced file's, else 0o666 minus the umask."""
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except OSError:
        return 0o666 & ~_umask()


@contextmanager
def atomic_path(path: str | Path, suffix: str | None = None) -> Iterator[Path]:
    """A temporary path next to ``path``; renamed onto ``path`` when the block ends without error.

    Raises
    ------
    OutputPathError
        If the folder cannot be made, or the file cannot be created, written or renamed.
    """
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=suffix or target.suffix, dir=target.parent)
        os.close(fd)
    except OSError as exc:
        raise OutputPathError(f"cannot write {target}: {exc.strerror or exc}") from None
    try:
        yield Path(tmp)
        os.chmod(tmp, output_mode(target))
        os.replace(tmp, target)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError) and not isinstance(exc, BrokenPipeError):
            raise OutputPathError(f"cannot write {target}: {exc.strerror or exc}") from None
        raise


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def _cell(value: Any) -> Any:
    if isinstance(value, float):
        return "" if not math.isfinite(value) else repr(float(value))  # float(): no "np.float64(...)"
    return value


def csv_text(columns: Sequence[str], rows: Sequence[dict[str, Any]]) -> str:
    """A CSV table (header line, full float precision, empty cells for NaN)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _cell(row.get(k, "")) for k in columns})
    return buf.getvalue()


def json_clean(obj: Any) -> Any:
    """NumPy values to plain Python; non-finite floats to None (strict JSON)."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): json_clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_clean(obj.tolist())
    if isinstance(obj, np.generic):
        return json_clean(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def json_text(obj: Any) -> str:
    """Strict JSON (NaN as null), indented."""
    return json.dumps(json_clean(obj), indent=2) + "\n"


MAX_CSV_BYTES = 100_000_000
"""Largest CSV input read (it is read whole)."""


def read_csv_table(path: str | Path, required: Sequence[Sequence[str]]) -> tuple[list[str], list[dict[str, str]]]:
    """The header and rows of a user's CSV file.

    Parameters
    ----------
    path : path
        The file.
    required : sequence of column sets
        The header must contain every column of at least one of these sets.

    Raises
    ------
    StudyInputError
        If the file is missing, unreadable, empty, or lacks the required columns.
    """
    p = Path(path)
    if not p.is_file():
        raise StudyInputError(f"CSV file {str(p)!r} does not exist")
    if p.stat().st_size > MAX_CSV_BYTES:
        raise StudyInputError(f"CSV file {str(p)!r} has {p.stat().st_size:,} bytes: at most {MAX_CSV_BYTES:,} "
                              "(a measured curve is a few thousand rows)")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise StudyInputError(f"cannot read CSV file {str(p)!r}: {exc}") from exc
    if not text.strip():
        raise StudyInputError(f"CSV file {str(p)!r} is empty")
    reader = csv.DictReader(io.StringIO(text))
    header = [h.strip() for h in (reader.fieldnames or [])]
    reader.fieldnames = header
    if not any(all(c in header for c in cols) for cols in required):
        wanted = " or ".join("(" + ", ".join(cols) + ")" for cols in required)
        raise StudyInputError(f"CSV file {str(p)!r} has columns {', '.join(header) or 'none'}; "
                              f"it needs the columns {wanted}")
    rows = []
    try:
        for row in reader:
            if not any((v or "").strip() for k, v in row.items() if k is not None):
                continue  # a blank line
            if None in row or any(v is None for v in row.values()):
                raise StudyInputError(f"CSV file {str(p)!r}, line {reader.line_num}: "
                                      f"{len(header)} cells expected")
            cleaned = {k: (v or "").strip() for k, v in row.items()}
            cleaned[LINE] = str(reader.line_num)
            rows.append(cleaned)
    except csv.Error as exc:  # e.g. a cell over the csv module's 131,072-character field limit
        raise StudyInputError(f"CSV file {str(p)!r}, line {reader.line_num + 1}: not a table of numbers ({exc})") from None
    if not rows:
        raise StudyInputError(f"CSV file {str(p)!r} has a header but no data rows")
    return header, rows


PLAIN_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
"""A number as data files write one: digits with an optional point and exponent. Python's ``float``
also reads ``1_0`` (as 10), ``inf`` and ``nan``, which no measurement means."""


def csv_float(row: dict[str, str], column: str, path: str | Path) -> float:
    """A finite plain number (:data:`PLAIN_NUMBER`) from a CSV cell, or a clear error naming the
    file, line and column."""
    text, line = row.get(column, ""), row.get(LINE, "?")
    if not PLAIN_NUMBER.fullmatch(text.strip()):
        raise StudyInputError(f"CSV file {str(path)!r}, line {line}, column {column}: "
                              f"{text!r} is not a plain number (digits, a point, an exponent)")
    value = float(text)
    if not math.isfinite(value):
        raise StudyInputError(f"CSV file {str(path)!r}, line {line}, column {column}: {text!r} is not finite")
    return value
