"""``tmpjump linearize``: a linear state-space model, of the built-in jumper at its ground or flight
operating point (``--mode``), or of any Model Exchange FMU (``--fmu``)."""

from __future__ import annotations

import argparse

import numpy as np

from tmpjump.commands.design_args import add_design_arguments, jumper_from_args
from tmpjump.commands.finite_results import require_finite
from tmpjump.commands.output import print_json
from tmpjump.commands.output_files import check_figure_file
from tmpjump.errors import TMPJumpError
from tmpjump.simulation.linearize import MODES, linearize

DESIGN_DESTS = ("N", "alpha_deg", "c_mm", "d_mm", "l_mm", "m_mm", "kM_hat", "kS_hat", "theta_M0_deg", "theta_1_deg",
                "theta_2_deg", "main_fold_coefficient", "crease_law", "eta", "m1_g", "m2_g", "compression_mm",
                "folding_ratio", "liftoff", "g")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("linearize", help="linear state-space model (A, B, C, D, poles): the jumper, or any ME FMU",
                       description="Linearise the jumper: state [y1, v1, y2, v2] (m, m/s), input F_ext "
                                   "(N, downward on the upper mass), outputs y2 and u (m). Mode 'ground': "
                                   "static equilibrium on the ground, F(u_eq) = m2 g. Mode 'flight': "
                                   "airborne, the relative motion about u = 0 (deviations from free fall). "
                                   "With --fmu: any FMI 2 or FMI 3 Model Exchange FMU at its start, at a "
                                   "time (--at-time) or at a steady state (--steady-state), from its "
                                   "directional derivatives when it has them, else central differences "
                                   "scaled by the nominal values.")
    add_design_arguments(p)
    p.add_argument("--mode", choices=MODES, default=None, help="operating point of the jumper (default ground)")
    fmu = p.add_argument_group("any Model Exchange FMU")
    fmu.add_argument("--fmu", metavar="PATH", default=None, help="linearise this FMU (FMI 2 or 3, Model Exchange)")
    point = fmu.add_mutually_exclusive_group()
    point.add_argument("--at-time", dest="at_time", type=float, metavar="T", default=None,
                       help="at time T (s), after integrating from the start with the inputs held at their start values")
    point.add_argument("--steady-state", dest="steady_state", action="store_true",
                       help="at a steady state dx/dt = 0 found from the initial state")
    fmu.add_argument("--inputs", nargs="+", metavar="NAME", default=None,
                     help="Real inputs (columns of B, D); default every continuous Real input")
    fmu.add_argument("--outputs", nargs="+", metavar="NAME", default=None,
                     help="Real outputs (rows of C, D); default every continuous Real output")
    p.add_argument("--bode", metavar="FILE.png", default=None, help="also draw the Bode diagram (--fmu)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: A, B, C, D, states, inputs, outputs, poles ([re, im] "
                        "in 1/s), operating_point (with --fmu also method and the directional vs finite-"
                        "difference difference)")
    p.set_defaults(handler=run)


def _matrix(name: str, M: np.ndarray) -> str:
    rows = ["  [" + ", ".join(f"{v: .9g}" for v in row) + "]" for row in M]
    return f"{name} =\n" + ("\n".join(rows) if rows else "  (empty)")


def _poles(poles: np.ndarray) -> str:
    return "poles [1/s]: " + (", ".join(f"{p.real:.6g}{p.imag:+.6g}j" for p in poles) or "none")


def run(args: argparse.Namespace) -> int:
    if args.fmu is not None:
        return _run_fmu(args)
    for flag, given in (("--at-time", args.at_time is not None), ("--steady-state", args.steady_state),
                        ("--inputs", args.inputs is not None), ("--outputs", args.outputs is not None),
                        ("--bode", args.bode is not None)):
        if given:
            raise TMPJumpError(f"{flag} needs --fmu PATH (the built-in jumper takes --mode)")
    mode = args.mode or "ground"
    model = linearize(jumper_from_args(args), mode)
    require_finite(f"the linear model ({mode})", {name: getattr(model, name) for name in ("A", "B", "C", "D")})
    out = model.to_dict()
    if args.json:
        print_json(out)
        return 0
    point = out["operating_point"]
    print(f"operating point ({mode}): u = {point['u_m'] * 1e3:.6g} mm, F_ext = {point['F_ext_N']:.6g} N, "
          "x = [" + ", ".join(f"{k} {v:.6g}" for k, v in point["state"].items()) + "]")
    print(f"states  {', '.join(model.state_names)}   inputs  {', '.join(model.input_names)}   "
          f"outputs  {', '.join(model.output_names)}")
    for name in ("A", "B", "C", "D"):
        print(_matrix(name, getattr(model, name)))
    print(_poles(model.poles))
    if "natural_frequency_rad_per_s" in out:
        w, z = out["natural_frequency_rad_per_s"], out["damping_ratio"]
        print(f"oscillator: omega_n = {w:.6g} rad/s ({w / (2 * np.pi):.6g} Hz), damping ratio {z:.6g}")
    return 0


def _run_fmu(args: argparse.Namespace) -> int:
    from tmpjump.harness.fmu_linearize import linearization

    if args.mode is not None:
        raise TMPJumpError("--mode is for the built-in jumper; with --fmu use --at-time T or --steady-state")
    if args.bode:
        check_figure_file(args.bode, "--bode")
    design = [d for d in DESIGN_DESTS if getattr(args, d, None) is not None]
    if design or args.preset != "nonlinear":
        raise TMPJumpError("the design flags (--preset, --N, ...) are for the built-in jumper, not for --fmu "
                           f"(given: {', '.join(design) or 'preset'})")
    lin = linearization(args.fmu, at_time=args.at_time, steady_state=args.steady_state, inputs=args.inputs,
                        outputs=args.outputs)
    if args.bode:
        if not lin.inputs or not lin.outputs:
            raise TMPJumpError("--bode needs at least one input and one output")
        from tmpjump.harness.figures import state_space_bode_figure

        where = "a steady state" if args.steady_state else f"t = {lin.time:g} s"
        state_space_bode_figure(lin.system, args.bode, title=f"{lin.model}: linearised at {where}")
    if args.json:
        print_json(lin.to_dict() | ({"bode": args.bode} if args.bode else {}))
        return 0
    where = "steady state" if args.steady_state else f"t = {lin.time:g} s"
    print(f"{lin.model} ({args.fmu}) linearised at {where} from its {lin.method}")
    print("x = [" + ", ".join(f"{n} {v:.6g}" for n, v in zip(lin.states, lin.x)) + "]"
          + ("   u = [" + ", ".join(f"{n} {v:.6g}" for n, v in zip(lin.inputs, lin.u)) + "]" if lin.inputs else ""))
    print(f"states  {', '.join(lin.states)}   inputs  {', '.join(lin.inputs) or '-'}   "
          f"outputs  {', '.join(lin.outputs) or '-'}")
    for name in ("A", "B", "C", "D"):
        print(_matrix(name, getattr(lin, name)))
    print(_poles(lin.poles))
    if lin.difference is not None:
        print("finite differences vs directional derivatives (max relative difference): "
              + ", ".join(f"{k} {v:.3g}" for k, v in lin.difference.items()))
    if args.bode:
        print(f"Bode diagram: {args.bode}")
    return 0
