"""``tmpjump report paper``: the paper-reproduction report (Markdown and figures)."""

from __future__ import annotations

import argparse
from pathlib import Path

from tmpjump.commands.output_files import check_output_folder
from tmpjump.paths import output_root


def default_paper_report_dir() -> Path:
    """``reports/paper/`` of the output root: where the paper report goes by default."""
    return output_root() / "reports" / "paper"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="write a report (paper: every reproducible number of the paper)",
                       description="Write the paper-reproduction report: the model against every number "
                                   "of the paper it can compute, for the printed model and the named "
                                   "alternative readings, as Markdown with figures.")
    p.add_argument("which", choices=("paper",), help="which report")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="write the report into DIR (created if missing, inside a folder that exists; default "
                        "reports/paper/ of the clone, or of the current folder when installed from a wheel)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    out = check_output_folder(args.out or default_paper_report_dir(), "--out")
    from tmpjump.report.paper_report import write_paper_report

    path = write_paper_report(out)
    print(path)
    return 0
