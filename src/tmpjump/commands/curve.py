"""``tmpjump curve``: the force-displacement curve from 0 to u_max."""

from __future__ import annotations

import argparse

import numpy as np

from tmpjump.errors import InvalidParameterError
from tmpjump.model.bellow_force import force, nonlinearity_ratio, stored_energy
from tmpjump.commands.design_args import add_design_arguments, compression_from_args, design_from_args
from tmpjump.commands.finite_results import require_finite
from tmpjump.commands.output import format_table, print_json
from tmpjump.commands.output_files import check_figure_file


MAX_CURVE_POINTS = 1_000_000
"""Largest --points (8 MB per array; a figure or table of more says nothing more)."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("curve", help="force-displacement curve F(u) and stored energy U(u)",
                       description="Force F (N, positive pushing the ends apart) and stored energy U (J) "
                                   "at K compressions u (m) from 0 to u_max.")
    add_design_arguments(p, experiment=False, release=True)  # masses, eta, g: not in F(u)
    p.add_argument("--points", type=int, default=201, help="number of compressions K (default 201)")
    p.add_argument("--json", action="store_true", help="print one JSON object (u_m, F_N, energy_J, ...)")
    p.add_argument("--plot", metavar="FILE.png", default=None,
                   help="write the curve as a figure (.png, .pdf, .svg, ...: the name's extension)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if args.plot:
        check_figure_file(args.plot, "--plot")
    if not 2 <= args.points <= MAX_CURVE_POINTS:
        raise InvalidParameterError("--points", args.points, f"2 to {MAX_CURVE_POINTS:,} points")
    design = design_from_args(args)
    u_max = compression_from_args(args, design)
    if not u_max > 0.0:  # R_n compares energies at u_max: a curve needs a compression range
        raise InvalidParameterError("compression", f"{u_max * 1e3:.6g} mm", "a release compression u_max > 0")
    u = np.linspace(0.0, u_max, args.points)
    F = force(design, u)
    U = stored_energy(design, u)
    summary = {"F_max_N": float(F[-1]), "R_n": nonlinearity_ratio(design, u_max), "u_max_m": u_max}
    require_finite("the force curve", {"F [N]": F, "U [J]": U, "R_n": summary["R_n"]},
                   where=lambda _name, i: f"at u = {u[i] * 1e3:.6g} mm")
    if args.plot:
        from tmpjump.report.plotting import force_curve_figure

        force_curve_figure([(args.preset, u, F)], args.plot, title=f"TMP force, preset {args.preset}")
    if args.json:
        print_json({"u_m": u, "F_N": F, "energy_J": U, **summary})
        return 0
    step = max(1, (args.points - 1) // 10)
    rows = [(float(u[i] * 1e3), float(F[i]), float(U[i])) for i in range(0, args.points, step)]
    print(format_table(["u [mm]", "F [N]", "U [J]"], rows))
    print(f"\nF_max = {summary['F_max_N']:.6g} N at u_max = {u_max * 1e3:.6g} mm, R_n = {summary['R_n']:.6g}")
    if args.plot:
        print(f"wrote {args.plot}")
    return 0
