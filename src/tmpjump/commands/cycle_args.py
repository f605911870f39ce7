"""Flags of the commands that read a measured load-unload file (cycle, jump --eta-from, calibrate --csv)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from tmpjump.errors import InvalidParameterError
from tmpjump.measurements.cycle import PRELOAD_MODES, SIGN_MODES, CycleAnalysis, analyse_cycle_file
from tmpjump.measurements.cycle_file import DECIMALS, FORCE_UNITS, LENGTH_UNITS, ReadingOptions
from tmpjump.units import MM


def add_cycle_reading_arguments(parser: argparse.ArgumentParser) -> None:
    """The reading flags: units, columns, decimal separator, sign convention, preload, noise."""
    group = parser.add_argument_group("reading a measured load-unload file")
    group.add_argument("--u-unit", default=None, metavar="UNIT",
                       help="displacement unit when the header states none (" + ", ".join(LENGTH_UNITS) + ")")
    group.add_argument("--F-unit", dest="F_unit", default=None, metavar="UNIT",
                       help="force unit when the header states none (" + ", ".join(FORCE_UNITS) + ")")
    group.add_argument("--u-column", default=None, metavar="NAME|NUMBER",
                       help="the displacement column, by header name or 1-based number (default: recognised "
                            "by name: u, displacement, compression, extension, position, deflection, weg)")
    group.add_argument("--F-column", dest="F_column", default=None, metavar="NAME|NUMBER",
                       help="the force column, by header name or 1-based number (default: recognised by name: "
                            "F, force, load, kraft)")
    group.add_argument("--decimal", choices=DECIMALS, default=None,
                       help="decimal separator of the numbers (default: detected; comma as in 0,25)")
    group.add_argument("--sign", choices=SIGN_MODES, default=None,
                       help="sign convention: auto (default: compression is where |F| grows, flipped with a "
                            "note), as-is, flip (compression written as negative u and F), flip-u, flip-F")
    group.add_argument("--flip-sign", action="store_true",
                       help="the tester writes compression as negative displacement and force (= --sign flip)")
    group.add_argument("--preload", choices=PRELOAD_MODES, default=None,
                       help="tare (default): the force at the start of loading is a load-cell offset, subtracted; "
                            "keep: forces as measured")
    group.add_argument("--noise-mm", type=float, default=None, metavar="MM",
                       help="displacement reversals smaller than this are noise, mm (default 2%% of the range)")


def reading_options(args: argparse.Namespace) -> ReadingOptions:
    """The reader's options from the flags."""
    return ReadingOptions(u_unit=args.u_unit, F_unit=args.F_unit, u_column=args.u_column, F_column=args.F_column,
                          decimal=args.decimal)


CYCLE_READING_FLAGS = (("--u-unit", "u_unit"), ("--F-unit", "F_unit"), ("--flip-sign", "flip_sign"),
                       ("--preload", "preload"), ("--noise-mm", "noise_mm"),
                       ("--u-column", "u_column"), ("--F-column", "F_column"), ("--decimal", "decimal"),
                       ("--sign", "sign"))


def check_cycle_reading_arguments(args: argparse.Namespace, applies: bool, needs: str) -> None:
    """Refuse a bad ``--noise-mm`` (also where it is not used), and every reading flag given
    where no load-unload file is read (``applies`` False; ``needs`` says what would read one).

    Raises
    ------
    InvalidParameterError
        Naming the flag.
    """
    if args.noise_mm is not None and not (math.isfinite(args.noise_mm) and args.noise_mm > 0.0):
        raise InvalidParameterError("--noise-mm", args.noise_mm, "a finite tolerance > 0 mm")
    if applies:
        return
    for flag, dest in CYCLE_READING_FLAGS:
        if getattr(args, dest) not in (None, False):
            raise InvalidParameterError(flag, getattr(args, dest), f"only with {needs} (it reads no file here)")


def analyse_from_args(path: Path, args: argparse.Namespace) -> CycleAnalysis:
    """The analysis of the file ``path`` with the reading flags."""
    return analyse_cycle_file(path, flip_sign=args.flip_sign, sign=args.sign or "auto", preload=args.preload or "tare",
                              noise_tolerance=None if args.noise_mm is None else args.noise_mm * MM,
                              reading=reading_options(args))
