"""``tmpjump report paper``: the paper-reproduction report (Markdown and figures)."""

from __future__ import annotations

import argparse
from pathlib import Path

from tmpjump.commands.output_files import check_output_folder


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="write a report (paper: every reproducible number of the paper)",
                       description="Write the paper-reproduction report: the model against every number "
                                   "of the paper it can compute, for the printed model and the named "
                                   "alternative readings, as Markdown with figures.")
    p.add_argument("which", choices=("paper",), help="which report")
    p.add_argument("--out", type=Path, default=Path("reports/paper"), help="output directory (default reports/paper)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    check_output_folder(args.out, "--out")
    from tmpjump.report.paper_report import write_paper_report

    path = write_paper_report(args.out)
    print(path)
    return 0
