"""``tmpjump calibrate``: least-squares fit of model options/parameters to the paper's tables or a CSV."""

from __future__ import annotations

import argparse
from typing import Any
import math
from pathlib import Path

import numpy as np

from tmpjump.studies.calibrate import (JUMP_COLUMNS, SPECS, ForceTarget, calibrate, csv_targets, cycle_target,
                                       force_points_target, paper_targets, reproduce_tables)
from tmpjump.errors import InvalidParameterError, TMPJumpError
from tmpjump.input_files import checked_input_file, read_input_bytes
from tmpjump.file_io import json_text, write_text_atomic
from tmpjump.commands.design_args import add_design_arguments, design_from_args, jumper_from_args
from tmpjump.commands.finite_results import require_finite
from tmpjump.commands.output import format_table
from tmpjump.commands.output_files import check_output_file
from tmpjump.commands.study_args import add_batch_arguments, batch_options, check_count
from tmpjump.commands.cycle_args import (add_cycle_reading_arguments, analyse_from_args, check_cycle_reading_arguments,
                                         reading_options)
from tmpjump.measurements.cycle import DEFAULT_NOISE_FRACTION, CycleAnalysis, apply_sign, check_not_degenerate, is_cycle
from tmpjump.measurements.cycle_file import read_cycle_file
from tmpjump.model.bellow_force import nonlinearity_ratio

MAX_EVALUATIONS = 100_000
"""Largest --max-evaluations (each is a batch of jumps or force curves)."""

# Flags that set a particular design or experiment, meaningless for the two prototypes of the
# paper's tables (their experiments are the paper's, gravity and lift-off criterion included).
_GEOMETRY_FLAGS = ("N", "alpha_deg", "c_mm", "d_mm", "l_mm", "m_mm", "kM_hat", "kS_hat", "eta", "m1_g", "m2_g",
                   "compression_mm", "folding_ratio", "g", "liftoff")
_OPTION_FIELDS = {"theta_M0_deg": "theta_M0", "theta_1_deg": "theta_1", "theta_2_deg": "theta_2",
                  "main_fold_coefficient": "main_fold_coefficient", "crease_law": "crease_law"}

