"""The one list of the native FMUs' variables, units, types and log categories.

Everything the FMI 2 and FMI 3 ``modelDescription.xml`` files and the C value-reference header
of each model say is generated from this module at build time by
``tmpjump.fmubuild.native_codegen``; nothing of it is kept by hand anywhere else. The interface
(names, causalities, units) is the one of ARCHITECTURE.md ("FMU interface").

Conventions of the table:

* ``start="preset"`` takes the start value from the ``nonlinear`` preset
  (``tmpjump.presets.preset_jumper("nonlinear").to_dict()``), ``start="preset:u_max"`` the
  preset's value of another name; ``start=None`` with ``initial="calculated"`` means the FMU
  computes the value.
* ``min``/``max`` are the validity limits of MODEL.md ("Limits") that a fixed bound can express;
  open intervals (``0 < alpha < 90 deg``) and relations (``u_max < N d sin theta_M0``) are
  checked by the C physics at the end of initialisation, with a message naming the parameter.
* ``models`` lists the FMUs that have the variable; a name may appear once per model (``u`` is
  an input of the force element and an output of the jumper).
* ``depends`` are the names an output or a derivative depends on (ModelStructure); ``()``
  means none (a discrete output).
* Value references are the positions in each model's list (``time`` is 0); the C field of a
  variable is its name with ``der(x)`` written ``der_x``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

SPRING = "TMPSpringDamper"
JUMPER = "TMPJumper"
BOTH = (SPRING, JUMPER)
HALF_PI = 0.5 * math.pi


@dataclass(frozen=True)
class Variable:
    """One model variable of the native FMUs (see the module docstring for the conventions)."""

    name: str
    causality: str  # independent, parameter, calculatedParameter, input, output, local
    variability: str  # fixed, tunable, discrete, continuous
    type: str  # Real, Integer, Boolean, Enumeration
    description: str
    models: tuple[str, ...]
    unit: str | None = None
    display_unit: str | None = None
    start: float | str | None = None
    initial: str | None = None
    min: float | None = None
    max: float | None = None
    derivative_of: str | None = None
    state: bool = False
    nominal: float | None = None
    declared_type: str | None = None
    event_indicator: bool = False
    depends: tuple[str, ...] | None = None
    extra: dict = field(default_factory=dict)

    @property
    def c_name(self) -> str:
        """The C struct field holding the value."""
        if self.name.startswith("der(") and self.name.endswith(")"):
            return "der_" + self.name[4:-1]
        return self.name


# Units: name -> (base-unit exponents, display units {name: factor}); DisplayUnit = factor * Unit.
UNITS: dict[str, tuple[dict[str, int], dict[str, float]]] = {
    "s": ({"s": 1}, {}),
    "m": ({"m": 1}, {"mm": 1e3}),
    "m/s": ({"m": 1, "s": -1}, {"mm/s": 1e3}),
    "m/s2": ({"m": 1, "s": -2}, {}),
    "rad": ({"rad": 1}, {"deg": 180.0 / math.pi}),
    "kg": ({"kg": 1}, {"g": 1e3}),
    "N": ({"kg": 1, "m": 1, "s": -2}, {}),
    "N/m": ({"kg": 1, "s": -2}, {}),
    "N.s/m": ({"kg": 1, "s": -1}, {}),
    "N/rad": ({"kg": 1, "m": 1, "s": -2, "rad": -1}, {}),
    "J": ({"kg": 1, "m": 2, "s": -2}, {}),
}

# Enumeration types: name -> (description, [(item, value, description)]).
ENUMERATIONS: dict[str, tuple[str, list[tuple[str, int, str]]]] = {
    "CreaseLaw": ("Crease moment law (MODEL.md, Crease law)", [
        ("secant", 0, "M = k(theta) (theta - theta0), as printed"),
        ("tangent", 1, "M = integral of k from theta0 (Liu-Paulino reading)"),
    ]),
    "LiftoffCriterion": ("When the lower mass leaves the ground", [
        ("contact_force", 0, "the ground reaction (spring plus damper) falls to zero"),
        ("spring_only", 1, "the spring's pull alone exceeds m1 g (the paper's wording)"),
    ]),
}

# Log categories of setDebugLogging; status messages (Warning, Discard, Error) are always sent.
LOG_CATEGORIES: list[tuple[str, str]] = [
    ("logEvents", "mode switches: lift-off, landing, apexes, initialisation results"),
    ("logStatusWarning", "warnings"),
    ("logStatusDiscard", "discarded steps and rejected inputs (Co-Simulation)"),
    ("logStatusError", "errors: invalid parameters, fold limits, illegal call sequences"),
    ("logCalls", "every FMI function call with its arguments"),
]

MODELS: dict[str, dict] = {
    SPRING: dict(
        description="TMP origami bellow as a nonlinear spring-damper force element (MODEL.md eq. 1, 12-13)",
        stop_time=1.0, step_size=1e-3,
    ),
    JUMPER: dict(
        description="Two-mass TMP origami jumper with ground contact: release, flight and landing (MODEL.md eqs. 10-15)",
        stop_time=1.0, step_size=1e-3,
    ),
}

_STATES = ("y1", "v1", "y2", "v2")

VARIABLES: list[Variable] = [
    Variable("time", "independent", "continuous", "Real", "Simulation time", BOTH, unit="s"),
    # -- design parameters (MODEL.md "Design parameters") ----------------------------------
    Variable("N", "parameter", "fixed", "Integer", "Number of unit cells", BOTH, start="preset", min=1),
    Variable("alpha", "parameter", "fixed", "Real", "Sub-fold angle (0 < alpha < 90 deg)", BOTH,
             unit="rad", display_unit="deg", start="preset", min=0.0, max=HALF_PI),
    Variable("c", "parameter", "fixed", "Real", "Crease length c (> 0)", BOTH,
             unit="m", display_unit="mm", start="preset", min=0.0),
    Variable("d", "parameter", "fixed", "Real", "Crease length d, the unit-cell height scale (> 0)", BOTH,
             unit="m", display_unit="mm", start="preset", min=0.0),
    Variable("l", "parameter", "fixed", "Real", "Crease length l (> 0)", BOTH,
             unit="m", display_unit="mm", start="preset", min=0.0),
    Variable("m", "parameter", "fixed", "Real", "Crease length m (> 0)", BOTH,
             unit="m", display_unit="mm", start="preset", min=0.0),
    Variable("kM_hat", "parameter", "fixed", "Real", "Main-fold torsional stiffness per unit length (> 0)", BOTH,
             unit="N/rad", start="preset", min=0.0),
    Variable("kS_hat", "parameter", "fixed", "Real", "Sub-fold torsional stiffness per unit length (> 0)", BOTH,
             unit="N/rad", start="preset", min=0.0),
    Variable("theta_M0", "parameter", "fixed", "Real", "Resting main-fold angle (0 < theta_M0 < 90 deg)", BOTH,
             unit="rad", display_unit="deg", start="preset", min=0.0, max=HALF_PI),
    Variable("theta_1", "parameter", "fixed", "Real", "Lower bound of the linear crease range (0 < theta_1 < theta_2)",
             BOTH, unit="rad", display_unit="deg", start="preset", min=0.0, max=HALF_PI),
    Variable("theta_2", "parameter", "fixed", "Real", "Upper bound of the linear crease range (theta_1 < theta_2 < 90 deg)",
             BOTH, unit="rad", display_unit="deg", start="preset", min=0.0, max=HALF_PI),
    Variable("main_fold_coefficient", "parameter", "fixed", "Real", "Coefficient A_M of the main-fold term of eq. 1 (> 0)",
             BOTH, start="preset", min=0.0),
    Variable("crease_law", "parameter", "fixed", "Enumeration", "Crease moment law", BOTH,
             start="preset", declared_type="CreaseLaw"),
    # -- experiment parameters (MODEL.md "Jump dynamics", "Damping from eta") -----------------
    Variable("eta", "parameter", "fixed", "Real", "Efficiency ratio E_release/E_compress (0 < eta <= 1), sets the damping",
             BOTH, start="preset", min=0.0, max=1.0),
    Variable("m1", "parameter", "fixed", "Real", "Lower end mass (> 0)", BOTH,
             unit="kg", display_unit="g", start="preset", min=0.0),
    Variable("m2", "parameter", "fixed", "Real", "Upper end mass (> 0)", BOTH,
             unit="kg", display_unit="g", start="preset", min=0.0),
    Variable("u_max", "parameter", "fixed", "Real",
             "Compression of the equivalent linear spring and the damping (0 < u_max < N d sin theta_M0)", BOTH,
             unit="m", display_unit="mm", start="preset", min=0.0),
    Variable("u0", "parameter", "fixed", "Real", "Initial compression, at rest on the ground (inside the reachable range)",
             (JUMPER,), unit="m", display_unit="mm", start="preset:u_max"),
    Variable("g", "parameter", "fixed", "Real", "Gravitational acceleration (> 0)", (JUMPER,),
             unit="m/s2", start="preset", min=0.0),
    Variable("liftoff", "parameter", "fixed", "Enumeration", "Lift-off criterion", (JUMPER,),
             start="preset", declared_type="LiftoffCriterion"),
    # -- calculated parameters ------------------------------------------------------------------
    Variable("H0", "calculatedParameter", "fixed", "Real", "Resting height N d sin(theta_M0)", BOTH,
             unit="m", display_unit="mm", initial="calculated"),
    Variable("k_eq", "calculatedParameter", "fixed", "Real", "Equivalent linear stiffness F(u_max)/u_max", BOTH,
             unit="N/m", initial="calculated"),
    Variable("C", "calculatedParameter", "fixed", "Real", "Damping coefficient between the masses (eqs. 12-13)", BOTH,
             unit="N.s/m", initial="calculated"),
    # -- TMPSpringDamper: inputs and outputs ----------------------------------------------------
    Variable("u", "input", "continuous", "Real", "Compression of the bellow (> 0 shortens it)", (SPRING,),
             unit="m", display_unit="mm", start=0.0),
    Variable("u_dot", "input", "continuous", "Real", "Compression rate", (SPRING,),
             unit="m/s", display_unit="mm/s", start=0.0),
    Variable("F", "output", "continuous", "Real", "Force F_spring + F_damper, positive pushing the ends apart",
             (SPRING,), unit="N", initial="calculated", depends=("u", "u_dot")),
    Variable("F_spring", "output", "continuous", "Real", "Spring force F(u) of eq. 1", (SPRING,),
             unit="N", initial="calculated", depends=("u",)),
    Variable("F_damper", "output", "continuous", "Real", "Damper force C u_dot", (SPRING,),
             unit="N", initial="calculated", depends=("u_dot",)),
    Variable("theta_M", "output", "continuous", "Real", "Main-fold angle", (SPRING,),
             unit="rad", display_unit="deg", initial="calculated", min=0.0, max=HALF_PI, depends=("u",)),
    Variable("folding_ratio", "output", "continuous", "Real", "Folding ratio (90 deg - theta_M)/90 deg (eq. 7)",
             (SPRING,), initial="calculated", min=0.0, max=1.0, depends=("u",)),
    Variable("energy", "output", "continuous", "Real", "Stored energy U(u), the integral of F_spring from 0 to u",
             (SPRING,), unit="J", initial="calculated", depends=("u",)),
    # -- TMPJumper: input, states, outputs ------------------------------------------------------
    Variable("F_ext", "input", "continuous", "Real", "External force on the upper mass, positive downward", (JUMPER,),
             unit="N", start=0.0),
    Variable("y1", "output", "continuous", "Real", "Height of the lower mass (ground at 0)", (JUMPER,),
             unit="m", display_unit="mm", initial="calculated", state=True, depends=("y1",)),
    Variable("v1", "output", "continuous", "Real", "Velocity of the lower mass", (JUMPER,),
             unit="m/s", initial="calculated", state=True, depends=("v1",)),
    Variable("y2", "output", "continuous", "Real", "Height of the upper mass", (JUMPER,),
             unit="m", display_unit="mm", initial="calculated", state=True, depends=("y2",)),
    Variable("v2", "output", "continuous", "Real", "Velocity of the upper mass", (JUMPER,),
             unit="m/s", initial="calculated", state=True, depends=("v2",)),
    Variable("der(y1)", "local", "continuous", "Real", "Derivative of y1", (JUMPER,),
             unit="m/s", initial="calculated", derivative_of="y1", depends=("v1",)),
    Variable("der(v1)", "local", "continuous", "Real", "Derivative of v1", (JUMPER,),
             unit="m/s2", initial="calculated", derivative_of="v1", depends=_STATES),
    Variable("der(y2)", "local", "continuous", "Real", "Derivative of y2", (JUMPER,),
             unit="m/s", initial="calculated", derivative_of="y2", depends=("v2",)),
    Variable("der(v2)", "local", "continuous", "Real", "Derivative of v2", (JUMPER,),
             unit="m/s2", initial="calculated", derivative_of="v2", depends=_STATES + ("F_ext",)),
    Variable("u", "output", "continuous", "Real", "Compression of the bellow H0 - (y2 - y1)", (JUMPER,),
             unit="m", display_unit="mm", initial="calculated", depends=("y1", "y2")),
    Variable("F_spring", "output", "continuous", "Real", "Spring force F(u), positive pushing the masses apart",
             (JUMPER,), unit="N", initial="calculated", depends=("y1", "y2")),
    Variable("F_damper", "output", "continuous", "Real", "Damper force on the upper mass, -C (v2 - v1)", (JUMPER,),
             unit="N", initial="calculated", depends=("v1", "v2")),
    Variable("R_ground", "output", "continuous", "Real", "Ground reaction on the lower mass (0 in flight)", (JUMPER,),
             unit="N", initial="calculated", depends=_STATES),
    Variable("airborne", "output", "discrete", "Boolean", "The lower mass is off the ground", (JUMPER,),
             initial="calculated", depends=()),
    Variable("airtime", "output", "discrete", "Real", "Airtime of the last completed flight (0 before the first landing)",
             (JUMPER,), unit="s", initial="calculated", depends=()),
    Variable("clearance", "output", "continuous", "Real", "Highest y1 of the current or last flight", (JUMPER,),
             unit="m", display_unit="mm", initial="calculated", depends=("y1",)),
    Variable("t_liftoff", "output", "discrete", "Real", "Time of the last lift-off", (JUMPER,),
             unit="s", initial="calculated", depends=()),
    Variable("t_landing", "output", "discrete", "Real", "Time of the last landing", (JUMPER,),
             unit="s", initial="calculated", depends=()),
    Variable("jumps", "output", "discrete", "Integer", "Number of lift-offs so far", (JUMPER,),
             initial="calculated", min=0, depends=()),
    # -- event indicators of the jumper (FMI 3 lists them in ModelStructure) --------------------
    Variable("liftoff_indicator", "local", "continuous", "Real",
             "Lift-off event indicator: the ground reaction (or m1 g + F) on the ground", (JUMPER,),
             unit="N", initial="calculated", event_indicator=True, depends=_STATES),
    Variable("landing_indicator", "local", "continuous", "Real", "Landing event indicator: y1 in flight", (JUMPER,),
             unit="m", initial="calculated", event_indicator=True, depends=("y1",)),
    Variable("apex_indicator", "local", "continuous", "Real",
             "Apex event indicator: v1 (plus 1e-9 m/s) in flight, for the clearance", (JUMPER,),
             unit="m/s", initial="calculated", event_indicator=True, depends=("v1",)),
    Variable("stretch_indicator", "local", "continuous", "Real",
             "Fold-limit event indicator: distance of u from full stretch (theta_M = 90 deg)", (JUMPER,),
             unit="m", initial="calculated", event_indicator=True, depends=("y1", "y2")),
    Variable("fold_indicator", "local", "continuous", "Real",
             "Fold-limit event indicator: distance of u from full folding (theta_M = 0 deg)", (JUMPER,),
             unit="m", initial="calculated", event_indicator=True, depends=("y1", "y2")),
]


def model_variables(model: str) -> list[Variable]:
    """The variables of one model, in value-reference order."""
    if model not in MODELS:
        raise KeyError(f"unknown model {model!r}: one of {', '.join(MODELS)}")
    return [v for v in VARIABLES if model in v.models]
