"""``tmpjump all``: the main job: build the FMUs, validate them, print the headline results."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("all", help="the main job: paper report, FMU build and validation, headline results",
                       description="Write the paper-reproduction report, build every FMU, validate them, "
                                   "and print the headline results.")
    p.add_argument("--out", type=Path, default=Path("reports"), help="report directory (default reports/)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from ..report import headline, write_paper_report

    report = write_paper_report(args.out / "paper")
    print(headline())
    print(f"\npaper-reproduction report: {report}")
    return 0
