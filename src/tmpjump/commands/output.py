"""Small output helpers shared by the subcommands (JSON to stdout, aligned tables, progress lines)."""

from __future__ import annotations

import sys
import threading
import time
from typing import Any, Callable, Sequence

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


def progress_printer(label: str, origin: float | None = None) -> Callable[[str], None]:
    """A function printing one progress line on stderr: ``[label   12 s] message``.

    The seconds count from ``origin`` (a :func:`time.time`; default now): one clock for every stage
    of a command. Safe to call from several threads (a build reports from its compiling threads).
    """
    start = time.time() if origin is None else origin
    lock = threading.Lock()

    def show(message: str) -> None:
        with lock:
            sys.stderr.write(f"[{label} {time.time() - start:6.0f} s] {message}\n")
            sys.stderr.flush()

    return show
