"""Reading a universal tester's export of load-unload cycles: columns, units, numbers, order.

A cycle file is a delimited text table (comma, semicolon or tab: the one that splits the last
lines into equal numbers of cells) as testing machines export it:

* **Text**: UTF-8 (with or without BOM); a file that is not UTF-8 is read as Latin-1 (the
  ``µ`` of ``µm`` written by Windows software), with a note.
* **Preamble**: lines before the header (test name, date, specimen, operator, with or without
  ``#``) are skipped, with a note. Lines starting with ``#`` are comments anywhere. The header
  is the first line with the table's number of cells that is followed by numbers (or by a
  units row and numbers).
* **Units**: in the column name (``u_mm``, ``u [mm]``, ``Load (N)``), in a units row under the
  names (``(mm)``, ``[N]``, ``mm``: the two-row header of Instron Bluehill and others), or by
  the caller (``--u-unit`` / ``--F-unit``) when the file states none.
* **Numbers**: a decimal point or a decimal comma (``0,25``: detected when the separator is
  not a comma and the cells hold commas and no points, or given by the caller). Only plain
  decimal numbers are read: ``1_0``, ``1.234,5``, ``nan`` and ``inf`` are refused with their line.
* **Columns**, recognised by name (case-insensitive; a name or one of its words; extra columns
  are ignored), or chosen by the caller by name or 1-based number (``--u-column``,
  ``--F-column``):

  - displacement (compression): ``u``, ``displacement``, ``compression``, ``extension``,
    ``position``, ``deflection``, ``weg``;
  - force: ``F``, ``force``, ``load``, ``kraft``;
  - optional ``cycle`` (the cycle number of each row) and ``t``/``time``/``zeit`` (rows are then
    put in time order; otherwise the file's row order is the time order).

Every refusal is a :class:`CycleFileError` of one line naming the line of the file and what to
pass. Everything returned is SI.
"""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tmpjump.errors import TMPJumpError
from tmpjump.file_io import PLAIN_NUMBER
from tmpjump.input_files import InputFileError, read_input_bytes

FloatArray = NDArray[np.float64]


class CycleFileError(TMPJumpError):
    """A cycle file that cannot be read (missing, malformed, no unit, unknown unit)."""


LENGTH_UNITS: dict[str, float] = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6,
                                  "in": 0.0254}
"""Displacement units, in metres (``µm`` with the micro sign or the Greek mu)."""
FORCE_UNITS: dict[str, float] = {"N": 1.0, "kN": 1e3, "mN": 1e-3, "lbf": 4.4482216152605, "gf": 9.80665e-3}
"""Force units, in newtons (lbf and gf: the international pound-force and gram-force)."""
TIME_UNITS: dict[str, float] = {"s": 1.0, "ms": 1e-3, "min": 60.0, "h": 3600.0}
"""Time units, in seconds (the time column orders the rows and times a dwell)."""

DISPLACEMENT_NAMES = ("u", "displacement", "compression", "extension", "position", "deflection", "weg")
FORCE_NAMES = ("f", "force", "load", "kraft")
CYCLE_NAMES = ("cycle",)
TIME_NAMES = ("t", "time", "zeit")
DECIMALS = ("point", "comma")

_BRACKETED = re.compile(r"^(?P<name>.*?)\s*[\[(]\s*(?P<unit>[^\[\]()]*?)\s*[\])]\s*$")
_SUFFIXED = re.compile(r"^(?P<name>.+?)[_ ](?P<unit>[A-Za-zµμ]+)$")
_NUMBER_LIKE = re.compile(r"[+-]?[\d.,]*\d[\d.,]*(?:[eE][+-]?\d+)?")
_KNOWN_UNITS = {k.lower() for k in (*LENGTH_UNITS, *FORCE_UNITS, *TIME_UNITS)}


