"""``tmpjump sweep``: parametric studies on the batch engine (one parameter, a grid, or random designs)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any, Sequence

from tmpjump.simulation.batch import METRIC_KEYS
from tmpjump.errors import InvalidParameterError
from tmpjump.file_io import csv_text, json_text, write_text_atomic
from tmpjump.studies.checkpoint import Checkpoint
from tmpjump.studies.distributed import RunReport
from tmpjump.studies.sweep import (PARAMETERS, PointResult, StudyBase, check_grid_size, grid, parameter, parse_bounds, parse_values,
                     random_points, run_study, study_bounds)
from tmpjump.commands.design_args import add_design_arguments, jumper_from_args
from tmpjump.commands.output import format_table
from tmpjump.commands.output_files import check_output_file, check_output_folder
from tmpjump.commands.study_args import (MAX_SEED, add_batch_arguments, add_execution_arguments, batch_options,
                                         check_seed, execution, progress_bar, release_from_args)

EXAMPLES = """\
examples:
  tmpjump sweep --param alpha --values 30:70:5
  tmpjump sweep --param N --values 6:10:1 --param d --values 20,30,40 --csv grid.csv
  tmpjump sweep --samples 2000 --seed 1 --csv random.csv          (inside the study's bounds)
  tmpjump sweep --samples 500 --param alpha --values 30:70 --param d --values 20:40 --json
  tmpjump sweep --param alpha --values 30:70:10 --compression-mm 110 --plot-dir figs/

parameters (user units): """ + ", ".join(
    f"{p.name}" + (f" [{p.unit}]" if p.unit else "") for p in PARAMETERS.values()) + """
(compression is the release compression u_max in mm; folding_ratio the release R_F)
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep", help="parametric study: F_max, energy, R_n, airtime, clearance and ratios to the linear spring",
        description="Vary design parameters one at a time, on a grid, or at random inside bounds, and "
                    "jump every design and its equivalent linear spring on the batch engine. A design "
                    "that fails is a row with its reason. Results in SI units.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_design_arguments(p)
    p.set_defaults(preset="parametric-base")
    for action in p._actions:  # the shared flag's help names the other commands' default
        if action.dest == "preset":
            action.help = ("start from a preset of the paper (default for sweeps: parametric-base, the "
                           "Section 4 base design at R_F = 0.75); other flags override it")
    study = p.add_argument_group("study")
    study.add_argument("--param", action="append", default=[], metavar="NAME",
                       help="a parameter to vary (repeat for a grid); pairs with the next --values")
    study.add_argument("--values", action="append", default=[], metavar="SPEC",
                       help="START:STOP:STEP or V1,V2,... (user units); with --samples, LO:HI bounds")
    study.add_argument("--samples", type=int, default=None, metavar="K",
                       help="K random designs inside the bounds (--values LO:HI, default the study's bounds)")
    study.add_argument("--seed", type=int, default=None, help="random seed of --samples, 0 to 2^32 - 1 (default 0)")
    out = p.add_argument_group("output")
    out.add_argument("--csv", metavar="FILE", type=Path, default=None, help="write every row to a CSV file")
    out.add_argument("--json", action="store_true", help="print the study as one JSON object")
    out.add_argument("--plot-dir", metavar="DIR", type=Path, default=None,
                     help="write figures (force curves, jump trends or scatter plots) into DIR")
    add_batch_arguments(p)
    add_execution_arguments(p)
    resume = p.add_argument_group("checkpoint (long sweeps)")
    resume.add_argument("--checkpoint", type=Path, default=None, metavar="FILE",
                        help="keep every finished chunk in FILE as it lands (removed when the sweep completes)")
    resume.add_argument("--resume", action="store_true",
                        help="continue the sweep recorded in --checkpoint FILE: only its missing chunks are computed")
    p.set_defaults(handler=run)


# -- the points -------------------------------------------------------------------------------------
def _axes(args: argparse.Namespace) -> list[tuple[str, str]]:
    if len(args.param) != len(args.values):
        raise InvalidParameterError("--param/--values", f"{len(args.param)} --param and {len(args.values)} --values",
                                    "one --values after each --param")
    return [(parameter(n).name, spec) for n, spec in zip(args.param, args.values)]


def _check_fixed_flags(args: argparse.Namespace, names: Sequence[str]) -> None:
    """A swept parameter must not also be fixed by its flag."""
    release_flag = args.compression_mm is not None or args.folding_ratio is not None
    for name in names:
        p = PARAMETERS[name]
        if p.kind == "release" and release_flag:
            raise InvalidParameterError("--param", name, "a parameter not also fixed by --folding-ratio or "
                                        "--compression-mm")
        if p.kind != "release" and getattr(args, p.column, None) is not None:
            raise InvalidParameterError("--param", name, f"a parameter not also fixed by its own flag "
                                        f"(--{p.column.replace('_', '-')})")


def study_points(args: argparse.Namespace, base: StudyBase) -> tuple[str, list[str], list[dict[str, float]]]:
    """The kind of study ('grid' or 'samples'), its parameter names and its points (validated)."""
    axes = _axes(args)
    names = [n for n, _ in axes]
    if len(set(names)) != len(names):
        raise InvalidParameterError("--param", ", ".join(names), "each parameter at most once")
    _check_fixed_flags(args, names)
    if args.seed is not None:
        check_seed("--seed", args.seed, high=MAX_SEED)
        if args.samples is None:
            raise InvalidParameterError("--seed", args.seed, "only with --samples K (a grid is not random)")
    if args.samples is not None:
        if args.samples < 1:
            raise InvalidParameterError("--samples", args.samples, "an integer >= 1")
        bounds = {n: parse_bounds(n, spec) for n, spec in axes} if axes else study_bounds()
        if not axes:
            _check_fixed_flags(args, list(bounds))
        for n, (lo, hi) in bounds.items():
            base.check_values(n, [lo, hi])
        return "samples", list(bounds), random_points(bounds, args.samples, args.seed or 0)
    if not axes:
        raise InvalidParameterError("--param", "none", "at least one --param NAME --values SPEC, or --samples K")
    value_axes = [(n, parse_values(n, spec)) for n, spec in axes]
    check_grid_size(value_axes)  # before the values are checked (a design each)
    for n, values in value_axes:
        # Each parameter's own limits are an interval: its smallest and largest value decide.
        base.check_values(n, [min(values), max(values)])
    return "grid", names, grid(value_axes)


# -- outputs ----------------------------------------------------------------------------------------
def _flat_row(row: PointResult, names: Sequence[str]) -> dict[str, Any]:
    out: dict[str, Any] = {"index": row.index}
    out.update({PARAMETERS[n].column: row.point[n] for n in names})
    out["folding_ratio_release"] = row.jumper.folding_ratio if row.jumper is not None else math.nan
    out.update({k: row.metrics.get(k, math.nan) for k in METRIC_KEYS})
    out["status"] = "ok" if row.ok else "failed"
    out["error"] = row.error
    return out


def csv_columns(names: Sequence[str]) -> list[str]:
    """Columns of the sweep CSV."""
    return ["index", *(PARAMETERS[n].column for n in names), "folding_ratio_release", *METRIC_KEYS,
            "status", "error"]


def run(args: argparse.Namespace) -> int:
    if args.csv is not None:
        check_output_file(args.csv, "--csv")
    if args.plot_dir is not None:
        check_output_folder(args.plot_dir, "--plot-dir")
    if args.checkpoint is not None:
        check_output_file(args.checkpoint, "--checkpoint")
    base_jumper = jumper_from_args(args)
    base = StudyBase.from_jumper(base_jumper, release_from_args(args))
    kind, names, points = study_points(args, base)
    options = batch_options(args)
    run_kw = execution(args)
    if args.resume and args.checkpoint is None:
        raise InvalidParameterError("--resume", "without --checkpoint", "--resume together with --checkpoint FILE")
    checkpoint = Checkpoint(args.checkpoint, resume=args.resume) if args.checkpoint is not None else None
    report = RunReport()
    with progress_bar(len(points), not args.no_progress) as update:
        rows = run_study(base, points, options, progress=update, checkpoint=checkpoint, report=report,
                         notice=update.notice, **run_kw)
    flat = [_flat_row(r, names) for r in rows]
    # Outputs only once everything is computed: nothing is half-written.
    if args.csv is not None:
        write_text_atomic(args.csv, csv_text(csv_columns(names), flat))
    figures = []
    if args.plot_dir is not None:
        from tmpjump.studies.study_plots import sweep_figures  # matplotlib only when figures are asked for

        figures = sweep_figures(args.plot_dir, kind, names, rows)
    if checkpoint is not None:
        checkpoint.remove()  # every output is written: nothing left to resume
    failed = sum(not r.ok for r in rows)
    if args.json:
        print(json_text({
            "study": {"kind": kind, "parameters": names,
                      "units": {PARAMETERS[n].column: PARAMETERS[n].unit for n in names},
                      "release": dict([release_from_args(args)]), "base": base_jumper.to_dict(),
                      "preset": args.preset, "designs": len(rows), "failed": failed,
                      "batch": {"rtol": options.rtol, "atol": options.atol, "engine": options.engine},
                      "execution": report.to_dict()},
            "rows": [r.as_dict() for r in rows],
            "files": {"csv": str(args.csv) if args.csv else None, "figures": [str(f) for f in figures]},
        }), end="")
        return 0
    shown = flat[:40]
    headers = ["#", *(PARAMETERS[n].column for n in names), "airtime [s]", "clearance [mm]", "airtime ratio",
               "clearance ratio", "R_n", "F_max [N]", "error"]
    table = [(r["index"], *(r[PARAMETERS[n].column] for n in names), r["airtime_s"], r["clearance_m"] * 1e3,
              r["airtime_ratio"], r["clearance_ratio"], r["R_n"], r["F_max_N"], r["error"]) for r in shown]
    print(format_table(headers, table))
    if len(flat) > len(shown):
        print(f"... {len(flat) - len(shown)} more rows" + (f" in {args.csv}" if args.csv else " (use --csv FILE)"))
    print(f"\n{len(rows)} designs, {failed} failed; release: "
          + ("R_F = %g" % base.release[1] if base.release[0] == "folding_ratio" else "u_max = %g mm" % base.release[1]))
    print(f"ran as {report.summary()}")
    for path in ([args.csv] if args.csv else []) + figures:
        print(f"wrote {path}")
    return 0
