"""Ending a process that has run a pythonfmu FMU in-process, around a known pythonfmu bug.

pythonfmu 0.7.0's binary (``libpythonfmu-export``, inside every pythonfmu FMU) has an exit-time
destructor, ``finalizePythonInterpreter``, that reads a block its own static destructors have
already freed: valgrind memcheck shows "Invalid read of size 4 ... in finalizePythonInterpreter,
block free'd by __run_exit_handlers" at the end of every Python process that instantiated such an
FMU (see also PythonFMU issue #228, "free(): corrupted unsorted chunks" after a simulation). Most of
the time nothing visible happens; rarely glibc aborts the process with "corrupted double-linked
list" *after* all its work and output are done, turning a success into exit status 134.

Processes of ours that run pythonfmu FMUs (the ``tmpjump`` console script, the test session) end
through :func:`exit_now` once everything is flushed, which skips the broken destructor. Our
native FMUs do not have this problem.
"""

from __future__ import annotations

import os
import sys

PYTHONFMU_SLAVE_MODULE = "tmpjump_slave"
"""The module every pythonfmu FMU of ours imports when it is instantiated (fmu_src/pythonfmu/)."""


def pythonfmu_was_loaded() -> bool:
    """True if a pythonfmu FMU of ours has been instantiated in this process."""
    return PYTHONFMU_SLAVE_MODULE in sys.modules


def exit_now(status: int) -> None:
    """Flush stdout and stderr and end the process at once with ``status`` (no exit handlers)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(status)
