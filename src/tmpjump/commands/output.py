"""Small output helpers shared by the subcommands (JSON to stdout, aligned tables)."""

from __future__ import annotations

import sys
from typing import Any, Sequence

from tmpjump.file_io import json_text


def print_json(obj: Any) -> None:
    """Print one JSON object on stdout (full float precision)."""
    sys.stdout.write(json_text(obj))


def format_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A Markdown table (pipes), numbers formatted with 6 significant digits."""
    def cell(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.6g}"
        return str(v)

    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)
