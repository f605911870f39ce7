"""The design and experiment flags shared by every command that takes a design.

Flags carry their unit in their name; values are converted to SI here, at the edge.
"""

from __future__ import annotations

import argparse
from typing import Any

from tmpjump.model.bounds import PARAMETER_BOUNDS
from tmpjump.model.design import CREASE_LAWS, LIFTOFF_CRITERIA, TMPDesign
from tmpjump.model.jumper import Jumper, compression_from
from tmpjump.model.presets import PRESET_NAMES, preset_design, preset_experiment, preset_jumper

# flag -> keyword of TMPDesign.from_user_units
_DESIGN_FLAGS: tuple[tuple[str, str, type, str], ...] = (
    ("--N", "N", int, "number of unit cells"),
    ("--alpha-deg", "alpha_deg", float, "sub-fold angle alpha, deg"),
    ("--c-mm", "c_mm", float, "crease length c, mm"),
    ("--d-mm", "d_mm", float, "unit-cell height d, mm"),
    ("--l-mm", "l_mm", float, "crease length l, mm"),
    ("--m-mm", "m_mm", float, "crease length m, mm"),
    ("--kM-hat", "kM_hat", float, "main-fold stiffness per unit length, N/rad"),
    ("--kS-hat", "kS_hat", float, "sub-fold stiffness per unit length, N/rad"),
    ("--theta-M0-deg", "theta_M0_deg", float, "resting main-fold angle, deg (default 60)"),
    ("--theta-1-deg", "theta_1_deg", float, "lower bound of the linear crease range, deg (default 38)"),
    ("--theta-2-deg", "theta_2_deg", float, "upper bound of the linear crease range, deg (default 70)"),
    ("--main-fold-coefficient", "main_fold_coefficient", float,
     "coefficient A_M of the main-fold term of eq. 1 (printed: 32)"),
)


def _eta_help() -> str:
    """The --eta help, with the limits of the bounds table."""
    bound = PARAMETER_BOUNDS["eta"]
    return f"efficiency ratio, {bound.min:g} <= eta <= {bound.max:g} (sets damping)"


def add_design_arguments(parser: argparse.ArgumentParser, *, experiment: bool = True,
                         release: bool | None = None) -> None:
    """Add ``--preset`` and the design flags; with ``experiment`` the jumper's flags (masses,
    eta, gravity, lift-off, release compression); with ``release`` only the release compression
    (``--compression-mm`` / ``--folding-ratio``; default: as ``experiment``). A command offers
    only the flags it uses: one it would ignore is refused as unrecognised."""
    group = parser.add_argument_group("design (SI inside; units in the flag names)")
    group.add_argument("--preset", choices=PRESET_NAMES, default="nonlinear",
                       help="start from a preset of the paper (default: nonlinear); other flags override it")
    for flag, dest, kind, text in _DESIGN_FLAGS:
        group.add_argument(flag, dest=dest, type=kind, default=None, help=text)
    group.add_argument("--crease-law", dest="crease_law", choices=CREASE_LAWS, default=None,
                       help="crease moment law: secant (printed, default) or tangent")
    release = experiment if release is None else release
    if not (experiment or release):
        return
    exp = parser.add_argument_group("experiment" if experiment else "release compression")
    if experiment:
        exp.add_argument("--eta", type=float, default=None, help=_eta_help())
        exp.add_argument("--m1-g", dest="m1_g", type=float, default=None, help="lower mass, g")
        exp.add_argument("--m2-g", dest="m2_g", type=float, default=None, help="upper mass, g")
    if release:
        _add_release_arguments(exp)
    if not experiment:
        return
    exp.add_argument("--liftoff", choices=LIFTOFF_CRITERIA, default=None,
                     help="lift-off criterion: contact-force (default) or spring-only (the paper's wording)")
    exp.add_argument("--g", dest="g", type=float, default=None, help="gravity, m/s^2 (default 9.81)")


def _add_release_arguments(group: Any) -> None:
    """``--compression-mm`` or ``--folding-ratio``: how far the bellow is compressed."""
    how = group.add_mutually_exclusive_group()
    how.add_argument("--compression-mm", dest="compression_mm", type=float, default=None,
                     help="release compression u_max, mm")
    how.add_argument("--folding-ratio", dest="folding_ratio", type=float, default=None,
                     help="release folding ratio R_F = (90 deg - theta_Mf)/90 deg")


def design_from_args(args: argparse.Namespace) -> TMPDesign:
    """The design: the preset's, overridden by every design flag given."""
    overrides: dict[str, Any] = {dest: getattr(args, dest) for _, dest, _, _ in _DESIGN_FLAGS
                                 if getattr(args, dest, None) is not None}
    if getattr(args, "crease_law", None) is not None:
        overrides["crease_law"] = args.crease_law
    return preset_design(args.preset, **overrides)


def jumper_from_args(args: argparse.Namespace) -> Jumper:
    """The jumper: the preset's experiment, overridden by the experiment flags."""
    keys = ("eta", "m1_g", "m2_g", "compression_mm", "folding_ratio", "liftoff", "g")
    overrides = {k: getattr(args, k) for k in keys if getattr(args, k, None) is not None}
    return preset_jumper(args.preset, design=design_from_args(args), **overrides)


def compression_from_args(args: argparse.Namespace, design: TMPDesign) -> float:
    """The compression range end for curves: the flag, else the preset's, else R_F = 0.75, m."""
    if getattr(args, "compression_mm", None) is not None or getattr(args, "folding_ratio", None) is not None:
        return compression_from(design, compression_mm=args.compression_mm, folding_ratio=args.folding_ratio)
    exp = preset_experiment(args.preset)
    if "compression_mm" in exp:
        return compression_from(design, compression_mm=exp["compression_mm"])
    return compression_from(design, folding_ratio=exp.get("folding_ratio", 0.75))
