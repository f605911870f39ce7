"""Flags of the commands that read a measured load-unload file (cycle, jump --eta-from, calibrate --csv)."""

from __future__ import annotations

import argparse
from pathlib import Path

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
    group.add_argument("--sign", choices=SIGN_MODES, default="auto",
                       help="sign convention: auto (default: compression is where |F| grows, flipped with a "
                            "note), as-is, flip (compression written as negative u and F), flip-u, flip-F")
    group.add_argument("--flip-sign", action="store_true",
                       help="the tester writes compression as negative displacement and force (= --sign flip)")
    group.add_argument("--preload", choices=PRELOAD_MODES, default="tare",
                       help="tare (default): the force at the start of loading is a load-cell offset, subtracted; "
                            "keep: forces as measured")
    group.add_argument("--noise-mm", type=float, default=None, metavar="MM",
                       help="displacement reversals smaller than this are noise, mm (default 2%% of the range)")


def reading_options(args: argparse.Namespace) -> ReadingOptions:
    """The reader's options from the flags."""
    return ReadingOptions(u_unit=args.u_unit, F_unit=args.F_unit, u_column=args.u_column, F_column=args.F_column,
                          decimal=args.decimal)


def analyse_from_args(path: Path, args: argparse.Namespace) -> CycleAnalysis:
    """The analysis of the file ``path`` with the reading flags."""
    return analyse_cycle_file(path, flip_sign=args.flip_sign, sign=args.sign, preload=args.preload,
                              noise_tolerance=None if args.noise_mm is None else args.noise_mm * MM,
                              reading=reading_options(args))
