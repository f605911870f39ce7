"""``tmpjump cycle``: eta, R_n, F_max and u_max from a measured load-unload test (the paper's Fig. 2b)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from tmpjump.commands.cycle_args import add_cycle_reading_arguments, analyse_from_args
from tmpjump.commands.design_args import _DESIGN_FLAGS, add_design_arguments, design_from_args
from tmpjump.commands.output import format_table, print_json
from tmpjump.commands.output_files import check_figure_file
from tmpjump.errors import OutOfRangeError
from tmpjump.measurements.cycle import METRICS, CycleAnalysis
from tmpjump.model.bellow_force import force, nonlinearity_ratio, stored_energy

EXAMPLES = """\
examples:
  tmpjump cycle --csv examples/cycle_synthetic.csv
  tmpjump cycle --csv test.csv --u-unit mm --F-unit lbf --plot loops.png --preset nonlinear
  tmpjump cycle --csv test.csv --json
  tmpjump cycle --csv examples/lab_files/german.csv --u-column Standardweg --F-column 3

file: a comma, semicolon or tab separated table; columns u (displacement) and F (force), recognised
by name (u, displacement, compression, extension, position, deflection, weg; F, force, load, kraft)
or chosen with --u-column/--F-column (name or number); units in the header (u_mm, "u [in]",
"Load (kN)"), in a units row under it ("(mm)", "(N)") or by flag; optional cycle and t/time columns.
Read as well: a preamble above the header (test name, date...), '#' comment lines, a decimal comma
(detected, or --decimal), Latin-1 text (µm). Compression may be written as negative u, F or both:
detected from where |F| grows and flipped with a note, or refused with the --sign value to pass.
"""

_LABELS = {"E_compress_J": ("E_compress", "J", 1.0), "E_release_J": ("E_release", "J", 1.0),
           "eta": ("eta", "", 1.0), "R_n_compress": ("R_n compression", "", 1.0),
           "R_n_release": ("R_n release", "", 1.0), "F_max_N": ("F_max", "N", 1.0), "u_max_m": ("u_max", "mm", 1e3)}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "cycle", help="efficiency eta and nonlinearity R_n of a measured load-unload test",
        description="Split a universal tester's load-unload cycles into compression and release, average "
                    "the cycles, integrate E_compress and E_release (trapezoid on the measured points, with "
                    "an error bound), and report eta = E_release/E_compress, R_n on compression and release "
                    "(energy over F_max u_max / 2), F_max and u_max with standard deviations over the "
                    "cycles. With design flags, the model's curve is compared.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--csv", type=Path, required=True, metavar="FILE", help="the measured cycles")
    p.add_argument("--json", action="store_true", help="print the analysis as one JSON object")
    p.add_argument("--plot", type=Path, default=None, metavar="FILE.png",
                   help="figure of the loops, the averaged branches, the equivalent linear spring (and the model)")
    add_cycle_reading_arguments(p)
    add_design_arguments(p, experiment=False)
    p.set_defaults(handler=run, preset=None)
    for action in p._actions:
        if action.dest == "preset":
            action.help = "compare with a preset's model curve (no model without --preset or design flags)"


def _model_given(args: argparse.Namespace) -> bool:
    return args.preset is not None or args.crease_law is not None or any(
        getattr(args, dest, None) is not None for _, dest, _, _ in _DESIGN_FLAGS)


def _model(args: argparse.Namespace, analysis: CycleAnalysis) -> dict | None:
    """The model's force, energy and R_n at the measured u_max, and its curve."""
    if not _model_given(args):
        return None
    design = design_from_args(argparse.Namespace(**{**vars(args), "preset": args.preset or "nonlinear"}))
    u_max = analysis.u_max
    try:
        u = np.linspace(0.0, u_max, 200)
        F = force(design, u)
    except OutOfRangeError as exc:
        raise OutOfRangeError(f"the model design cannot reach the measured u_max = {u_max * 1e3:.4g} mm: {exc}") from exc
    return {"design": design.to_dict(), "u_m": u, "F_N": F, "F_at_u_max_N": float(F[-1]),
            "energy_J": float(stored_energy(design, u_max)), "R_n": float(nonlinearity_ratio(design, u_max))}


def run(args: argparse.Namespace) -> int:
    if args.plot is not None:
        check_figure_file(args.plot, "--plot")
    analysis = analyse_from_args(args.csv, args)
    model = _model(args, analysis)
    figure = None
    if args.plot is not None:
        from tmpjump.measurements.cycle_plot import cycle_figure

        curve = None if model is None else (f"model (preset {args.preset or 'nonlinear'} and design flags)",
                                            model["u_m"], model["F_N"])
        figure = cycle_figure(analysis, args.plot, model=curve)
    if args.json:
        out = analysis.to_dict()
        out["model"] = None if model is None else {k: v for k, v in model.items() if k not in ("u_m", "F_N")}
        out["files"] = {"plot": str(figure) if figure else None}
        print_json(out)
        return 0
    s = analysis.summary()
    rows = []
    for m in METRICS:
        name, unit, scale = _LABELS[m]
        bound = s[m]["integration_bound"] * scale if "integration_bound" in s[m] else "-"  # measured, not integrated
        rows.append((name + (f" [{unit}]" if unit else ""), s[m]["mean"] * scale, s[m]["sd"] * scale, bound))
    print(f"{analysis.source}: {len(analysis.cycles)} cycles (units from the {analysis.units['from']}: "
          f"u in {analysis.units['u']}, F in {analysis.units['F']})")
    print(format_table(["metric", "mean", "sd over cycles", "integration bound"], rows))
    print("\nper cycle:")
    print(format_table(["cycle", "E_compress [J]", "E_release [J]", "eta", "R_n compression", "R_n release",
                        "F_max [N]", "u_max [mm]"],
                       [(c.label, c.E_compress, c.E_release, c.eta, c.R_n_compress, c.R_n_release, c.F_max,
                         c.u_max * 1e3) for c in analysis.cycles]))
    print(f"\ndisplacement offset {analysis.offset_u * 1e3:.4g} mm removed; preload {analysis.preload:.4g} N "
          + ("subtracted (tare)" if analysis.preload_mode == "tare" else "kept"))
    print("integration bound: |E - trapezoid| <= sum |du| |dF| / 2, if the force is monotone between samples")
    for note in analysis.notes:
        print(f"note: {note}")
    if model is not None:
        print(f"model at u_max = {analysis.u_max * 1e3:.4g} mm: F {model['F_at_u_max_N']:.6g} N "
              f"(measured {s['F_max_N']['mean']:.6g}), energy {model['energy_J']:.6g} J (measured release "
              f"{s['E_release_J']['mean']:.6g}, compression {s['E_compress_J']['mean']:.6g}), R_n {model['R_n']:.6g}")
    if figure is not None:
        print(f"wrote {figure}")
    return 0
