"""``tmpjump linearize``: the jumper's state-space model at the ground or the flight operating point."""

from __future__ import annotations

import argparse

import numpy as np

from tmpjump.simulation.linearize import MODES, linearize
from tmpjump.commands.design_args import add_design_arguments, jumper_from_args
from tmpjump.commands.output import print_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("linearize", help="linear state-space model (A, B, C, D, poles) at an operating point",
                       description="Linearise the jumper: state [y1, v1, y2, v2] (m, m/s), input F_ext "
                                   "(N, downward on the upper mass), outputs y2 and u (m). Mode 'ground': "
                                   "static equilibrium on the ground, F(u_eq) = m2 g. Mode 'flight': "
                                   "airborne, the relative motion about u = 0 (deviations from free fall).")
    add_design_arguments(p)
    p.add_argument("--mode", choices=MODES, default="ground", help="operating point (default ground)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: A, B, C, D, states, inputs, outputs, poles ([re, im] "
                        "in 1/s), operating_point")
    p.set_defaults(handler=run)


def _matrix(name: str, M: np.ndarray) -> str:
    rows = ["  [" + ", ".join(f"{v: .9g}" for v in row) + "]" for row in M]
    return f"{name} =\n" + "\n".join(rows)


def run(args: argparse.Namespace) -> int:
    model = linearize(jumper_from_args(args), args.mode)
    out = model.to_dict()
    if args.json:
        print_json(out)
        return 0
    point = out["operating_point"]
    print(f"operating point ({args.mode}): u = {point['u_m'] * 1e3:.6g} mm, F_ext = {point['F_ext_N']:.6g} N, "
          "x = [" + ", ".join(f"{k} {v:.6g}" for k, v in point["state"].items()) + "]")
    print(f"states  {', '.join(model.state_names)}   inputs  {', '.join(model.input_names)}   "
          f"outputs  {', '.join(model.output_names)}")
    for name in ("A", "B", "C", "D"):
        print(_matrix(name, getattr(model, name)))
    print("poles [1/s]: " + ", ".join(f"{p.real:.6g}{p.imag:+.6g}j" for p in model.poles))
    if "natural_frequency_rad_per_s" in out:
        w, z = out["natural_frequency_rad_per_s"], out["damping_ratio"]
        print(f"oscillator: omega_n = {w:.6g} rad/s ({w / (2 * np.pi):.6g} Hz), damping ratio {z:.6g}")
    return 0
