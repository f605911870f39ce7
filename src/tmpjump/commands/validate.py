"""``tmpjump validate``: run the validation harness on FMUs (exit status = number of failed checks)."""

from __future__ import annotations

import argparse
from pathlib import Path

from tmpjump.errors import TMPJumpError
from tmpjump.fmi.archive_safety import check_fmu_archive
from tmpjump.fmi.archive_safety import MAX_ARCHIVE_BYTES
from tmpjump.input_files import checked_input_file
from tmpjump.paths import default_fmu_dir
from tmpjump.commands.output import print_json
from tmpjump.commands.output_files import check_output_folder

MAX_EXIT_STATUS = 255


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("validate", help="validate FMUs against the reference solver and linear models",
                       description="Run every applicable check of the harness (static checks, release "
                                   "jumps against the reference solver, linearised transfer functions, "
                                   "co-simulation) on each FMU and write a Markdown report with figures. "
                                   "The exit status is the number of failed checks (0: all pass; "
                                   "255 for 255 or more).")
    p.add_argument("--fmu", type=Path, action="append", default=None, metavar="PATH",
                   help="an FMU to validate (repeatable; default every FMU under build/fmus/)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="report directory (default build/validation/)")
    p.add_argument("--json", action="store_true", help="print the JSON summary on stdout")
    p.add_argument("--quick", action="store_true",
                   help="fewer sine frequencies and co-simulation step sizes (the test suite's set)")
    p.add_argument("--no-cosim", dest="cosim", action="store_false",
                   help="skip the system-level co-simulation (libcosimpy and fmpy)")
    p.set_defaults(handler=run)


def _fmus(args: argparse.Namespace) -> list[Path]:
    if args.fmu:
        found = [checked_input_file(p, "the FMU", MAX_ARCHIVE_BYTES).resolve() for p in args.fmu]
    else:
        root = default_fmu_dir()
        found = sorted(root.glob("*/*.fmu")) if root.is_dir() else []
        if not found:
            raise TMPJumpError(f"no FMUs under {root}: run 'tmpjump build' first, or pass --fmu PATH")
    from tmpjump.harness.fmus import check_model_description_root

    for path in found:  # a zip-slip archive, or one that is not an FMU, is refused before any importer opens it
        check_fmu_archive(path)
        check_model_description_root(path)
    return found


def run(args: argparse.Namespace) -> int:
    from tmpjump.harness.report import default_report_dir, run_validation

    out_dir = check_output_folder(args.out or default_report_dir(), "--out")
    summary = run_validation(_fmus(args), out_dir, quick=args.quick, cosim=args.cosim)
    if args.json:
        print_json(summary.to_dict())
    else:
        print(summary.text())
    # A process exit status is 8 bits: more than 255 failures must not wrap around to "passed".
    return min(summary.failed, MAX_EXIT_STATUS)
