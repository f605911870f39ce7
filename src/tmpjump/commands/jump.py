"""``tmpjump jump``: one release jump, and the same for the equivalent linear spring."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from tmpjump.commands.cycle_args import add_cycle_reading_arguments, analyse_from_args
from tmpjump.commands.design_args import add_design_arguments, jumper_from_args
from tmpjump.commands.finite_results import require_finite
from tmpjump.commands.output import print_json
from tmpjump.commands.output_files import check_figure_file
from tmpjump.errors import InvalidParameterError
from tmpjump.simulation.solver import SolverOptions, release_jump


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("jump", help="simulate the release jump (airtime, clearance)",
                       description="Release from rest at u = u_max with F_ext = 0; integrate until the "
                                   "lower mass lands. Times in s, heights in m, forces in N.")
    add_design_arguments(p)
    p.add_argument("--rtol", type=float, default=1e-10, help="relative tolerance (default 1e-10)")
    p.add_argument("--atol", type=float, default=1e-12, help="absolute tolerance, m and m/s (default 1e-12)")
    p.add_argument("--json", action="store_true", help="print one JSON object of the metrics")
    p.add_argument("--plot", metavar="FILE.png", default=None,
                   help="write the time response as a figure (.png, .pdf, .svg, ...: the name's extension)")
    p.add_argument("--eta-from", type=Path, default=None, metavar="FILE",
                   help="take eta from a measured load-unload file (the mean over its cycles; see tmpjump cycle)")
    add_cycle_reading_arguments(p)
    p.set_defaults(handler=run)


def _eta_from(args: argparse.Namespace) -> dict | None:
    """Set ``args.eta`` from ``--eta-from FILE``; what was measured, for the report."""
    if args.eta_from is None:
        return None
    if args.eta is not None:
        raise InvalidParameterError("--eta", args.eta, "either --eta or --eta-from FILE, not both")
    analysis = analyse_from_args(args.eta_from, args)
    s = analysis.summary()
    args.eta = min(analysis.eta, 1.0)  # an elastic specimen's noise may give 1 + a hair; the model needs <= 1
    return {"file": str(args.eta_from), "cycles": len(analysis.cycles), "eta": analysis.eta,
            "eta_sd": s["eta"]["sd"], "u_max_m": analysis.u_max, "R_n_release": s["R_n_release"]["mean"],
            "R_n_compress": s["R_n_compress"]["mean"], "notes": list(analysis.notes)}


def run(args: argparse.Namespace) -> int:
    if args.plot:
        check_figure_file(args.plot, "--plot")
    measured = _eta_from(args)
    jumper = jumper_from_args(args)
    options = SolverOptions(rtol=args.rtol, atol=args.atol)
    result = release_jump(jumper, options=options)
    linear = release_jump(jumper, linear=True, options=options)
    if args.plot:
        from tmpjump.report.plotting import jump_figure

        jump_figure(result, args.plot, linear=linear, title=f"Release jump, preset {args.preset}")
    out: dict[str, Any] = dict(result.metrics())
    out["linear_equivalent"] = {"airtime_s": linear.airtime, "clearance_m": linear.clearance}
    require_finite("the release jump", out)
    if measured is not None:
        out["eta_from"] = measured
    if args.json:
        print_json(out)
        return 0
    if measured is not None:
        print(f"eta        {jumper.eta:.4f} (sd {measured['eta_sd']:.2g} over {measured['cycles']} cycles) from "
              f"{measured['file']}, measured to u_max = {measured['u_max_m'] * 1e3:.4g} mm; this jump releases "
              f"from {jumper.u_max * 1e3:.4g} mm")
        for note in measured["notes"]:
            print(f"note ({measured['file']}): {note}")
    print(f"airtime    {result.airtime:.6f} s   (equivalent linear spring {linear.airtime:.6f} s, "
          f"ratio {result.airtime / linear.airtime:.4f})")
    print(f"clearance  {result.clearance * 1e3:.3f} mm (equivalent linear spring {linear.clearance * 1e3:.3f} mm, "
          f"ratio {result.clearance / linear.clearance:.4f})")
    print(f"lift-off at {result.t_liftoff:.6f} s, landing at {result.t_landing:.6f} s")
    print(f"F_max {result.F_max:.6g} N, U {result.stored_energy:.6g} J, R_n {result.R_n:.6g}, "
          f"k_eq {result.k_eq:.6g} N/m, C {result.C:.6g} N s/m, H0 {result.H0 * 1e3:.6g} mm")
    if args.plot:
        print(f"wrote {args.plot}")
    return 0
