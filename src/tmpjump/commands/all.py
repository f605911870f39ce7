"""``tmpjump all``: the main job: build the FMUs, validate them, write the paper report, print the headlines."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from tmpjump.commands.output import progress_printer
from tmpjump.commands.output_files import check_output_folder
from tmpjump.commands.validate import MAX_EXIT_STATUS
from tmpjump.commands.report import default_paper_report_dir
from tmpjump.paths import default_fmu_dir


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("all", help="the main job: build + validate the FMUs, paper report, headline results",
                       description="Build every FMU into build/fmus/, validate them (the harness's quick set; "
                                   "--full for all of it) into build/validation/, write the paper-reproduction "
                                   "report into reports/paper/ (all three in the clone tmpjump runs from; "
                                   "installed from a wheel, in the current folder), and print the headline "
                                   "results. The exit status is the number of failed validation checks "
                                   "(0: all pass).")
    p.add_argument("--full", action="store_true",
                   help="the full validation (all sines and co-simulation steps, ~6.5 min) instead of the quick set")
    p.add_argument("--reports", type=Path, default=None, metavar="DIR",
                   help="write the paper report into DIR, as 'tmpjump report paper --out DIR' does (created if "
                        "missing, inside a folder that exists; default reports/paper/)")
    p.set_defaults(handler=run)


def fmu_headline(checks: list) -> str:
    """Worst airtime and clearance errors of each FMU against the reference solver (both presets,
    every interface and step the harness ran)."""
    lines = ["release jump against the reference solver (worst over presets, ME and CS 1/10/50 ms):"]
    subjects = sorted({c.subject for c in checks if c.name.endswith("airtime rel. error")})
    for subject in subjects:
        worst = {q: max((c.measured for c in checks if c.subject == subject and c.name.endswith(f"{q} rel. error")),
                        default=float("nan")) for q in ("airtime", "clearance")}
        lines.append(f"  {subject:18s} airtime {worst['airtime']:.1e}, clearance {worst['clearance']:.1e} relative")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from tmpjump.harness.report import default_report_dir, run_validation

    from tmpjump.report.paper_report import headline, write_paper_report
    from tmpjump.commands.build import build_fmus

    # every place this command writes, before minutes of work
    paper_dir = check_output_folder(args.reports or default_paper_report_dir(), "--reports")
    check_output_folder(default_fmu_dir(), "FMU folder")
    check_output_folder(default_report_dir(), "validation report folder")
    start = time.time()  # one clock for every stage's progress lines
    stage = progress_printer("tmpjump all", start)
    stage("building the FMUs (pythonfmu FMI 2 CS; native FMI 2 and FMI 3, ME + CS)")
    fmus = build_fmus("all", progress=stage)
    stage(f"validating {len(fmus)} FMUs ({'full' if args.full else 'quick'} set)")
    summary = run_validation(fmus, default_report_dir(), quick=not args.full, cosim=True, clock_origin=start)
    stage("writing the paper-reproduction report")
    report = write_paper_report(paper_dir)

    print(headline())
    print()
    print("FMUs:")
    for path in fmus:
        print(f"  {path}")
    print()
    print(fmu_headline(summary.checks))
    print(summary.text())
    print(f"paper-reproduction report: {report}")
    print(f"({time.time() - start:.0f} s in all)")
    return min(summary.failed, MAX_EXIT_STATUS)
