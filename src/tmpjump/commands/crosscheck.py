"""The ``tmpjump crosscheck`` command: our FMUs as FMI cross-check test cases (export, run, verify)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from tmpjump.input_files import checked_input_file

EXAMPLES = """\
examples:
  tmpjump crosscheck export --out xc                      (the fmus/ tree from build/fmus/)
  tmpjump crosscheck run --tree xc --out xc               (fmpy ME + CS, libcosim CS: the results/ tree)
  tmpjump crosscheck verify out.csv --case TMPJumper --plot band.png
  tmpjump crosscheck verify --dir xc/results              (every result folder; exit status = failures)
"""


DESCRIPTION = "Our FMUs as FMI cross-check test cases: export them, run them in fmpy and libcosim, verify a result."
"""The command's --help text (plain text: argparse shows it as written)."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("crosscheck", help="the FMI cross-check kit: export our FMUs as test cases, run, verify",
                       description=DESCRIPTION, epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    actions = p.add_subparsers(dest="action", required=True, metavar="{export,run,verify}")
    ex = actions.add_parser("export", help="write fmus/<fmi>/<me|cs>/<platform>/tmpjump/<version>/<Case>/",
                            description="Write the cases (FMU, reference, inputs, options, ReadMe) in the FMI "
                                        "cross-check layout: fmus/<fmi>/<me|cs>/<platform>/tmpjump/<version>/<Case>/.")
    ex.add_argument("--out", type=Path, required=True, help="root of the tree (fmus/ is written below it)")
    ex.add_argument("--fmu-dir", type=Path, default=None, help="the built FMUs (default build/fmus/)")
    ex.add_argument("--platforms", default=None,
                    help="platforms of the variant FMUs (default: those the built FMUs carry)")
    ex.set_defaults(handler=run_export)
    rn = actions.add_parser("run", help="run the exported cases in fmpy (ME, CS) and libcosim (CS)",
                            description="Run every exported case in fmpy (Model Exchange and Co-Simulation) and "
                                        "libcosim (Co-Simulation) and write results/ with passed or failed.")
    rn.add_argument("--tree", type=Path, required=True, help="an exported tree (holding fmus/)")
    rn.add_argument("--out", type=Path, required=True, help="root of the results (results/ is written below it)")
    rn.set_defaults(handler=run_importers)
    vf = actions.add_parser("verify", help="compare an importer's result with a case's reference",
                            description="Judge an importer's <Case>_out.csv against the case's reference: every "
                                        "sample inside the band (3 output samples wide, 2e-3 of the range high). "
                                        "Exit status: the number of failed results; 2 for a file that cannot be read.")
    vf.add_argument("result", nargs="?", type=Path, help="a <Case>_out.csv (time first)")
    vf.add_argument("--case", help="the case of RESULT (default: the name of its folder)")
    vf.add_argument("--dir", type=Path, help="verify every <Case>_out.csv below this folder instead")
    vf.add_argument("--plot", type=Path, help="a PNG of reference, band and result (with RESULT)")
    vf.add_argument("--cross-check-band", action="store_true",
                    help="the FMI cross-check's own band (21 samples, 0.1 of the range) instead of ours")
    vf.set_defaults(handler=run_verify)


def _progress(message: str) -> None:
    print(f"  {message}", file=sys.stderr, flush=True)


def run_export(args: argparse.Namespace) -> int:
    from tmpjump.harness import crosscheck as xc
    from tmpjump.paths import default_fmu_dir

    fmu_dir = args.fmu_dir if args.fmu_dir is not None else default_fmu_dir()
    folders = xc.export(args.out, fmu_dir, args.platforms, progress=_progress)
    problems = xc.validate_tree(args.out)
    print(f"wrote {len(folders)} case folders under {args.out / 'fmus'}; fmpy's cross-check validation: "
          f"{len(problems)} problems")
    for p in problems:
        print(f"  {p}")
    return min(len(problems), 255)


def run_importers(args: argparse.Namespace) -> int:
    from tmpjump.harness import crosscheck as xc

    if not (args.tree / "fmus").is_dir():
        raise xc.CrossCheckError(f"{args.tree} holds no fmus/ tree: run 'tmpjump crosscheck export' first")
    folders = xc.run_importers(args.tree, args.out, progress=_progress)
    failed = [f for f in folders if (f / "failed").exists()]
    print(f"{len(folders)} results under {args.out / 'results'}: {len(folders) - len(failed)} passed, "
          f"{len(failed)} failed")
    for f in failed:
        print(f"  failed: {f}")
    return min(len(failed), 255)


def run_verify(args: argparse.Namespace) -> int:
    from tmpjump.harness import crosscheck as xc

    if (args.result is None) == (args.dir is None):
        raise xc.CrossCheckError("give one RESULT file or --dir FOLDER")
    band: dict[str, Any] = dict(dx=xc.CROSS_CHECK_DX, dy=xc.CROSS_CHECK_DY, num=1000) if args.cross_check_band else {}
    if args.dir is not None:
        folders = xc.result_folders(args.dir)
        if not folders:
            raise xc.CrossCheckError(f"no <Case>_out.csv below {args.dir}")
        files = [(f / f"{f.name}_out.csv", xc.case_of_folder(f)) for f in folders]
    else:
        if args.case:
            case = xc.check_case_name(args.case)
        elif args.result.parent.name in xc.CASES:
            case = xc.CASES[args.result.parent.name]
        else:
            raise xc.CrossCheckError(f"cannot tell the case of {args.result} from its folder's name "
                                     f"{args.result.parent.name!r}: pass --case NAME (one of {', '.join(xc.CASES)})")
        files = [(args.result, case)]
    for path, _ in files:  # every file before the first verdict: a FIFO or /dev/zero is never read
        checked_input_file(path, "the result file")
    failures = 0
    references: dict[str, np.ndarray] = {}
    for path, case in files:
        result = xc.read_csv(path)  # an unreadable result is refused before the reference is computed
        if case.name not in references:
            references[case.name] = xc.reference_table(case)
        ref = references[case.name]
        verdict = xc.verify_result(result, ref, case, **band)
        failures += not verdict.passed
        print(f"{'passed' if verdict.passed else 'FAILED'}  {path}")
        for s in verdict.signals:
            print(f"    {s.name:10s} {'ok  ' if s.passed else 'FAIL'} {s.detail}")
        for p in verdict.problems:
            print(f"    problem: {p}")
        if args.plot is not None and args.result is not None:
            print(f"wrote {xc.band_figure(result, ref, verdict, args.plot)}")
    return min(failures, 255)