EXAMPLES = """\
examples:
  tmpjump calibrate --target analytical --fit theta_M0,main_fold_coefficient
  tmpjump calibrate --target experimental --fit theta_M0,main_fold_coefficient --crease-law tangent
  tmpjump calibrate --csv my_curve.csv --preset nonlinear --fit kM_hat,kS_hat     (columns u_mm,F_N[,F_sd_N])
  tmpjump calibrate --csv my_cycles.csv --fit kM_hat,kS_hat   (a load-unload test, as for tmpjump cycle: the mean
                                                         of its averaged compression and release curves)
  tmpjump calibrate --csv my_jumps.csv --fit eta      (columns airtime_s,clearance_m[,airtime_sd_s,clearance_sd_m,
                                                        preset,compression_mm])
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibrate", help="fit model options/parameters to the paper's jumping table or to measured data",
        description="Least-squares fit (scipy least_squares, bounded) of chosen parameters: model options shared "
                    "by all targets (" + ", ".join(k for k, s in SPECS.items() if s.shared) + ") and design "
                    "parameters fitted per design (" + ", ".join(k for k, s in SPECS.items() if not s.shared)
                    + "). Reports fitted values with Jacobian-based standard errors, residuals, and how the "
                      "calibrated model reproduces both rows of the paper's jumping table.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    target = p.add_mutually_exclusive_group(required=True)
    target.add_argument("--target", choices=("analytical", "experimental"),
                        help="the paper's jumping table: analytical or experimental row, both prototypes")
    target.add_argument("--csv", type=Path, default=None, metavar="FILE",
                        help="measured force-displacement points or jump metrics of the design of the flags")
    p.add_argument("--fit", default="theta_M0,main_fold_coefficient",
                   help="comma-separated parameters (default theta_M0,main_fold_coefficient); angles in deg")
    p.add_argument("--max-evaluations", type=int, default=60,
                   help="residual evaluations of the least-squares solver (default 60)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--out", type=Path, default=None, help="also write the JSON to this file")
    p.add_argument("--branch", choices=("mean", "loading", "release"), default="mean",
                   help="for a load-unload file: fit the mean of the averaged compression and release curves "
                        "(default; the model's elastic force, its hysteresis being the damping), or one of them")
    add_design_arguments(p)
    add_batch_arguments(p)
    add_cycle_reading_arguments(p)
    p.set_defaults(handler=run)


def _targets(args: argparse.Namespace) -> tuple[list, CycleAnalysis | None, list[str]]:
    """The targets of the flags, the analysis of a load-unload file (None for other data), and
    what the reader of a force-points file noted (sign convention, format)."""
    check_cycle_reading_arguments(args, applies=args.csv is not None, needs="--csv FILE")
    if args.csv is not None:
        checked_input_file(args.csv, "--csv")
    analysis: list[CycleAnalysis] = []
    notes: list[str] = []
    targets = _read_targets(args, analysis, notes)
    return targets, (analysis[0] if analysis else None), notes


def _read_targets(args: argparse.Namespace, analysis: list[CycleAnalysis], notes: list[str]) -> list:
    if args.target is not None:
        given = [f for f in _GEOMETRY_FLAGS if getattr(args, f, None) is not None]
        if given:
            raise InvalidParameterError("--" + given[0].replace("_", "-"), getattr(args, given[0]),
                                        "no design flags with --target (the paper's two prototypes and their "
                                        "experiments are fixed; "
                                        "only the model options --theta-M0-deg, --theta-1-deg, --theta-2-deg, "
                                        "--main-fold-coefficient, --crease-law apply)")
        design = design_from_args(argparse.Namespace(**{**vars(args), "preset": "nonlinear"}))
        options = {f: getattr(design, f) for dest, f in _OPTION_FIELDS.items() if getattr(args, dest, None) is not None}
        return paper_targets(args.target, options)
    header = _header(args.csv)
    if all(c in header for c in JUMP_COLUMNS):  # a CSV of jump metrics, not of forces
        return csv_targets(args.csv, jumper_from_args(args))
    # one reader for force points and load-unload cycles, the same as tmpjump cycle's
    data = read_cycle_file(args.csv, options=reading_options(args))
    if is_cycle(data):
        analysis.append(analyse_from_args(args.csv, args))
        return [cycle_target(analysis[0], jumper_from_args(args), args.branch)]
    if data.u.size > 1 or np.all(data.F == 0):
        check_not_degenerate(data)  # a single nonzero force point may fit one parameter
    if "F_sd_N" in header:
        return csv_targets(args.csv, jumper_from_args(args))  # force points with their spreads
    notes += data.notes
    if data.u.size > 1:
        data = apply_sign(data, "flip" if args.flip_sign else (args.sign or "auto"),
                          DEFAULT_NOISE_FRACTION * float(np.ptp(data.u)), notes)
    return [force_points_target("csv", jumper_from_args(args), data.u, data.F)]


def _header(path: Path) -> list[str]:
    """The column names of the file's first line that is not a comment (its header, for a plain CSV)."""
    text = read_input_bytes(path, "--csv").decode("latin-1")
    line = next((line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")), "")
    return [c.strip() for c in line.split(",")]


def _measured(analysis: CycleAnalysis) -> dict[str, Any]:
    """What tmpjump cycle reports of the file: eta and R_n, for the calibrate report."""
    s = analysis.summary()
    return {"cycles": len(analysis.cycles), "eta": s["eta"]["mean"], "R_n_release": s["R_n_release"]["mean"],
            "R_n_compress": s["R_n_compress"]["mean"], "u_max_m": analysis.u_max, "notes": list(analysis.notes)}


def run(args: argparse.Namespace) -> int:
    if args.out is not None:
        check_output_file(args.out, "--out")
    names = [n.strip() for n in args.fit.split(",") if n.strip()]
    check_count("--max-evaluations", args.max_evaluations, 1, MAX_EVALUATIONS)
    options = batch_options(args)
    targets, analysis, reading_notes = _targets(args)
    result = calibrate(targets, names, options=options, max_evaluations=args.max_evaluations)
    # standard errors may be undefined (NaN) without spare data; the fit itself must be finite
    require_finite("the calibration", {**{n: f["value"] for n, f in result.fitted().items()}, "cost": result.cost})
    tables = reproduce_tables(result, options)
    kind = "force-displacement" if isinstance(targets[0], ForceTarget) else "jump metrics"
    data_rows = []
    col = 0
    for t in targets:
        if isinstance(t, ForceTarget):
            for i in range(t.u.size):
                data_rows.append({"target": t.label, "quantity": f"F(u = {t.u[i] * 1e3:g} mm) [N]",
                                  "data": float(result.data[col]), "model": float(result.model[col]),
                                  "residual": float(result.residuals[col])})
                col += 1
        else:
            for q in ("airtime [s]", "clearance [m]"):
                data_rows.append({"target": t.label, "quantity": q, "data": float(result.data[col]),
                                  "model": float(result.model[col]), "residual": float(result.residuals[col])})
                col += 1
    payload: dict[str, Any] = {
        "targets": {"kind": kind, "source": args.target or str(args.csv), "count": len(targets)},
        "fitted": result.fitted(),
        "residuals": {"weighting": "(model - data) / sd" if result.weighted else
                      ("(model - data) / data" if kind == "jump metrics" else "model - data [N]"),
                      "values": data_rows, "cost": result.cost, "dof": result.dof},
        "standard_errors": "absolute (residuals divided by known spreads)" if result.weighted else
                           ("scaled by the residual variance" if result.dof > 0 else
                            "undefined (no more data than parameters)"),
        "paper_tables": tables,
        "solver": {"method": "scipy.optimize.least_squares (trf)", "evaluations": result.evaluations,
                   "message": result.message},
    }
    if reading_notes:
        payload["reading_notes"] = reading_notes
    if analysis is not None:
        payload["measured"] = _measured(analysis)
        payload["measured"]["model_R_n_at_u_max"] = _fitted_R_n(targets[0], result.fitted(), analysis.u_max)
    if args.out is not None:
        write_text_atomic(args.out, json_text(payload))
    if args.json:
        print(json_text(payload), end="")
        return 0
    print(format_table(["parameter", "start", "fitted", "standard error", "unit"],
                       [(n, f["start"], f["value"], f["standard_error"], f["unit"]) for n, f in result.fitted().items()]))
    print()
    shown = data_rows[:30]
    print(format_table(["target", "quantity", "data", "model", "residual"],
                       [(r["target"], r["quantity"], r["data"], r["model"], r["residual"]) for r in shown]))
    if len(data_rows) > len(shown):
        print(f"... {len(data_rows) - len(shown)} more data points")
    print(f"\nresiduals: {payload['residuals']['weighting']}; cost {result.cost:.6g}, {result.dof} degrees of freedom; "
          f"standard errors {payload['standard_errors']}")
    for note in reading_notes:
        print(f"note: {note}")
    if analysis is not None:
        m = payload["measured"]
        print(f"\nthe file as tmpjump cycle reads it: {m['cycles']} cycles, eta {m['eta']:.4f}, R_n on release "
              f"{m['R_n_release']:.4f}, on compression {m['R_n_compress']:.4f} (the calibrated model's R_n at "
              f"u_max = {m['u_max_m'] * 1e3:.4g} mm: {m['model_R_n_at_u_max']:.4f})")
        for note in m["notes"]:
            print(f"note: {note}")
    applied = tables[0]["applied"] if tables else []
    if not applied:
        # e.g. kM_hat, kS_hat fitted to a CSV of another design: nothing of the fit applies to the
        # paper's prototypes, and a table of them would show the uncalibrated model.
        print(f"\nthe paper's jumping table is not shown: none of the fitted parameters ({', '.join(names)}) is a "
              "model option shared by every design, so none applies to its two prototypes")
        return 0
    print(f"\nthe calibrated model ({', '.join(applied)} applied to both prototypes) against both rows of the "
          "paper's jumping table:")
    rows = []
    for r in tables:
        a, e = r["analytical"], r["experimental"]
        rows.append((r["prototype"], r["airtime_s"], a["airtime_s"], _pct(a["airtime_rel"]), e["airtime_s"],
                     _sd(e["airtime_z"]), r["clearance_m"] * 1e3,
                     a["clearance_m"] * 1e3, _pct(a["clearance_rel"]), e["clearance_m"] * 1e3, _sd(e["clearance_z"]),
                     r["note"] or ""))
    print(format_table(["prototype", "airtime [s]", "analytical", "diff", "experimental", "in sd",
                        "clearance [mm]", "analytical", "diff", "experimental", "in sd", "note"], rows))
    return 0


def _fitted_R_n(target: ForceTarget, fitted: dict[str, dict[str, Any]], u_max: float) -> float:
    """The nonlinearity ratio at ``u_max`` of the target's design with the fitted values (NaN if invalid)."""
    try:
        design = target.design.replace(**{name: f["value_si"] for name, f in fitted.items()})
        return float(nonlinearity_ratio(design, u_max))
    except (TMPJumpError, TypeError):
        return math.nan


def _pct(x: float) -> str:
    return f"{100 * x:+.2f} %" if math.isfinite(x) else "-"


def _sd(x: float) -> str:
    return f"{x:+.2f}" if math.isfinite(x) else "-"
