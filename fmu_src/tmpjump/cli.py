"""The ``tmpjump`` command line: one console script, one subcommand per job.

Each subcommand lives in its own module under :mod:`tmpjump.commands` and provides
``register(subparsers)``; the module list is :data:`tmpjump.commands.COMMAND_MODULES`.
Every error caused by the user's input ends the program with exit status 2 and one line on
stderr that starts with ``error:``, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import NoReturn, Sequence

from tmpjump.commands import COMMAND_MODULES
from tmpjump.errors import TMPJumpError

DESCRIPTION = """\
Nonlinear TMP origami springs: force law, reference jump solver, FMUs and design studies.

Units: every flag says its unit in its name (--c-mm, --alpha-deg, --m1-g); results are SI
(m, s, N, J) and JSON keys carry their unit (airtime_s, clearance_m, F_N).
"""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr starting with 'error:'."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"error: {message} (see '{self.prog} --help')\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The full parser, with every subcommand registered."""
    parser = _Parser(prog="tmpjump", description=DESCRIPTION,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status = args.handler(args)
    except TMPJumpError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130
    return int(status or 0)


def entry_point() -> None:
    """The console script: run :func:`main` and exit with its status.

    If a pythonfmu FMU ran in this process, exit without the exit handlers, whose pythonfmu part
    can abort a finished process (see :mod:`tmpjump.process_exit`).
    """
    from tmpjump.process_exit import exit_now, pythonfmu_was_loaded

    status = main()
    if pythonfmu_was_loaded():
        exit_now(status)
    raise SystemExit(status)


if __name__ == "__main__":  # pragma: no cover
    entry_point()
