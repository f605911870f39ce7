"""``tmpjump jump``: one release jump, and the same for the equivalent linear spring."""

from __future__ import annotations

import argparse

from tmpjump.simulation.solver import SolverOptions, release_jump
from tmpjump.commands.design_args import add_design_arguments, jumper_from_args
from tmpjump.commands.output import print_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("jump", help="simulate the release jump (airtime, clearance)",
                       description="Release from rest at u = u_max with F_ext = 0; integrate until the "
                                   "lower mass lands. Times in s, heights in m, forces in N.")
    add_design_arguments(p)
    p.add_argument("--rtol", type=float, default=1e-10, help="relative tolerance (default 1e-10)")
    p.add_argument("--atol", type=float, default=1e-12, help="absolute tolerance, m and m/s (default 1e-12)")
    p.add_argument("--json", action="store_true", help="print one JSON object of the metrics")
    p.add_argument("--plot", metavar="FILE.png", default=None, help="write the time response as a PNG figure")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    jumper = jumper_from_args(args)
    options = SolverOptions(rtol=args.rtol, atol=args.atol)
    result = release_jump(jumper, options=options)
    linear = release_jump(jumper, linear=True, options=options)
    if args.plot:
        from tmpjump.report.plotting import jump_figure

        jump_figure(result, args.plot, linear=linear, title=f"Release jump, preset {args.preset}")
    out = result.metrics()
    out["linear_equivalent"] = {"airtime_s": linear.airtime, "clearance_m": linear.clearance}
    if args.json:
        print_json(out)
        return 0
    print(f"airtime    {result.airtime:.6f} s   (equivalent linear spring {linear.airtime:.6f} s, "
          f"ratio {result.airtime / linear.airtime:.4f})")
    print(f"clearance  {result.clearance * 1e3:.3f} mm (equivalent linear spring {linear.clearance * 1e3:.3f} mm, "
          f"ratio {result.clearance / linear.clearance:.4f})")
    print(f"lift-off at {result.t_liftoff:.6f} s, landing at {result.t_landing:.6f} s")
    print(f"F_max {result.F_max:.6g} N, U {result.stored_energy:.6g} J, R_n {result.R_n:.6g}, "
          f"k_eq {result.k_eq:.6g} N/m, C {result.C:.6g} N s/m, H0 {result.H0 * 1e3:.6g} mm")
    return 0