@dataclass(frozen=True)
class CycleData:
    """The rows of a cycle file in time order, SI.

    Attributes
    ----------
    u : ndarray
        Displacement (compression), m, as measured (offsets not removed).
    F : ndarray
        Force, N, as measured.
    cycle : ndarray or None
        The cycle number of each row, if the file has a ``cycle`` column.
    units : dict
        ``{"u": unit, "F": unit, "from": "header" | "flags"}``.
    source : str
        The file name (for messages).
    t : ndarray or None
        Time of each row, s (as written if the file states no time unit), if the file has a
        time column.
    notes : tuple of str
        What the reader skipped or assumed (preamble, encoding, decimal comma, units row).
    """

    u: FloatArray
    F: FloatArray
    cycle: NDArray[np.int64] | None
    units: dict[str, str]
    source: str
    t: FloatArray | None = None
    notes: tuple[str, ...] = field(default=())


@dataclass(frozen=True)
class ReadingOptions:
    """How to read a cycle file where the file itself does not say (the CLI's reading flags).

    Attributes
    ----------
    u_unit, F_unit : str, optional
        Units for columns whose header states none.
    u_column, F_column : str, optional
        The displacement and force columns: a header name or a 1-based column number.
    decimal : {"point", "comma"}, optional
        The decimal separator (default: detected).
    """

    u_unit: str | None = None
    F_unit: str | None = None
    u_column: str | None = None
    F_column: str | None = None
    decimal: str | None = None


def _unit(table: dict[str, float], text: str) -> str | None:
    """The unit of ``table`` called ``text`` (case-insensitive), or None."""
    for key in table:
        if key.lower() == text.lower():
            return key
    return None


def parse_column(header: str) -> tuple[str, str | None]:
    """A column header's name (lower case) and stated unit: ``"u [mm]" -> ("u", "mm")``.

    A unit is what stands in brackets at the end (``Load (N)``, ``Weg [mm]``), the letters after
    the last underscore (``u_mm``), or a known unit after the last space (``F N``); otherwise the
    whole text is the name.
    """
    text = header.strip()
    match = _BRACKETED.match(text)
    if match is not None and match["name"]:
        return match["name"].strip().lower(), match["unit"] or None
    match = _SUFFIXED.match(text)
    if match is not None and (match["unit"].lower() in _KNOWN_UNITS or text[match.end("name")] == "_"):
        return match["name"].strip().lower(), match["unit"]
    return text.lower(), None


def _units_row_unit(cell: str) -> str | None:
    """The unit a units-row cell states (``(mm)``, ``[N]``, ``mm``), or None for an empty cell."""
    text = cell.strip().strip("[]()").strip()
    return text or None


def _is_units_row(cells: list[str]) -> bool:
    units = [_units_row_unit(c) for c in cells]
    return any(u is not None and u.lower() in _KNOWN_UNITS for u in units) and not any(
        PLAIN_NUMBER.fullmatch(c.strip()) for c in cells)


def _resolve_unit(kind: str, column: str, stated: str | None, flag: str | None, table: dict[str, float]) -> str:
    known = ", ".join(table)
    option = "--u-unit" if kind == "displacement" else "--F-unit"
    if flag is not None and _unit(table, flag) is None:
        raise CycleFileError(f"unknown {kind} unit {flag!r}: allowed {known}")
    if stated is not None:
        unit = _unit(table, stated)
        if unit is None:
            raise CycleFileError(f"column {column!r}: unknown {kind} unit {stated!r}: allowed {known} (name the "
                                 f"column like u_mm or pass {option} and --{'u' if kind == 'displacement' else 'F'}"
                                 "-column for another column)")
        if flag is not None and _unit(table, flag) != unit:
            raise CycleFileError(f"column {column!r} states {unit} but {option} says {flag}: "
                                 "give the flag only for a header without a unit")
        return unit
    if flag is None:
        name = "u_mm" if kind == "displacement" else "F_N"
        example = "--u-unit mm" if kind == "displacement" else "--F-unit N"
        raise CycleFileError(f"column {column!r} states no {kind} unit: name it like {name} (or "
                             f"{name.split('_')[0]} [{name.split('_')[1]}]) or pass {example}")
    return _unit(table, flag)  # type: ignore[return-value]


