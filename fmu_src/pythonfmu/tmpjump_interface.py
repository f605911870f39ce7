"""The FMI interface of the pythonfmu FMUs, declared once (ARCHITECTURE.md, "FMU interface").

Every variable of TMPSpringDamper and TMPJumper is one :class:`Var` row: name, type, causality,
variability, initial, SI unit, display unit, min/max and description. The slave classes register
their pythonfmu variables from these rows, and the builder
(``tmpjump.fmubuild.python_fmus``) renders the units, bounds and model structure of
``modelDescription.xml`` from the same rows, so nothing is written down twice.

Start values are the ``nonlinear`` preset of :mod:`tmpjump.presets`; min/max are the validity
limits of MODEL.md ("Limits"). Open bounds (``0 < alpha < 90 deg``) are written as the closed FMI
``min``/``max`` of the interval; the model itself rejects the end points with a logged error.
This module is pure data: it imports nothing from pythonfmu.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Union

from tmpjump.design import CREASE_LAWS
from tmpjump.presets import preset_jumper

Number = Union[int, float, bool]

PARAMETER = "parameter"
CALCULATED_PARAMETER = "calculatedParameter"
INPUT = "input"
OUTPUT = "output"


@dataclass(frozen=True)
class Unit:
    """An SI unit of FMI 2 ``UnitDefinitions``: exponents of the SI base units, display units.

    Parameters
    ----------
    name : str
        Unit name as written in ``unit="..."``.
    base : dict
        Exponents of kg, m, s, rad (the FMI ``BaseUnit`` attributes).
    display : dict
        Display unit name -> factor, with display value = factor * SI value (FMI 2, 2.2.2).
    """

    name: str
    base: tuple[tuple[str, int], ...]
    display: tuple[tuple[str, float], ...] = ()


UNITS: dict[str, Unit] = {u.name: u for u in (
    Unit("m", (("m", 1),), (("mm", 1e3),)),
    Unit("m/s", (("m", 1), ("s", -1)), (("mm/s", 1e3),)),
    Unit("m/s2", (("m", 1), ("s", -2))),
    Unit("s", (("s", 1),), (("ms", 1e3),)),
    Unit("kg", (("kg", 1),), (("g", 1e3),)),
    Unit("rad", (("rad", 1),), (("deg", 180.0 / math.pi),)),
    Unit("N", (("kg", 1), ("m", 1), ("s", -2))),
    Unit("N/m", (("kg", 1), ("s", -2))),
    Unit("N.s/m", (("kg", 1), ("s", -1))),
    Unit("J", (("kg", 1), ("m", 2), ("s", -2))),
    # Crease stiffness per unit crease length: (N m/rad) / m.
    Unit("N/rad", (("kg", 1), ("m", 1), ("s", -2), ("rad", -1))),
)}


@dataclass(frozen=True)
class Var:
    """One FMI scalar variable.

    Parameters
    ----------
    name : str
        Variable name (ARCHITECTURE.md).
    causality : str
        ``parameter``, ``calculatedParameter``, ``input`` or ``output``.
    description : str
        What it is, with its allowed range.
    type : str
        ``Real``, ``Integer`` or ``Boolean``.
    unit, display_unit : str, optional
        SI unit (a key of :data:`UNITS`) and its preferred display unit.
    min, max : number, optional
        Validity limits (FMI ``min``/``max``).
    start : number, optional
        Start value of parameters and inputs (SI).
    variability : str
        ``fixed`` (parameters), ``continuous`` or ``discrete``.
    depends_on : tuple of str, optional
        For outputs: the inputs it depends on directly (ModelStructure/Outputs ``dependencies``);
        empty when it depends on the internal state only.
    """

    name: str
    causality: str
    description: str
    type: str = "Real"
    unit: Optional[str] = None
    display_unit: Optional[str] = None
    min: Optional[Number] = None
    max: Optional[Number] = None
    start: Optional[Number] = None
    variability: str = "continuous"
    depends_on: tuple[str, ...] = ()

    @property
    def initial(self) -> Optional[str]:
        """FMI ``initial``: exact for parameters, calculated for what the model computes, none for inputs."""
        if self.causality == PARAMETER:
            return "exact"
        if self.causality in (CALCULATED_PARAMETER, OUTPUT):
            return "calculated"
        return None


_PRESET = preset_jumper("nonlinear").to_dict()
HALF_PI = 0.5 * math.pi


def _length(name: str, what: str) -> Var:
    return Var(name, PARAMETER, f"{what}, > 0", unit="m", display_unit="mm", min=0.0,
               start=_PRESET[name], variability="fixed")


def _angle(name: str, what: str) -> Var:
    return Var(name, PARAMETER, f"{what}, 0 < {name} < 90 deg", unit="rad", display_unit="deg",
               min=0.0, max=HALF_PI, start=_PRESET[name], variability="fixed")


DESIGN_PARAMETERS: tuple[Var, ...] = (
    Var("N", PARAMETER, "Number of unit cells of the bellow, >= 1", type="Integer", min=1,
        start=_PRESET["N"], variability="fixed"),
    _angle("alpha", "Sub-fold angle alpha"),
    _length("c", "Crease length c"),
    _length("d", "Crease length d (unit-cell height)"),
    _length("l", "Crease length l"),
    _length("m", "Crease length m"),
    Var("kM_hat", PARAMETER, "Torsional stiffness of the main folds per unit crease length, > 0",
        unit="N/rad", min=0.0, start=_PRESET["kM_hat"], variability="fixed"),
    Var("kS_hat", PARAMETER, "Torsional stiffness of the sub-folds per unit crease length, > 0",
        unit="N/rad", min=0.0, start=_PRESET["kS_hat"], variability="fixed"),
    _angle("theta_M0", "Resting main-fold angle theta_M0"),
    _angle("theta_1", "Lower bound theta_1 of the linear crease range (theta_1 < theta_2)"),
    _angle("theta_2", "Upper bound theta_2 of the linear crease range (theta_1 < theta_2)"),
    Var("main_fold_coefficient", PARAMETER, "Coefficient A_M of the main-fold term of eq. 1 (printed: 32), > 0",
        min=0.0, start=_PRESET["main_fold_coefficient"], variability="fixed"),
    Var("crease_law", PARAMETER,
        "Crease moment law: 0 = secant, M = k(theta) (theta - theta0) (as printed); "
        "1 = tangent, M = integral of k from theta0 to theta",
        type="Integer", min=0, max=len(CREASE_LAWS) - 1,
        start=CREASE_LAWS.index(_PRESET["crease_law"]), variability="fixed"),
    Var("eta", PARAMETER, "Efficiency ratio E_release/E_compress, 0 < eta <= 1 (sets the damping C)",
        min=0.0, max=1.0, start=_PRESET["eta"], variability="fixed"),
    Var("m1", PARAMETER, "Lower end mass m1, > 0", unit="kg", display_unit="g", min=0.0,
        start=_PRESET["m1"], variability="fixed"),
    Var("m2", PARAMETER, "Upper end mass m2, > 0", unit="kg", display_unit="g", min=0.0,
        start=_PRESET["m2"], variability="fixed"),
    Var("u_max", PARAMETER,
        "Release compression u_max, which defines k_eq = F(u_max)/u_max; 0 < u_max < N d sin(theta_M0)",
        unit="m", display_unit="mm", min=0.0, start=_PRESET["u_max"], variability="fixed"),
)

CALCULATED_PARAMETERS: tuple[Var, ...] = (
    Var("H0", CALCULATED_PARAMETER, "Resting height of the bellow, N d sin(theta_M0)", unit="m",
        display_unit="mm", variability="fixed"),
    Var("k_eq", CALCULATED_PARAMETER, "Stiffness of the equivalent linear spring, F(u_max)/u_max",
        unit="N/m", variability="fixed"),
    Var("C", CALCULATED_PARAMETER, "Viscous damping coefficient between the end masses (eqs. 12-13)",
        unit="N.s/m", variability="fixed"),
)

SPRING_DAMPER_VARIABLES: tuple[Var, ...] = DESIGN_PARAMETERS + CALCULATED_PARAMETERS + (
    Var("u", INPUT, "Compression of the bellow from its resting height (> 0 shortens it); "
        "reachable range -N d (1 - sin theta_M0) < u < N d sin theta_M0",
        unit="m", display_unit="mm", start=0.0),
    Var("u_dot", INPUT, "Compression rate du/dt", unit="m/s", display_unit="mm/s", start=0.0),
    Var("F", OUTPUT, "Bellow force F_spring + F_damper, positive when it pushes the two ends apart",
        unit="N", depends_on=("u", "u_dot")),
    Var("F_spring", OUTPUT, "Spring part F(u) of the bellow force (eq. 1)", unit="N", depends_on=("u",)),
    Var("F_damper", OUTPUT, "Damper part C u_dot of the bellow force", unit="N", depends_on=("u_dot",)),
    Var("theta_M", OUTPUT, "Main-fold angle theta_M(u) (eq. 2)", unit="rad", display_unit="deg",
        min=0.0, max=HALF_PI, depends_on=("u",)),
    Var("folding_ratio", OUTPUT, "Folding ratio (90 deg - theta_M)/90 deg (eq. 7)", min=0.0, max=1.0,
        depends_on=("u",)),
    Var("energy", OUTPUT, "Energy stored in the bellow, integral of F_spring from 0 to u", unit="J",
        depends_on=("u",)),
)

JUMPER_VARIABLES: tuple[Var, ...] = DESIGN_PARAMETERS + (
    Var("u0", PARAMETER, "Compression at the start time (at rest on the ground); follows u_max "
        "unless set; inside the reachable range", unit="m", display_unit="mm", start=_PRESET["u_max"],
        variability="fixed"),
    Var("g", PARAMETER, "Gravitational acceleration, > 0", unit="m/s2", min=0.0, start=_PRESET["g"],
        variability="fixed"),
) + CALCULATED_PARAMETERS + (
    Var("F_ext", INPUT, "External force on the upper mass m2, positive downward (compresses the bellow); "
        "held constant over each communication step", unit="N", start=0.0),
    Var("y1", OUTPUT, "Height of the lower mass m1 above the ground (0 while on the ground)", unit="m",
        display_unit="mm"),
    Var("v1", OUTPUT, "Velocity of the lower mass m1, upward positive", unit="m/s", display_unit="mm/s"),
    Var("y2", OUTPUT, "Height of the upper mass m2", unit="m", display_unit="mm"),
    Var("v2", OUTPUT, "Velocity of the upper mass m2, upward positive", unit="m/s", display_unit="mm/s"),
    Var("u", OUTPUT, "Compression H0 - (y2 - y1)", unit="m", display_unit="mm"),
    Var("F_spring", OUTPUT, "Spring force F(u) of the bellow, positive pushing the masses apart", unit="N"),
    Var("F_damper", OUTPUT, "Damper force C u_dot = -C (v2 - v1)", unit="N"),
    Var("R_ground", OUTPUT, "Ground reaction on m1, m1 g + F_spring + F_damper on the ground, 0 in flight",
        unit="N"),
    Var("airborne", OUTPUT, "True while the lower mass m1 is off the ground", type="Boolean",
        variability="discrete"),
    Var("airtime", OUTPUT, "Airtime of the last completed flight, landing minus lift-off time "
        "(0 before the first landing)", unit="s", display_unit="ms", min=0.0, variability="discrete"),
    Var("clearance", OUTPUT, "Highest y1 of the current flight, or of the last one while on the ground "
        "(0 before the first lift-off)", unit="m", display_unit="mm", min=0.0),
    Var("t_liftoff", OUTPUT, "Time of the latest lift-off (0 before the first)", unit="s",
        variability="discrete"),
    Var("t_landing", OUTPUT, "Time of the latest landing (0 before the first)", unit="s",
        variability="discrete"),
    Var("jumps", OUTPUT, "Number of lift-offs so far", type="Integer", min=0, variability="discrete"),
)

VARIABLES: dict[str, tuple[Var, ...]] = {
    "TMPSpringDamper": SPRING_DAMPER_VARIABLES,
    "TMPJumper": JUMPER_VARIABLES,
}
"""The interface of each FMU by model identifier, in value-reference order (vr = position)."""

DEFAULT_EXPERIMENTS: dict[str, dict[str, float]] = {
    # The release jump of the nonlinear preset lands at 0.6085 s and lifts off again (a small hop) at
    # 0.658 s: stopping at 0.63 s shows exactly one jump.
    "TMPJumper": dict(start_time=0.0, stop_time=0.63, step_size=1e-3),
    "TMPSpringDamper": dict(start_time=0.0, stop_time=1.0, step_size=1e-3),
}

MODEL_DESCRIPTIONS: dict[str, str] = {
    "TMPSpringDamper": "TMP origami bellow (Sadeghi et al.) as a nonlinear spring-damper force element: "
                       "F(u, u_dot) = F_spring(u) + C u_dot",
    "TMPJumper": "Two-mass TMP origami jumping robot (Sadeghi et al.) with ground contact: lift-off and "
                 "landing located inside doStep by an adaptive DOP853 integrator",
}
