"""``tmpjump build``: build the FMUs into ``--out`` (default :func:`tmpjump.paths.default_fmu_dir`)."""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path
from typing import Callable

from tmpjump.commands.output import progress_printer
from tmpjump.commands.output_files import check_output_folder
from tmpjump.errors import TMPJumpError
from tmpjump.fmi import TARGETS
from tmpjump.native.platforms import select as select_platforms
from tmpjump.paths import default_fmu_dir


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("build", help="build the FMUs (pythonfmu FMI 2 CS; native FMI 2/3 ME+CS)",
                       description="Write OUT/python/*.fmu, OUT/fmi2/*.fmu and OUT/fmi3/*.fmu. Re-running "
                                   "rebuilds them in place. Needs zig (pip install 'tmpjump[build]').")
    p.add_argument("--target", choices=("all", *TARGETS), default="all", help="which FMUs (default all)")
    p.add_argument("--out", type=Path, default=None, help="output directory (default build/fmus of the clone when run from one, "
                                                       "else build/fmus of the current folder)")
    p.add_argument("--platforms", default="all", metavar="all|host|LIST",
                   help="platforms of the native FMUs' binaries: all (default), host (this machine only), "
                        "or a comma-separated list of x86_64-linux, aarch64-linux, x86_64-windows, "
                        "x86_64-darwin, aarch64-darwin (FMI 2 FMUs get win64/linux64/darwin64 of those)")
    p.set_defaults(handler=run)


def build_fmus(target: str = "all", out_dir: Path | None = None, platforms: str = "all",
               progress: Callable[[str], None] | None = None) -> list[Path]:
    """Build the FMUs of ``target`` ('all' or a key of TARGETS); returns the written paths.

    ``platforms`` selects the binaries of the native FMUs ('all', 'host' or a comma-separated list,
    see :func:`tmpjump.native.platforms.select`); the pythonfmu FMUs carry their own. ``progress``
    gets one line per compiled binary and written FMU.
    """
    out_dir = out_dir or default_fmu_dir()
    names = list(TARGETS) if target == "all" else [target]
    if "native" in names:
        select_platforms(platforms)  # an unknown platform is an error before anything is built
    written: list[Path] = []
    for name in names:
        try:
            module = importlib.import_module(TARGETS[name])
        except ModuleNotFoundError as exc:
            if exc.name == TARGETS[name]:
                raise TMPJumpError(f"build target '{name}' is not implemented in this checkout") from exc
            raise TMPJumpError(f"build target '{name}' needs the Python package '{exc.name}', "
                               "which is not installed (pip install -e .)") from exc
        written += (module.build(out_dir, platforms, progress=progress) if name == "native"
                    else module.build(out_dir, progress=progress))
    return written


def run(args: argparse.Namespace) -> int:
    check_output_folder(args.out or default_fmu_dir(), "--out")
    for path in build_fmus(args.target, args.out, args.platforms, progress=progress_printer("build")):
        print(path)
    return 0
