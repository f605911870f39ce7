"""The ``tmpjump`` command line: one console script, one subcommand per job.

Each subcommand lives in its own module under :mod:`tmpjump.commands` and provides
``register(subparsers)``; the module list is :data:`tmpjump.commands.COMMAND_MODULES`.
Every error caused by the user's input ends the program with exit status 2 and one line on
stderr that starts with ``error:``, never a traceback; any other failure is one line too, with
exit status 1 (:mod:`tmpjump.commands.error_report`). A reader that goes away early
(``tmpjump jump | head -1``) ends the program quietly with status 141, as a shell reports a
tool ended by SIGPIPE.
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import os
import re
import sys
from typing import NoReturn, Sequence

from tmpjump.commands import COMMAND_MODULES
from tmpjump.commands.error_report import run_handler
from tmpjump.commands.output_files import OUTPUT_RULE

DESCRIPTION = """\
Nonlinear TMP origami springs: force law, reference jump solver, FMUs and design studies.

Units: every flag says its unit in its name (--c-mm, --alpha-deg, --m1-g); results are SI
(m, s, N, J) and JSON keys carry their unit (airtime_s, clearance_m, F_N).
"""


EXIT_BROKEN_PIPE = 141
"""128 + SIGPIPE: the status of a command whose reader went away before it finished writing."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr starting with 'error:'."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"error: {message}{_closest_choice(message)} (see '{self.prog} --help')\n")
        raise SystemExit(2)


class _Version(argparse.Action):
    """``--version``: the package's version and the batch engine of this machine (:func:`engine_report`)."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        from importlib import metadata

        from tmpjump.simulation.batch import engine_report

        try:
            version = metadata.version("tmpjump")
        except metadata.PackageNotFoundError:  # run from a source tree that is not installed
            version = "(not installed)"
        print(f"tmpjump {version}\n{engine_report()}")
        parser.exit()


def _closest_choice(message: str) -> str:
    """``"; did you mean 'paper'?"`` for argparse's "invalid choice: 'pape' (choose from ...)", else ''."""
    found = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
    if not found:
        return ""
    choices = re.findall(r"'([^']*)'", found.group(2))
    close = difflib.get_close_matches(found.group(1), choices, n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


def build_parser() -> argparse.ArgumentParser:
    """The full parser, with every subcommand registered."""
    parser = _Parser(prog="tmpjump", description=DESCRIPTION, epilog=OUTPUT_RULE,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action=_Version, nargs=0,
                        help="print the version and which batch engine runs here (the C library loaded), then exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    _mark_command_parsers(parser)
    return parser


def _mark_command_parsers(parser: argparse.ArgumentParser) -> None:
    """Let every (sub)command put its own parser into the namespace, so that an unknown flag is
    reported by the command it was given to (the innermost one's default wins)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for command in action.choices.values():
                command.set_defaults(_command_parser=command)
                _mark_command_parsers(command)


def _unrecognized(parser: argparse.ArgumentParser, extra: Sequence[str]) -> NoReturn:
    """Report unknown arguments from the command's parser, with the closest flag it has."""
    flags = [o for action in parser._actions for o in action.option_strings]
    hints = []
    for word in extra:
        if word.startswith("--"):
            close = difflib.get_close_matches(word.split("=", 1)[0].replace("_", "-"), flags, n=1, cutoff=0.75)
            hints += [f"did you mean {close[0]}?"] if close else []
    parser.error(f"unrecognized arguments: {' '.join(extra)}" + (f"; {' '.join(hints)}" if hints else ""))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:
        _unrecognized(getattr(args, "_command_parser", parser), extra)
    try:
        return run_handler(args.handler, args)  # any failure: one line (commands/error_report.py)
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130


def run_console(argv: Sequence[str] | None = None) -> int:
    """:func:`main` as the console script runs it; returns the exit status.

    A reader that went away (``tmpjump jump | head -1``) ends the command quietly with
    :data:`EXIT_BROKEN_PIPE`: no traceback, and no message from Python's final flush.
    """
    try:
        try:
            status = main(argv)
        except SystemExit as exc:  # --help, usage errors: their text may still sit in stdout's buffer
            status = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
        sys.stdout.flush()  # a reader that has gone is found here, not in the interpreter's exit
    except BrokenPipeError:
        _silence_output()
        status = EXIT_BROKEN_PIPE
    return status


def entry_point() -> None:
    """The console script: run :func:`run_console` and exit with its status.

    If a pythonfmu FMU ran in this process, exit without the exit handlers, whose pythonfmu part
    can abort a finished process (see :mod:`tmpjump.process_exit`).
    """
    from tmpjump.process_exit import exit_now, pythonfmu_was_loaded

    status = run_console()
    if pythonfmu_was_loaded():
        exit_now(status)
    raise SystemExit(status)


def _silence_output() -> None:
    """Point stdout and stderr at the null device: the rest of the output has no reader, and
    Python's final flush would otherwise fail again and print a message about it."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    for stream in (sys.stdout, sys.stderr):
        try:
            os.dup2(devnull, stream.fileno())
        except (OSError, ValueError):  # a stream without a file descriptor: nothing to silence
            pass
    os.close(devnull)


if __name__ == "__main__":  # pragma: no cover
    entry_point()
