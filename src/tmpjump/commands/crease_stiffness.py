"""``tmpjump crease-stiffness``: the appendix's crease test, k_theta = F_perp d_perp / (theta_0 - theta_l)."""

from __future__ import annotations

import argparse

import numpy as np

from tmpjump.commands.finite_results import require_finite
from tmpjump.commands.output import format_table, print_json
from tmpjump.errors import InvalidParameterError
from tmpjump.measurements.crease_test import CreaseTest

EXAMPLES = """\
examples:
  tmpjump crease-stiffness --force-N 0.0176 --lever-mm 30 --theta0-deg 90 --theta-deg 60 --length-mm 60
  tmpjump crease-stiffness --force-N 0.01,0.02,0.04,0.08 --lever-mm 30 --theta-deg 80,70,55,35 --length-mm 60

k_hat is the model's kM_hat / kS_hat (N/rad per unit crease length).
"""


def _values(text: str, flag: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InvalidParameterError(flag, repr(text), "a number or comma-separated numbers") from None
    if not values:
        raise InvalidParameterError(flag, repr(text), "at least one number")
    return values


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "crease-stiffness", help="torsional stiffness of a crease sample from a load test (the appendix)",
        description="k_theta = F_perp d_perp / (theta_0 - theta_l) (the paper's eq. 20) and k_hat = "
                    "k_theta / length, per load. Comma-separated lists give one row per load; a single "
                    "value applies to every load.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--force-N", required=True, metavar="F", help="perpendicular load F_perp, N")
    p.add_argument("--lever-mm", required=True, metavar="D", help="distance d_perp of the load from the crease line, mm")
    p.add_argument("--theta0-deg", default="90", metavar="A", help="rest angle theta_0, deg (default 90, the appendix's)")
    p.add_argument("--theta-deg", required=True, metavar="A", help="angle under the load theta_l, deg")
    p.add_argument("--length-mm", type=float, required=True, help="crease length of the sample, mm")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=run)


def _finite_test(args: argparse.Namespace) -> CreaseTest:
    """The test of the command line, its inputs and results finite in SI (or refused in one line).

    A finite input in user units can overflow in SI (1e308 mm) or make a result overflow
    (``--length-mm 1e-320``: k_hat = inf; ``--force-N 1e300 --lever-mm 1e300``: k_theta = inf).
    """
    with np.errstate(all="ignore"):  # the overflow is reported below, not as a RuntimeWarning
        test = CreaseTest.from_user_units(_values(args.force_N, "--force-N"), _values(args.lever_mm, "--lever-mm"),
                                          _values(args.theta0_deg, "--theta0-deg"),
                                          _values(args.theta_deg, "--theta-deg"), args.length_mm)
        values = {"F_perp [N]": test.F_perp, "d_perp [m]": test.d_perp, "theta_0 [rad]": test.theta_0,
                  "theta_l [rad]": test.theta_l, "length [m]": test.length, "k_theta [N m/rad]": test.k_theta,
                  "k_hat [N/rad]": test.k_hat}
    require_finite("the crease stiffness", values, lambda name, i: f"(load {i + 1})")
    return test


def run(args: argparse.Namespace) -> int:
    test = _finite_test(args)
    if args.json:
        print_json(test.to_dict())
        return 0
    rows = [(float(F), d * 1e3, np.degrees(t0), np.degrees(tl), k, kh)
            for F, d, t0, tl, k, kh in zip(test.F_perp, test.d_perp, test.theta_0, test.theta_l, test.k_theta,
                                          test.k_hat)]
    print(format_table(["F_perp [N]", "d_perp [mm]", "theta_0 [deg]", "theta_l [deg]", "k_theta [N m/rad]",
                        "k_hat [N/rad]"], rows))
    print(f"\ncrease length {test.length * 1e3:g} mm; k_hat is the model's kM_hat / kS_hat")
    return 0
