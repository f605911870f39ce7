"""How a command's failure reaches the user: one line on stderr and an exit status, never a traceback.

:func:`run_handler` runs a command's handler and turns every exception that escapes it into one
line starting with ``error:``:

==================================================  ======  ===============================================
exception                                           status  line
==================================================  ======  ===============================================
:class:`~tmpjump.errors.TMPJumpError` (bad input)    2       its message
``MemoryError``                                     2       "not enough memory ... (smaller sizes)"
``csv.Error``                                       2       "cannot read the CSV input: ..."
``OSError`` (a file that cannot be read or written)  2       "<file>: <reason>"
anything else (a bug)                               1       "internal error: <type>: <message>" and how to
                                                            see the traceback
==================================================  ======  ===============================================

Only the project's own input errors are exit 2: the library checks its inputs and raises
TMPJumpError naming the value and what is allowed. A ``ValueError``, ``ArithmeticError`` or
``LinAlgError`` escaping from numpy, scipy or our own code means an input slipped past those
checks or a computation is wrong, and either is a bug to report, not the user's mistake.

``BrokenPipeError`` (the reader went away) and ``KeyboardInterrupt`` pass through to the caller,
which ends such a run in its own way. ``TMPJUMP_TRACEBACK=1`` prints the traceback as well.

Warnings raised while the command runs (numpy's RuntimeWarnings on overflow, ...) are held back:
a command that fails prints only its error line, since the warnings are symptoms of the same bad
input; a command that succeeds shows each distinct warning once, as Python would.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import traceback
import warnings
from typing import Callable

from tmpjump.errors import TMPJumpError

EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 1
MAX_MESSAGE_CHARS = 400
"""An exception's text is cut here (a library message may print a whole array)."""
TRACEBACK_VARIABLE = "TMPJUMP_TRACEBACK"


def one_line(text: object, limit: int = MAX_MESSAGE_CHARS) -> str:
    """``text`` on one line (whitespace runs collapsed), cut to ``limit`` characters."""
    flat = " ".join(str(text).split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


def describe(exc: BaseException) -> tuple[int, str]:
    """The exit status and the one-line message (without ``error: ``) for an exception."""
    text = one_line(exc)
    kind = type(exc).__name__
    if isinstance(exc, TMPJumpError):
        return EXIT_BAD_INPUT, text
    if isinstance(exc, MemoryError):
        return EXIT_BAD_INPUT, ("not enough memory for this request (MemoryError): ask for fewer points, "
                                "samples, workers or a smaller population")
    if isinstance(exc, csv.Error):
        return EXIT_BAD_INPUT, f"cannot read the CSV input: {text}"
    if isinstance(exc, OSError):
        where = exc.filename if exc.filename is not None else ""
        reason = exc.strerror or text
        return EXIT_BAD_INPUT, f"{where}: {reason}" if where else f"{kind}: {reason}"
    return EXIT_INTERNAL, (f"internal error: {kind}: {text} (please report it; {TRACEBACK_VARIABLE}=1 shows "
                           "the traceback)")


def run_handler(handler: Callable[[argparse.Namespace], int | None], args: argparse.Namespace) -> int:
    """Run a command's handler; return its exit status, every failure reported as one line on stderr."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        try:
            status = int(handler(args) or 0)
        except (BrokenPipeError, KeyboardInterrupt):
            raise
        except Exception as exc:  # noqa: BLE001 - every failure becomes one line
            if os.environ.get(TRACEBACK_VARIABLE):
                traceback.print_exc()
            code, message = describe(exc)
            sys.stderr.write(f"error: {message}\n")
            return code
    for warning in caught:  # success: the warnings are news, shown as Python shows them
        sys.stderr.write(warnings.formatwarning(warning.message, warning.category, warning.filename, warning.lineno))
    return status
