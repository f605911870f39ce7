"""Reading a universal tester's export of load-unload cycles: columns, units, order.

A cycle file is a delimited text table (comma, semicolon or tab) with a header line. Lines
starting with ``#`` before or after the header are comments (tester exports put metadata there).
Columns, recognised by name (case-insensitive, extra columns are ignored):

* displacement (compression): ``u``, ``displacement``, ``compression``, ``extension``,
  ``position`` or ``deflection``;
* force: ``F``, ``force`` or ``load``;
* optional ``cycle`` (the cycle number of each row) and ``t``/``time`` (rows are then put in
  time order; otherwise the file's row order is taken as the time order).

Units are part of the column name, as ``u_mm``, ``u [mm]`` or ``u (mm)``, or given by the caller
(the CLI's ``--u-unit`` / ``--F-unit``) when the header states none. Everything returned is SI.
"""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tmpjump.errors import TMPJumpError

FloatArray = NDArray[np.float64]


class CycleFileError(TMPJumpError):
    """A cycle file that cannot be read (missing, malformed, no unit, unknown unit)."""


LENGTH_UNITS: dict[str, float] = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "in": 0.0254}
"""Displacement units, in metres."""
FORCE_UNITS: dict[str, float] = {"N": 1.0, "kN": 1e3, "mN": 1e-3, "lbf": 4.4482216152605, "gf": 9.80665e-3}
"""Force units, in newtons (lbf and gf: the international pound-force and gram-force)."""

DISPLACEMENT_NAMES = ("u", "displacement", "compression", "extension", "position", "deflection")
FORCE_NAMES = ("f", "force", "load")
CYCLE_NAMES = ("cycle",)
TIME_NAMES = ("t", "time")

_HEADER = re.compile(r"^\s*(?P<name>[A-Za-z]+)\s*(?:[_ ]\s*(?P<u1>[A-Za-zµ]+)|[\[(]\s*(?P<u2>[A-Za-zµ]+)\s*[\])])?\s*$")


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
    """

    u: FloatArray
    F: FloatArray
    cycle: NDArray[np.int64] | None
    units: dict[str, str]
    source: str


def _unit(table: dict[str, float], text: str) -> str | None:
    """The unit of ``table`` called ``text`` (case-insensitive), or None."""
    for key in table:
        if key.lower() == text.lower():
            return key
    return None


def parse_column(header: str) -> tuple[str, str | None]:
    """A column header's name (lower case) and stated unit: ``"u [mm]" -> ("u", "mm")``."""
    match = _HEADER.match(header)
    if match is None:
        return header.strip().lower(), None
    return match["name"].lower(), match["u1"] or match["u2"]


def _resolve_unit(kind: str, column: str, stated: str | None, flag: str | None, table: dict[str, float]) -> str:
    known = ", ".join(table)
    if flag is not None and _unit(table, flag) is None:
        raise CycleFileError(f"unknown {kind} unit {flag!r}: allowed {known}")
    if stated is not None:
        unit = _unit(table, stated)
        if unit is None:
            raise CycleFileError(f"column {column!r}: unknown {kind} unit {stated!r}: allowed {known}")
        if flag is not None and _unit(table, flag) != unit:
            raise CycleFileError(f"column {column!r} states {unit} but the {kind} unit flag says {flag}: "
                                 "give the flag only for a header without a unit")
        return unit
    if flag is None:
        name = "u_mm" if kind == "displacement" else "F_N"
        option = "--u-unit mm" if kind == "displacement" else "--F-unit N"
        raise CycleFileError(f"column {column!r} states no {kind} unit: name it like {name} (or "
                             f"{name.split('_')[0]} [{name.split('_')[1]}]) or pass {option}")
    return _unit(table, flag)  # type: ignore[return-value]


def _required(index: int | None) -> int:
    """A column index that :func:`_find` with ``required=True`` returned (it raises when absent)."""
    assert index is not None
    return index