def _words(name: str) -> list[str]:
    return [w for w in re.split(r"[^a-zäöüßµμ]+", name) if w]


def _describe(header: list[str]) -> str:
    return ", ".join(f"{i + 1} {h!r}" for i, h in enumerate(header)) or "none"


def _chosen(header: list[str], choice: str, option: str, path: str) -> int:
    """The column a ``--u-column`` / ``--F-column`` value names (a 1-based number or a name)."""
    text = choice.strip()
    if text.isdigit():
        k = int(text)
        if not 1 <= k <= len(header):
            raise CycleFileError(f"{option} {choice}: cycle file {path!r} has columns 1 to {len(header)} "
                                 f"({_describe(header)})")
        return k - 1
    found = [i for i, h in enumerate(header) if text.lower() in (h.strip().lower(), parse_column(h)[0])]
    if len(found) != 1:
        what = "no column" if not found else "several columns"
        raise CycleFileError(f"{option} {choice!r}: cycle file {path!r} has {what} of that name (columns: "
                             f"{_describe(header)}); pass the name as written or the column's number")
    return found[0]


def _find(header: list[str], names: tuple[str, ...], what: str, path: str, option: str | None) -> int | None:
    """The column of a kind: by exact name, else by one word of the name; None if absent."""
    parsed = [parse_column(h)[0] for h in header]
    found = [i for i, n in enumerate(parsed) if n in names]
    if not found:
        found = [i for i, n in enumerate(parsed) if any(w in names for w in _words(n))]
    if len(found) > 1:
        listed = ", ".join(f"{i + 1} {header[i]!r}" for i in found)
        keep = f"pass {option} NAME or NUMBER" if option else "keep one"
        raise CycleFileError(f"cycle file {path!r} has several {what} columns ({listed}): {keep}")
    if not found:
        if option is None:
            return None
        raise CycleFileError(f"cycle file {path!r} has columns {_describe(header)}; none is recognised as the "
                             f"{what} (named {' or '.join(names[:3])}..., e.g. "
                             f"{'u_mm' if what == 'displacement' else 'F_N'}): pass {option} NAME or NUMBER")
    return found[0]


def _number(text: str, decimal: str) -> float | None:
    """A plain decimal number (a point or, with ``decimal="comma"``, a comma), or None."""
    cell = text.strip()
    if decimal == "comma":
        if "." in cell:
            return None
        cell = cell.replace(",", ".")
    if not PLAIN_NUMBER.fullmatch(cell):
        return None
    return float(cell)


def _decode(data: bytes) -> tuple[str, str | None]:
    """The text of the file, and a note when it was not UTF-8."""
    try:
        return data.decode("utf-8-sig"), None
    except UnicodeDecodeError as exc:
        # Latin-1 maps every byte to a character: the Windows exports that write µ as byte 0xB5.
        return data.decode("latin-1"), f"not UTF-8 text (byte {exc.start}): read as Latin-1"


def _delimiter(lines: list[tuple[int, str]], path: str) -> tuple[str, int]:
    """The separator that splits most (4 in 5) of the file's last lines into the same number (>= 2)
    of cells, and that number (a stray line is refused later, with its line number)."""
    tail = [text for _, text in lines[-50:]]
    for delimiter in ("\t", ";", ","):
        counts = [len(cells) for cells in csv.reader(tail, delimiter=delimiter)]
        width = max(set(counts), key=counts.count)
        if width >= 2 and 5 * counts.count(width) >= 4 * len(counts):
            return delimiter, width
    raise CycleFileError(f"cycle file {path!r}: no separator splits its last lines (from line {lines[-50:][0][0]}) "
                         "into the same number of columns: a comma, semicolon or tab separated table expected")


