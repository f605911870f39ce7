"""``tmpjump optimize``: the appendix's close-to-linear TMP, and the design that jumps best."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from tmpjump.errors import InvalidParameterError
from tmpjump.paper.readings import READINGS, reading
from tmpjump.file_io import json_text, write_text_atomic
from tmpjump.studies.sweep import (MAX_STUDY_POINTS, PARAMETERS, StudyBase, parameter, parse_bounds, parse_values,
                                   study_bounds)
from tmpjump.units import DEG, MM
from tmpjump.commands.design_args import add_design_arguments, jumper_from_args
from tmpjump.commands.finite_results import require_finite
from tmpjump.commands.output import format_table
from tmpjump.commands.output_files import check_output_file
from tmpjump.commands.study_args import (MAX_SEED, add_batch_arguments, add_execution_arguments, batch_options,
                                         check_count, check_seed, execution, progress_bar, release_from_args)

MAX_POPSIZE = 1_000
"""Largest --popsize (population per parameter; scipy's default is 15)."""
MAX_GENERATIONS = 100_000
"""Largest --maxiter."""
MAX_OBJECTIVE_POINTS = 1_000_000
"""Largest --points of optimize linear-equivalent (8 MB per force array)."""
MAX_EVALUATIONS = 1_000_000
"""Largest --max-evaluations per search."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("optimize", help="optimise a design: the appendix's linear TMP, or the best jump",
                       description="Design optimisation on the model (SI results; designs in MODEL.md names).")
    which = p.add_subparsers(dest="problem", metavar="PROBLEM")
    which.required = True

    lin = which.add_parser(
        "linear-equivalent", help="the appendix's search for a close-to-linear TMP (Powell and Nelder-Mead)",
        description="Minimise sum |F_TMP - F_ideal| at ~2000 points of [0, u_max] over alpha, c, d, l, m inside "
                    "the study's bounds, with stiff main folds (kM_hat 0.0946) and soft sub-folds (kS_hat 0.0186) "
                    "and F_TMP(u_max) equal to the nonlinear prototype's, with Powell and Nelder-Mead, for the "
                    "printed model and each named reading, side by side with the appendix's table. N is held "
                    "fixed (default 8) or enumerated (--N-values 6:10:1). The force constraint is met exactly by "
                    "scaling the main-fold lengths c, l, m (the force is affine in c + l + m), or by a penalty.")
    lin.add_argument("--readings", default=",".join(r.key for r in READINGS),
                     help="comma-separated readings (default: all: " + ", ".join(r.key for r in READINGS) + ")")
    lin.add_argument("--N-values", dest="N_values", default="8", help="N to search, e.g. 8 or 6:10:1 (default 8)")
    lin.add_argument("--constraint", choices=("scale", "penalty"), default="scale",
                     help="how F(u_max) = F_target is imposed (default scale)")
    lin.add_argument("--points", type=int, default=2000, help="sample points of the objective (default 2000)")
    lin.add_argument("--compression-mm", dest="u_max_mm", type=float, default=110.0,
                     help="u_max, mm (default 110, the prototypes')")
    lin.add_argument("--max-evaluations", type=int, default=4000, help="objective evaluations per search (default 4000)")
    lin.add_argument("--json", action="store_true", help="print the results as one JSON object")
    lin.add_argument("--out", type=Path, default=None, help="also write the JSON to this file")
    lin.set_defaults(handler=run_linear)

    jump = which.add_parser(
        "jump", help="maximise airtime or clearance under constraints (differential evolution, batch engine)",
        description="Differential evolution over design parameters inside bounds (default: N, alpha, c, d, l, m in "
                    "the study's bounds), masses, eta and crease stiffnesses fixed (the preset's, or the flags). "
                    "Each candidate is compressed as far as the first limit allows: the release compression "
                    "(--compression-mm or --folding-ratio, default the preset's), --max-folding-ratio, "
                    "--max-force-N. The optimum is reported against the paper's nonlinear prototype.")
    add_design_arguments(jump)
    opt = jump.add_argument_group("optimisation")
    opt.add_argument("--maximize", choices=("airtime", "clearance"), default="airtime", help="objective (default airtime)")
    opt.add_argument("--param", action="append", default=[], metavar="NAME", help="a design parameter to optimise")
    opt.add_argument("--values", action="append", default=[], metavar="LO:HI", help="its bounds, user units")
    opt.add_argument("--max-force-N", dest="max_force", type=float, default=None, help="largest release force, N")
    opt.add_argument("--max-folding-ratio", type=float, default=None, help="largest release folding ratio")
    opt.add_argument("--popsize", type=int, default=15, help="population per parameter (default 15)")
    opt.add_argument("--maxiter", type=int, default=30, help="generations (default 30)")
    opt.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    opt.add_argument("--json", action="store_true", help="print the result as one JSON object")
    opt.add_argument("--out", type=Path, default=None, help="also write the JSON to this file")
    add_batch_arguments(jump)
    add_execution_arguments(jump)
    jump.set_defaults(handler=run_jump)


# -- linear-equivalent --------------------------------------------------------------------------------
def _N_values(spec: str) -> list[int]:
    values = parse_values("N", spec)
    out = [int(v) for v in values]
    lo, hi = 6, 10
    bad = [n for n in out if not lo <= n <= hi]
    if bad:
        raise InvalidParameterError("--N-values", spec, f"values inside the study's bounds {lo} <= N <= {hi}")
    return out


def run_linear(args: argparse.Namespace) -> int:
    if args.out is not None:
        check_output_file(args.out, "--out")
    from tmpjump.studies.optimize_linear import optimise_reading

    keys = [k.strip() for k in args.readings.split(",") if k.strip()]
    if not keys:
        raise InvalidParameterError("--readings", args.readings, "at least one reading")
    readings = [reading(k) for k in keys]
    N_values = _N_values(args.N_values)
    check_count("--points", args.points, 2, MAX_OBJECTIVE_POINTS)
    check_count("--max-evaluations", args.max_evaluations, 1, MAX_EVALUATIONS)
    if not (math.isfinite(args.u_max_mm) and args.u_max_mm > 0):
        raise InvalidParameterError("--compression-mm", args.u_max_mm, "a compression > 0 mm")
    results = [optimise_reading(r, N_values=N_values, constraint=args.constraint, points=args.points,
                                u_max=args.u_max_mm * MM, max_evaluations=args.max_evaluations) for r in readings]
    payload = {
        "problem": {"kM_hat": 0.0946, "kS_hat": 0.0186, "u_max_m": args.u_max_mm * MM, "points": args.points,
                    "N_values": N_values, "constraint": args.constraint,
                    "bounds": {"alpha": [30 * DEG, 70 * DEG], "c": [0.02, 0.04], "d": [0.02, 0.04],
                               "l": [0.02, 0.04], "m": [0.02, 0.04]}},
        "readings": [{
            "reading": res.reading.key, "label": res.reading.label, "F_target_N": res.target.F_target,
            "optima": [o.as_dict() for o in res.best.values()],
            "runs": [o.as_dict() for o in res.runs],
            "paper": [{"method": row.method, "printed_error_N": row.error_N,
                       "design": {"N": row.N, "alpha": row.alpha_deg * DEG, "c": row.c_mm * MM, "d": row.d_mm * MM,
                                  "l": row.l_mm * MM, "m": row.m_mm * MM},
                       "in_this_model": ours.as_dict() if ours is not None else None, "note": why or None}
                      for row, ours, why in res.paper],
        } for res in results],
    }
    if args.out is not None:
        write_text_atomic(args.out, json_text(payload))
    if args.json:
        print(json_text(payload), end="")
        return 0
    headers = ["reading", "method", "N", "alpha [deg]", "c", "d", "l", "m [mm]", "error [N]",
               "F(u_max) [N]", "R_n"]
    table: list[tuple[str, str, int, float, float, float, float, float, float, float | str, float | str]] = []
    for res in results:
        for row, ours, why in res.paper:
            table.append((res.reading.key, f"paper {row.method} (printed)", row.N, row.alpha_deg, row.c_mm, row.d_mm,
                          row.l_mm, row.m_mm, row.error_N, "", ""))
            if ours is not None:
                table.append((res.reading.key, f"paper {row.method} design, this model", row.N, row.alpha_deg,
                              row.c_mm, row.d_mm, row.l_mm, row.m_mm, ours.error_N, ours.F_u_max_N, ours.R_n))
        for o in res.best.values():
            table.append((res.reading.key, o.method + ("" if o.feasible else " (infeasible)"), o.N, o.alpha_deg,
                          o.c_mm, o.d_mm, o.l_mm, o.m_mm, o.error_N, o.F_u_max_N, o.R_n))
    print(format_table(headers, table))
    print()
    for res in results:
        print(f"{res.reading.key}: F_target = F_nonlinear({args.u_max_mm:g} mm) = {res.target.F_target:.6g} N")
    print(f"N searched: {N_values}; constraint: {args.constraint}; {args.points} points. c, l, m enter the force "
          "only through c + l + m, so their split is not determined (same error for any split).")
    return 0


# -- jump ----------------------------------------------------------------------------------------------
def run_jump(args: argparse.Namespace) -> int:
    if args.out is not None:
        check_output_file(args.out, "--out")
    from tmpjump.studies.optimize_jump import JumpProblem, ReleaseLimits, maximise, prototype_jumps

    if len(args.param) != len(args.values):
        raise InvalidParameterError("--param/--values", f"{len(args.param)} --param and {len(args.values)} --values",
                                    "one --values LO:HI after each --param")
    bounds = {parameter(n).name: parse_bounds(n, v) for n, v in zip(args.param, args.values)} or study_bounds()
    for name in bounds:
        if getattr(args, PARAMETERS[name].column, None) is not None:
            raise InvalidParameterError("--param", name, f"a parameter not also fixed by its own flag "
                                        f"(--{PARAMETERS[name].column.replace('_', '-')})")
    check_count("--popsize", args.popsize, 1, MAX_POPSIZE, "population per parameter")
    check_count("--maxiter", args.maxiter, 1, MAX_GENERATIONS, "generations")
    check_seed("--seed", args.seed, high=MAX_SEED)
    candidates = args.popsize * len(bounds) * (args.maxiter + 1)
    if candidates > MAX_STUDY_POINTS:
        raise InvalidParameterError("--popsize/--maxiter", f"{candidates:,} candidate designs "
                                    f"({args.popsize} x {len(bounds)} parameters x {args.maxiter + 1} generations)",
                                    f"at most {MAX_STUDY_POINTS:,}")
    base_jumper = jumper_from_args(args)
    release = release_from_args(args)
    base = StudyBase.from_jumper(base_jumper, release)
    problem = JumpProblem(base, bounds, ReleaseLimits(release, args.max_force, args.max_folding_ratio),
                          args.maximize, batch_options(args))
    run_kw = execution(args)
    with progress_bar(args.maxiter, not args.no_progress, "generation") as update:
        best = maximise(problem, popsize=args.popsize, maxiter=args.maxiter, seed=args.seed, progress=update,
                        **run_kw)
    require_finite("the optimum", best.metrics)
    proto = prototype_jumps(problem, **run_kw)
    payload = {
        "objective": args.maximize, "bounds": {PARAMETERS[n].column: list(b) for n, b in bounds.items()},
        "limits": problem.limits.as_dict(), "fixed": {k: v for k, v in base_jumper.to_dict().items()
                                                      if k not in bounds and k not in ("u_max",)},
        "optimum": {"design": best.jumper.to_dict(), "values": {PARAMETERS[n].column: v for n, v in best.values.items()},
                    "folding_ratio": best.jumper.folding_ratio, "metrics": best.metrics},
        "search": {"method": "scipy.optimize.differential_evolution", "candidates": best.evaluations,
                   "generations": best.generations, "message": best.message, "converged": best.converged,
                   "relative_spread": best.spread, "tol": best.tol, "popsize": args.popsize,
                   "seed": args.seed},
        "prototype": {label: {"design": j.to_dict() if j is not None else None, "metrics": m, "error": e or None}
                      for label, (j, m, e) in proto.items()},
    }
    if args.out is not None:
        write_text_atomic(args.out, json_text(payload))
    if args.json:
        print(json_text(payload), end="")
        return 0
    key = {"airtime": "airtime_s", "clearance": "clearance_m"}[args.maximize]
    rows = [("optimum", best.metrics["airtime_s"], best.metrics["clearance_m"] * 1e3, best.metrics["F_max_N"],
             best.metrics["u_max_m"] * 1e3, best.jumper.folding_ratio, best.metrics["R_n"], "")]
    for label, (j, m, e) in proto.items():
        rows.append((f"nonlinear prototype, {label}", m.get("airtime_s", math.nan),
                     m.get("clearance_m", math.nan) * 1e3, m.get("F_max_N", math.nan), m.get("u_max_m", math.nan) * 1e3,
                     j.folding_ratio if j is not None else math.nan, m.get("R_n", math.nan), e))
    print(format_table(["design", "airtime [s]", "clearance [mm]", "F_max [N]", "u_max [mm]", "R_F", "R_n", "note"],
                       rows))
    print("\noptimum: " + ", ".join(f"{PARAMETERS[n].column} = {v:.6g}" for n, v in best.values.items()))
    ref = proto["under the same limits"][1].get(key, math.nan)
    if math.isfinite(ref):
        print(f"{args.maximize}: {best.metrics[key] / ref:.4f} x the prototype's under the same limits")
    print(f"{best.evaluations} candidates in {best.generations} generations; {best.convergence_note()}")
    return 0