def _find(header: list[str], names: tuple[str, ...], what: str, path: str, required: bool) -> int | None:
    found = [i for i, h in enumerate(header) if parse_column(h)[0] in names]
    if len(found) > 1:
        raise CycleFileError(f"cycle file {path!r} has several {what} columns "
                             f"({', '.join(header[i] for i in found)}): keep one")
    if not found:
        if required:
            raise CycleFileError(f"cycle file {path!r} has columns {', '.join(header) or 'none'}; it needs a "
                                 f"{what} column (named {' or '.join(names[:3])}..., e.g. "
                                 f"{'u_mm' if what == 'displacement' else 'F_N'})")
        return None
    return found[0]


def _number(text: str, path: str, line: int, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise CycleFileError(f"cycle file {path!r}, line {line}, column {column!r}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise CycleFileError(f"cycle file {path!r}, line {line}, column {column!r}: {text!r} is not finite")
    return value


def read_cycle_file(path: str | Path, *, u_unit: str | None = None, F_unit: str | None = None) -> CycleData:
    """The rows of a cycle file, in time order, SI.

    Parameters
    ----------
    path : path
        The file.
    u_unit, F_unit : str, optional
        Units for a header that states none (``mm``, ``m``, ``in``...; ``N``, ``kN``, ``lbf``...).

    Raises
    ------
    CycleFileError
        If the file is missing or unreadable, lacks a displacement or force column, states no or
        an unknown unit, or holds a cell that is not a finite number.
    """
    p = Path(path)
    name = str(p)
    if not p.is_file():
        raise CycleFileError(f"cycle file {name!r} does not exist")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise CycleFileError(f"cannot read cycle file {name!r}: {exc}") from exc
    lines = [(i + 1, line) for i, line in enumerate(text.splitlines())
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise CycleFileError(f"cycle file {name!r} is empty")
    first = lines[0][1]
    delimiter = max((",", ";", "\t"), key=first.count)
    rows = list(csv.reader(io.StringIO("\n".join(line for _, line in lines)), delimiter=delimiter))
    header = [h.strip() for h in rows[0]]
    iu = _required(_find(header, DISPLACEMENT_NAMES, "displacement", name, True))
    iF = _required(_find(header, FORCE_NAMES, "force", name, True))
    ic = _find(header, CYCLE_NAMES, "cycle", name, False)
    it = _find(header, TIME_NAMES, "time", name, False)
    unit_u = _resolve_unit("displacement", header[iu], parse_column(header[iu])[1], u_unit, LENGTH_UNITS)
    unit_F = _resolve_unit("force", header[iF], parse_column(header[iF])[1], F_unit, FORCE_UNITS)
    data = []
    for (line, _), cells in zip(lines[1:], rows[1:]):
        if len(cells) != len(header):
            raise CycleFileError(f"cycle file {name!r}, line {line}: {len(cells)} cells, the header has {len(header)}")
        used = [i for i in (iu, iF, ic, it) if i is not None]
        data.append([_number(cells[i].strip(), name, line, header[i]) for i in used])
    if len(data) < 3:
        raise CycleFileError(f"cycle file {name!r} has {len(data)} data rows: a cycle needs many more")
    table = np.array(data)
    column = {key: k for k, key in enumerate(k for k, i in (("u", iu), ("F", iF), ("cycle", ic), ("t", it))
                                              if i is not None)}
    order = np.argsort(table[:, column["t"]], kind="stable") if "t" in column else np.arange(len(table))
    table = table[order]
    cycle = None
    if "cycle" in column:
        labels = table[:, column["cycle"]]
        if np.any(labels != np.round(labels)):
            raise CycleFileError(f"cycle file {name!r}: the cycle column must hold whole numbers")
        cycle = labels.astype(np.int64)
    from_flags = parse_column(header[iu])[1] is None or parse_column(header[iF])[1] is None
    return CycleData(u=table[:, column["u"]] * LENGTH_UNITS[unit_u], F=table[:, column["F"]] * FORCE_UNITS[unit_F],
                     cycle=cycle, units={"u": unit_u, "F": unit_F, "from": "flags" if from_flags else "header"},
                     source=name)