def _decimal(rows: list[list[str]], delimiter: str, flag: str | None, path: str) -> str:
    """The decimal separator: the flag, else a comma if the cells hold commas and no points."""
    if flag is not None:
        if flag not in DECIMALS:
            raise CycleFileError(f"unknown decimal separator {flag!r}: allowed {', '.join(DECIMALS)}")
        return flag
    # the last rows are data (a preamble's dates such as 24.12.2026 stand above them)
    cells = [c for row in rows[-200:] for c in row if _NUMBER_LIKE.fullmatch(c)]
    commas = any("," in c for c in cells)
    points = any("." in c for c in cells)
    if commas and points:
        raise CycleFileError(f"cycle file {path!r}: numbers with both decimal points and commas: pass "
                             "--decimal point or --decimal comma")
    return "comma" if commas else "point"


def _has_number(cells: list[str], decimal: str) -> bool:
    return any(_number(c, decimal) is not None for c in cells)


def _header_at(rows: list[list[str]], width: int, decimal: str) -> tuple[int, bool] | None:
    """(index of the header row, whether a units row follows it), or None.

    The header is the first row of the table's width without a number whose next rows (up to
    three, after a units row if there is one) hold numbers, the first of them in as many cells.
    """
    for k, cells in enumerate(rows[:-1]):
        if len(cells) != width or _has_number(cells, decimal):
            continue
        units_row = _is_units_row(rows[k + 1])
        below = rows[k + 2 if units_row else k + 1:][:3]
        if below and len(below[0]) == width and all(_has_number(r, decimal) for r in below):
            return k, units_row
    return None


def read_cycle_file(path: str | Path, *, u_unit: str | None = None, F_unit: str | None = None,
                    options: ReadingOptions | None = None) -> CycleData:
    """The rows of a cycle file, in time order, SI (module notes: what is read).

    Parameters
    ----------
    path : path
        The file.
    u_unit, F_unit : str, optional
        Units for a header that states none (``mm``, ``m``, ``in``...; ``N``, ``kN``, ``lbf``...);
        override the ones of ``options``.
    options : ReadingOptions, optional
        Column choice, units and decimal separator where the file does not say.

    Raises
    ------
    CycleFileError
        If the file is missing or unreadable, has no header, lacks a displacement or force
        column, states no or an unknown unit, or holds a cell that is not a finite number.
    """
    opts = options or ReadingOptions()
    u_unit = u_unit if u_unit is not None else opts.u_unit
    F_unit = F_unit if F_unit is not None else opts.F_unit
    name = str(Path(path))
    try:
        raw = read_input_bytes(path, "cycle file")
    except InputFileError as exc:
        raise CycleFileError(str(exc)) from None
    text, encoding_note = _decode(raw)
    notes = [encoding_note] if encoding_note else []
    lines = [(i + 1, line) for i, line in enumerate(text.splitlines())
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise CycleFileError(f"cycle file {name!r} is empty")
    delimiter, width = _delimiter(lines, name)
    rows = [[c.strip() for c in cells] for cells in csv.reader([t for _, t in lines], delimiter=delimiter)]
    decimal = _decimal([r for r in rows if len(r) == width], delimiter, opts.decimal, name)
    found = _header_at(rows, width, decimal)
    if found is None:
        raise CycleFileError(f"cycle file {name!r}: no header line (column names such as u_mm,F_N) above the "
                             f"numbers (first data line {lines[0][0]}): add one")
    k, units_row = found
    if k > 0:
        notes.append(f"lines {lines[0][0]}-{lines[k - 1][0]} before the header (line {lines[k][0]}) skipped "
                     "as a preamble")
    header = rows[k]
    stated = [parse_column(h)[1] for h in header]
    if units_row:
        below = [_units_row_unit(c) for c in rows[k + 1]]
        for i, unit in enumerate(below):
            if unit is not None and stated[i] is not None and unit.lower() != stated[i].lower():  # type: ignore[union-attr]
                raise CycleFileError(f"cycle file {name!r}, line {lines[k + 1][0]}: column {header[i]!r} states "
                                     f"{stated[i]} in its name and {unit} in the units row")
            stated[i] = stated[i] or unit
        notes.append(f"units from the units row (line {lines[k + 1][0]})")
    if decimal == "comma" and opts.decimal is None:
        notes.append("decimal comma detected (pass --decimal point if the commas are not decimal marks)")
    iu = (_chosen(header, opts.u_column, "--u-column", name) if opts.u_column
          else _find(header, DISPLACEMENT_NAMES, "displacement", name, "--u-column"))
    iF = (_chosen(header, opts.F_column, "--F-column", name) if opts.F_column
          else _find(header, FORCE_NAMES, "force", name, "--F-column"))
    assert iu is not None and iF is not None  # _find with an option raises when absent
    if iu == iF:
        raise CycleFileError(f"cycle file {name!r}: displacement and force are both column {iu + 1} "
                             f"({header[iu]!r}): pass --u-column and --F-column")
    others = [i for i in range(len(header)) if i not in (iu, iF)]
    ic = _find([header[i] for i in others], CYCLE_NAMES, "cycle", name, None)
    it = _find([header[i] for i in others], TIME_NAMES, "time", name, None)
    ic = None if ic is None else others[ic]
    it = None if it is None else others[it]
    unit_u = _resolve_unit("displacement", header[iu], stated[iu], u_unit, LENGTH_UNITS)
    unit_F = _resolve_unit("force", header[iF], stated[iF], F_unit, FORCE_UNITS)
    used = [i for i in (iu, iF, ic, it) if i is not None]
    first = k + (2 if units_row else 1)
    data = []
    for (line, _), cells in zip(lines[first:], rows[first:]):
        if len(cells) != len(header):
            raise CycleFileError(f"cycle file {name!r}, line {line}: {len(cells)} cells, the header has "
                                 f"{len(header)} (remove the line or mark it as a comment with '#')")
        values = []
        for i in used:
            value = _number(cells[i], decimal)
            if value is None or not math.isfinite(value):
                hint = (" (a decimal comma: pass --decimal comma)" if decimal == "point" and "," in cells[i]
                        else " (a decimal point: pass --decimal point)" if decimal == "comma" and "." in cells[i]
                        else "")
                raise CycleFileError(f"cycle file {name!r}, line {line}, column {header[i]!r}: {cells[i]!r} is not "
                                     f"a number (a finite plain decimal number expected){hint}")
            values.append(value)
        data.append(values)
    if not data:
        raise CycleFileError(f"cycle file {name!r} has no data rows below its header (line {lines[k][0]})")
    table = np.array(data)
    column = {key: j for j, key in enumerate(key for key, i in (("u", iu), ("F", iF), ("cycle", ic), ("t", it))
                                               if i is not None)}
    order = np.argsort(table[:, column["t"]], kind="stable") if "t" in column else np.arange(len(table))
    table = table[order]
    cycle = None
    if "cycle" in column:
        labels = table[:, column["cycle"]]
        if np.any(labels != np.round(labels)):
            raise CycleFileError(f"cycle file {name!r}: the cycle column {header[ic]!r} must hold whole numbers")  # type: ignore[index]
        cycle = labels.astype(np.int64)
    from_flags = stated[iu] is None or stated[iF] is None
    return CycleData(u=table[:, column["u"]] * LENGTH_UNITS[unit_u], F=table[:, column["F"]] * FORCE_UNITS[unit_F],
                     cycle=cycle, units={"u": unit_u, "F": unit_F, "from": "flags" if from_flags else "header"},
                     source=name, t=None if it is None else table[:, column["t"]] * _time_scale(stated[it]),
                     notes=tuple(notes))


def _time_scale(unit: str | None) -> float:
    """Seconds per unit of the time column (1 for none or one not known: it then only orders rows)."""
    return next((v for k, v in TIME_UNITS.items() if unit is not None and k.lower() == unit.lower()), 1.0)

