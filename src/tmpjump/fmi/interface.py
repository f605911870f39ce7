"""The one table of the FMU interface: every variable of every tmpjump FMU, native and pythonfmu.

ARCHITECTURE.md asks for "the same names in every FMU" and for the model description to be
generated "from one table". This module is that table: names, types, causality, variability,
initial, SI units with their display units, min/max, start values, descriptions, the
ModelStructure dependencies, the log categories, the enumerations, and per model its description
and DefaultExperiment. It is pure data plus small helpers and imports only :mod:`tmpjump.model.design`
(at import time) and :mod:`tmpjump.model.presets` (for the start values, when asked), so it can be used
by the builders, by the pythonfmu slaves at run time (a pythonfmu FMU carries the whole tmpjump
package) and by anyone who wants to know an FMU's interface without opening one.

Who reads it

* ``tmpjump.fmi.native_codegen`` writes from it the FMI 2 and FMI 3 ``modelDescription.xml``
  of the native FMUs and their C header ``<Model>_variables.h`` (value references, values struct,
  variable table).
* ``fmu_src/pythonfmu/tmpjump_interface.py`` maps it to what pythonfmu can express; the slaves
  register their variables from that, and ``tmpjump.fmi.python_fmus`` completes pythonfmu's
  ``modelDescription.xml`` from the same rows.

Where the two kinds of FMU legitimately differ (everything else is identical, and
``tests/test_fmu_interface.py`` checks it on the built FMUs)

* Enumerations: ``crease_law`` and ``liftoff`` are Enumerations in the native FMUs; pythonfmu
  0.7 has no enumeration variables, so there they are Integers with ``min``/``max`` the item
  values and the item list appended to the description (``crease_law``: 0 = secant, 1 = tangent).
* Model Exchange only: ``time`` (the independent variable; FMI 3 lists it, FMI 2 leaves it out
  because the FMI Library rejects it), the derivatives ``der(y1)`` ... and the event indicators
  exist only in the native FMUs (:attr:`Variable.me_only`). The states ``y1, v1, y2, v2`` are
  outputs in both; the pythonfmu FMU (Co-Simulation only) declares only the input dependencies
  of its outputs, the native one also the state dependencies.
* Value references: the position in the model's list here; the native FMUs count ``time`` as 0,
  the pythonfmu FMUs start at 0 with the first row they have. Names, not value references, are
  the interface.

The DefaultExperiment is the same for both kinds: the pythonfmu slaves ignore the tolerance in
``setupExperiment`` but integrate with the reference solver's fixed ``rtol = 1e-10``, which is the
value declared.

Conventions of the rows

* ``start="preset"`` takes the start value from the ``nonlinear`` preset
  (``tmpjump.model.presets.preset_jumper("nonlinear").to_dict()``), ``start="preset:u_max"`` the
  preset's value of another name; :func:`start_value` resolves both (an Enumeration's to the value
  of its item). ``start=None`` with ``initial="calculated"`` means the FMU computes the value.
* ``min``/``max`` of parameters and inputs are the physical bounds of :mod:`tmpjump.model.bounds`
  (the same table validates the design classes and the CLI; the rows here are filled from it);
  relations (``u_max < N d sin theta_M0``) are checked by the model at the end of
  initialisation, with a message naming the parameter. Outputs keep the ranges of MODEL.md.
* ``models`` lists the FMUs that have the variable; a name may appear once per model (``u`` is
  an input of the force element and an output of the jumper).
* ``depends`` are the names an output, a derivative or an event indicator depends on
  (ModelStructure); ``()`` means none (a discrete output).
* The C field of a variable is its name with ``der(x)`` written ``der_x`` (:attr:`Variable.c_name`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Union

from tmpjump.model.bounds import PARAMETER_BOUNDS
from tmpjump.model.design import CREASE_LAWS, LIFTOFF_CRITERIA

SPRING = "TMPSpringDamper"
JUMPER = "TMPJumper"
BOTH = (SPRING, JUMPER)
HALF_PI = 0.5 * math.pi

Number = Union[int, float, bool]


@dataclass(frozen=True)
class Variable:
    """One model variable (see the module docstring for the conventions).

    Parameters
    ----------
    name : str
        The FMI name (ARCHITECTURE.md, "FMU interface").
    causality : str
        ``independent``, ``parameter``, ``calculatedParameter``, ``input``, ``output`` or ``local``.
    variability : str
        ``fixed``, ``tunable``, ``discrete`` or ``continuous``.
    type : str
        ``Real``, ``Integer``, ``Boolean`` or ``Enumeration``.
    description : str
        What it is, with its allowed range; the same text in every FMU.
    models : tuple of str
        The models that have the variable.
    unit, display_unit : str, optional
        SI unit (a key of :data:`UNITS`) and its preferred display unit.
    start : number or str, optional
        A number, ``"preset"`` or ``"preset:<name>"`` (SI).
    initial : str, optional
        ``calculated`` for what the model computes (parameters are ``exact``, inputs have none).
    min, max : number, optional
        Validity limits (SI).
    derivative_of : str, optional
        For ``der(x)``: the state ``x``.
    state : bool
        A continuous state of Model Exchange.
    nominal : float, optional
        FMI ``nominal`` of a Real.
    declared_type : str, optional
        The :data:`ENUMERATIONS` type of an Enumeration.
    event_indicator : bool
        An event indicator of Model Exchange.
    depends : tuple of str, optional
        ModelStructure dependencies (None: not listed, i.e. on everything).
    """

    name: str
    causality: str
    variability: str
    type: str
    description: str
    models: tuple[str, ...]
    unit: str | None = None
    display_unit: str | None = None
    start: Number | str | None = None
    initial: str | None = None
    min: float | None = None
    max: float | None = None
    derivative_of: str | None = None
    state: bool = False
    nominal: float | None = None
    declared_type: str | None = None
    event_indicator: bool = False
    depends: tuple[str, ...] | None = None

    @property
    def c_name(self) -> str:
        """The C struct field holding the value (``der(x)`` -> ``der_x``)."""
        if self.name.startswith("der(") and self.name.endswith(")"):
            return "der_" + self.name[4:-1]
        return self.name

    @property
    def me_only(self) -> bool:
        """True for what only Model Exchange has: time, derivatives, event indicators."""
        return self.causality == "independent" or self.derivative_of is not None or self.event_indicator

    @property
    def fmi_initial(self) -> str | None:
        """The FMI ``initial`` attribute (None where FMI forbids one: inputs in FMI 2, independent)."""
        if self.causality in ("independent", "input"):
            return None
        if self.causality == "parameter":
            return "exact"
        return self.initial


@dataclass(frozen=True)
class Unit:
    """An SI unit of ``UnitDefinitions``.

    Parameters
    ----------
    name : str
        Unit name as written in ``unit="..."``.
    base : tuple of (str, int)
        Exponents of the SI base units (the FMI ``BaseUnit`` attributes kg, m, s, rad).
    display : tuple of (str, float)
        Display units: name and factor, with display value = factor * SI value (FMI 2, 2.2.2).
    """

    name: str
    base: tuple[tuple[str, int], ...]
    display: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class EnumerationItem:
    """One item: its FMI name and value, a description, and tmpjump's spelling of the choice."""

    name: str
    value: int
    description: str
    choice: str


@dataclass(frozen=True)
class Enumeration:
    """An enumeration type of the native FMUs (an Integer with these values in pythonfmu)."""

    name: str
    description: str
    items: tuple[EnumerationItem, ...]

    def value_of(self, choice: str) -> int:
        """The item value of tmpjump's ``choice`` (``"contact-force"`` -> 0)."""
        for item in self.items:
            if item.choice == choice:
                return item.value
        raise KeyError(f"{self.name} has no item for {choice!r}")

    def choice_of(self, value: Any) -> str | None:
        """tmpjump's spelling of the item with ``value``, or None if there is none."""
        for item in self.items:
            if not isinstance(value, bool) and value == item.value:
                return item.choice
        return None

    @property
    def allowed(self) -> str:
        """The allowed values in words, for error messages: ``"0 (secant) or 1 (tangent)"``."""
        words = [f"{item.value} ({item.name})" for item in self.items]
        return ", ".join(words[:-1]) + " or " + words[-1] if len(words) > 1 else words[0]

    @property
    def integer_description(self) -> str:
        """The item list as text, for an FMU that has to write the enumeration as an Integer."""
        return "; ".join(f"{item.value} = {item.name}, {item.description}" for item in self.items)


@dataclass(frozen=True)
class ModelInfo:
    """What a model's ``fmiModelDescription`` says about itself and its DefaultExperiment (s)."""

    description: str
    start_time: float
    stop_time: float
    step_size: float
    tolerance: float


UNITS: dict[str, Unit] = {u.name: u for u in (
    Unit("s", (("s", 1),), (("ms", 1e3),)),
    Unit("m", (("m", 1),), (("mm", 1e3),)),
    Unit("m/s", (("m", 1), ("s", -1)), (("mm/s", 1e3),)),
    Unit("m/s2", (("m", 1), ("s", -2))),
    Unit("rad", (("rad", 1),), (("deg", 180.0 / math.pi),)),
    Unit("kg", (("kg", 1),), (("g", 1e3),)),
    Unit("N", (("kg", 1), ("m", 1), ("s", -2))),
    Unit("N/m", (("kg", 1), ("s", -2))),
    Unit("N.s/m", (("kg", 1), ("s", -1))),
    # crease stiffness per unit crease length: (N m/rad) / m
    Unit("N/rad", (("kg", 1), ("m", 1), ("s", -2), ("rad", -1))),
    Unit("J", (("kg", 1), ("m", 2), ("s", -2))),
)}

ENUMERATIONS: dict[str, Enumeration] = {e.name: e for e in (
    Enumeration("CreaseLaw", "Crease moment law (MODEL.md, Crease law)", (
        EnumerationItem("secant", 0, "M = k(theta) (theta - theta0), as printed", "secant"),
        EnumerationItem("tangent", 1, "M = integral of k from theta0 (Liu-Paulino reading)", "tangent"),
    )),
    Enumeration("LiftoffCriterion", "When the lower mass leaves the ground", (
        EnumerationItem("contact_force", 0, "the ground reaction (spring plus damper) falls to zero",
                        "contact-force"),
        EnumerationItem("spring_only", 1, "the spring's pull alone exceeds m1 g (the paper's wording)",
                        "spring-only"),
    )),
)}

ENUMERATION_CHOICES: dict[str, tuple[str, ...]] = {"CreaseLaw": CREASE_LAWS, "LiftoffCriterion": LIFTOFF_CRITERIA}
"""tmpjump's choices of each enumeration, in item-value order (:func:`table_problems` checks it)."""

LOG_CATEGORIES: list[tuple[str, str]] = [
    ("logEvents", "mode switches: lift-off, landing, apexes, initialisation results"),
    ("logStatusWarning", "warnings"),
    ("logStatusDiscard", "discarded steps and rejected inputs (Co-Simulation)"),
    ("logStatusError", "errors: invalid parameters, fold limits, illegal call sequences"),
    ("logCalls", "every FMI function call with its arguments"),
]
"""Log categories of the native FMUs' setDebugLogging (pythonfmu writes its own fixed set)."""

MODELS: dict[str, ModelInfo] = {
    SPRING: ModelInfo(
        description="TMP origami bellow (Sadeghi et al.) as a nonlinear spring-damper force element: "
                    "F(u, u_dot) = F_spring(u) + C u_dot (MODEL.md eqs. 1, 12-13). Drive the inputs u "
                    "(compression, m) and u_dot from the master: they start at 0, where the force is 0",
        start_time=0.0, stop_time=1.0, step_size=1e-3, tolerance=1e-10),
    # The release jump of the nonlinear preset lands at 0.6085 s and lifts off again (a small hop)
    # at 0.658 s: stopping at 0.63 s shows exactly one jump.
    JUMPER: ModelInfo(
        description="Two-mass TMP origami jumping robot (Sadeghi et al.) with ground contact: release, "
                    "flight and landing (MODEL.md eqs. 10-15); in Co-Simulation an adaptive integrator "
                    "locates lift-off and landing inside doStep. The release jump: launch_airtime, "
                    "launch_clearance (the first flight); later hops: airtime, clearance, jumps",
        # stepSize: importers that run Model Exchange with explicit Euler at the DefaultExperiment
        # stepSize (fmusim, the FMU Compliance Checker, OMSimulator, PyFMI) need h <= 2.3e-4 s for
        # the start values (measured with fmpy's Euler; 1e-3 s ends at a fold limit at 0.04 s);
        # 1e-4 s runs with 0.6 % airtime error. Co-Simulation accuracy does not depend on it.
        start_time=0.0, stop_time=0.63, step_size=1e-4, tolerance=1e-10),
}

_STATES = ("y1", "v1", "y2", "v2")


def _length(name: str, description: str, models: tuple[str, ...] = BOTH) -> Variable:
    return Variable(name, "parameter", "fixed", "Real", description, models,
                    unit="m", display_unit="mm", start="preset", min=0.0)


def _angle(name: str, description: str) -> Variable:
    return Variable(name, "parameter", "fixed", "Real", description, BOTH,
                    unit="rad", display_unit="deg", start="preset", min=0.0, max=HALF_PI)


VARIABLES: list[Variable] = [
    Variable("time", "independent", "continuous", "Real", "Simulation time", BOTH, unit="s"),
    # -- design parameters (MODEL.md "Design parameters") ----------------------------------------
    Variable("N", "parameter", "fixed", "Integer", "Number of unit cells of the bellow (>= 1)", BOTH,
             start="preset", min=1),
    _angle("alpha", "Sub-fold angle alpha (0 < alpha < 90 deg)"),
    _length("c", "Crease length c (> 0)"),
    _length("d", "Crease length d, the unit-cell height scale (> 0)"),
    _length("l", "Crease length l (> 0)"),
    _length("m", "Crease length m (> 0)"),
    Variable("kM_hat", "parameter", "fixed", "Real",
             "Torsional stiffness of the main folds per unit crease length (> 0)", BOTH,
             unit="N/rad", start="preset", min=0.0),
    Variable("kS_hat", "parameter", "fixed", "Real",
             "Torsional stiffness of the sub-folds per unit crease length (> 0)", BOTH,
             unit="N/rad", start="preset", min=0.0),
    _angle("theta_M0", "Resting main-fold angle theta_M0 (0 < theta_M0 < 90 deg)"),
    _angle("theta_1", "Lower bound theta_1 of the linear crease range (0 < theta_1 < theta_2)"),
    _angle("theta_2", "Upper bound theta_2 of the linear crease range (theta_1 < theta_2 < 90 deg)"),
    Variable("main_fold_coefficient", "parameter", "fixed", "Real",
             "Coefficient A_M of the main-fold term of eq. 1 (printed: 32; > 0)", BOTH, start="preset", min=0.0),
    Variable("crease_law", "parameter", "fixed", "Enumeration", "Crease moment law", BOTH,
             start="preset", declared_type="CreaseLaw"),
    # -- experiment parameters (MODEL.md "Jump dynamics", "Damping from eta") ------------------
    Variable("eta", "parameter", "fixed", "Real",
             "Efficiency ratio E_release/E_compress (0 < eta <= 1), sets the damping C", BOTH,
             start="preset", min=0.0, max=1.0),
    Variable("m1", "parameter", "fixed", "Real", "Lower end mass m1 (> 0)", BOTH,
             unit="kg", display_unit="g", start="preset", min=0.0),
    Variable("m2", "parameter", "fixed", "Real", "Upper end mass m2 (> 0)", BOTH,
             unit="kg", display_unit="g", start="preset", min=0.0),
    _length("u_max", "Release compression u_max, which defines k_eq = F(u_max)/u_max and the damping "
                     "(0 < u_max < N d sin theta_M0)"),
    Variable("u0", "parameter", "fixed", "Real",
             "Initial compression, at rest on the ground at the start time (inside the reachable range)",
             (JUMPER,), unit="m", display_unit="mm", start="preset:u_max"),
    Variable("g", "parameter", "fixed", "Real", "Gravitational acceleration (> 0)", (JUMPER,),
             unit="m/s2", start="preset", min=0.0),
    Variable("liftoff", "parameter", "fixed", "Enumeration", "Lift-off criterion", (JUMPER,),
             start="preset", declared_type="LiftoffCriterion"),
    # -- calculated parameters -----------------------------------------------------------------
    Variable("H0", "calculatedParameter", "fixed", "Real", "Resting height of the bellow, N d sin(theta_M0)",
             BOTH, unit="m", display_unit="mm", initial="calculated"),
    Variable("k_eq", "calculatedParameter", "fixed", "Real",
             "Stiffness of the equivalent linear spring, F(u_max)/u_max", BOTH, unit="N/m", initial="calculated"),
    Variable("C", "calculatedParameter", "fixed", "Real",
             "Viscous damping coefficient between the end masses (eqs. 12-13)", BOTH,
             unit="N.s/m", initial="calculated"),
    # -- TMPSpringDamper: inputs and outputs ---------------------------------------------------
    Variable("u", "input", "continuous", "Real",
             "Compression of the bellow from its resting height (> 0 shortens it); reachable range "
             "-N d (1 - sin theta_M0) < u < N d sin theta_M0", (SPRING,),
             unit="m", display_unit="mm", start=0.0),
    Variable("u_dot", "input", "continuous", "Real", "Compression rate du/dt", (SPRING,),
             unit="m/s", display_unit="mm/s", start=0.0),
    Variable("F", "output", "continuous", "Real",
             "Bellow force F_spring + F_damper, positive pushing the two ends apart", (SPRING,),
             unit="N", initial="calculated", depends=("u", "u_dot")),
    Variable("F_spring", "output", "continuous", "Real", "Spring part F(u) of the bellow force (eq. 1)",
             (SPRING,), unit="N", initial="calculated", depends=("u",)),
    Variable("F_damper", "output", "continuous", "Real", "Damper part C u_dot of the bellow force", (SPRING,),
             unit="N", initial="calculated", depends=("u_dot",)),
    Variable("theta_M", "output", "continuous", "Real", "Main-fold angle theta_M(u) (eq. 2)", (SPRING,),
             unit="rad", display_unit="deg", initial="calculated", min=0.0, max=HALF_PI, depends=("u",)),
    Variable("folding_ratio", "output", "continuous", "Real", "Folding ratio (90 deg - theta_M)/90 deg (eq. 7)",
             (SPRING,), initial="calculated", min=0.0, max=1.0, depends=("u",)),
    Variable("energy", "output", "continuous", "Real",
             "Energy stored in the bellow U(u), the integral of F_spring from 0 to u", (SPRING,),
             unit="J", initial="calculated", depends=("u",)),
    # -- TMPJumper: input, states, outputs -----------------------------------------------------
    Variable("F_ext", "input", "continuous", "Real",
             "External force on the upper mass m2, positive downward (compresses the bellow)", (JUMPER,),
             unit="N", start=0.0),
    Variable("y1", "output", "continuous", "Real",
             "Height of the lower mass m1 above the ground (0 while on the ground)", (JUMPER,),
             unit="m", display_unit="mm", initial="calculated", state=True, depends=("y1",)),
    Variable("v1", "output", "continuous", "Real", "Velocity of the lower mass m1, upward positive", (JUMPER,),
             unit="m/s", display_unit="mm/s", initial="calculated", state=True, depends=("v1",)),
    Variable("y2", "output", "continuous", "Real", "Height of the upper mass m2", (JUMPER,),
             unit="m", display_unit="mm", initial="calculated", state=True, depends=("y2",)),
    Variable("v2", "output", "continuous", "Real", "Velocity of the upper mass m2, upward positive", (JUMPER,),
             unit="m/s", display_unit="mm/s", initial="calculated", state=True, depends=("v2",)),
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
    Variable("F_spring", "output", "continuous", "Real",
             "Spring part F(u) of the bellow force, positive pushing the masses apart", (JUMPER,),
             unit="N", initial="calculated", depends=("y1", "y2")),
    Variable("F_damper", "output", "continuous", "Real",
             "Damper part of the bellow force, C u_dot = -C (v2 - v1), positive pushing the masses apart",
             (JUMPER,), unit="N", initial="calculated", depends=("v1", "v2")),
    Variable("R_ground", "output", "continuous", "Real",
             "Ground reaction on m1, m1 g + F_spring + F_damper on the ground, 0 in flight", (JUMPER,),
             unit="N", initial="calculated", depends=_STATES),
    Variable("airborne", "output", "discrete", "Boolean", "True while the lower mass m1 is off the ground",
             (JUMPER,), initial="calculated", depends=()),
    Variable("airtime", "output", "discrete", "Real",
             "Airtime of the last completed flight, landing minus lift-off time (0 before the first landing); "
             "for the release jump read launch_airtime",
             (JUMPER,), unit="s", display_unit="ms", initial="calculated", min=0.0, depends=()),
    Variable("clearance", "output", "continuous", "Real",
             "Highest y1 of the current flight, or of the last one while on the ground "
             "(0 before the first lift-off)", (JUMPER,),
             unit="m", display_unit="mm", initial="calculated", min=0.0, depends=("y1",)),
    Variable("t_liftoff", "output", "discrete", "Real", "Time of the latest lift-off (0 before the first)",
             (JUMPER,), unit="s", initial="calculated", depends=()),
    Variable("t_landing", "output", "discrete", "Real", "Time of the latest landing (0 before the first)",
             (JUMPER,), unit="s", initial="calculated", depends=()),
    Variable("jumps", "output", "discrete", "Integer", "Number of lift-offs so far", (JUMPER,),
             initial="calculated", min=0, depends=()),
    # The launch (the first flight) and the best flight: after the release jump the jumper rebounds
    # into small hops, so at the end of a long run the per-flight outputs above describe a hop.
    Variable("launch_airtime", "output", "discrete", "Real",
             "Airtime of the launch, the first flight (the release jump): its landing minus lift-off "
             "time (0 until it lands); keeps its value however long the simulation runs", (JUMPER,),
             unit="s", display_unit="ms", initial="calculated", min=0.0, depends=()),
    Variable("launch_clearance", "output", "continuous", "Real",
             "Highest y1 of the launch, the first flight (the running maximum while it flies; "
             "0 before the first lift-off)", (JUMPER,),
             unit="m", display_unit="mm", initial="calculated", min=0.0, depends=("y1",)),
    Variable("launch_t_liftoff", "output", "discrete", "Real", "Time of the first lift-off (0 before it)",
             (JUMPER,), unit="s", initial="calculated", depends=()),
    Variable("launch_t_landing", "output", "discrete", "Real", "Time of the first landing (0 before it)",
             (JUMPER,), unit="s", initial="calculated", depends=()),
    Variable("best_airtime", "output", "discrete", "Real",
             "Longest airtime of the flights completed so far (0 before the first landing)", (JUMPER,),
             unit="s", display_unit="ms", initial="calculated", min=0.0, depends=()),
    Variable("best_clearance", "output", "continuous", "Real",
             "Highest y1 of all flights so far, the current one included (0 before the first lift-off)",
             (JUMPER,), unit="m", display_unit="mm", initial="calculated", min=0.0, depends=("y1",)),
    # -- event indicators of the jumper (Model Exchange; FMI 3 lists them in ModelStructure) --
    Variable("liftoff_indicator", "local", "continuous", "Real",
             "Lift-off event indicator: the ground reaction (or m1 g + F) on the ground", (JUMPER,),
             unit="N", initial="calculated", event_indicator=True, depends=_STATES),
    Variable("landing_indicator", "local", "continuous", "Real", "Landing event indicator: y1 in flight",
             (JUMPER,), unit="m", initial="calculated", event_indicator=True, depends=("y1",)),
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
"""Every variable of every model, in value-reference order within each model."""


def _with_physical_bounds(v: Variable) -> Variable:
    """A parameter or input row with its min/max from the one bounds table (tmpjump.model.bounds)."""
    bound = PARAMETER_BOUNDS.get(v.name)
    if bound is None or v.causality not in ("parameter", "input"):
        return v
    if v.type == "Integer":
        return dataclasses.replace(v, min=int(bound.min), max=int(bound.max))
    return dataclasses.replace(v, min=bound.min, max=bound.max)


VARIABLES = [_with_physical_bounds(v) for v in VARIABLES]


def model_variables(model: str) -> list[Variable]:
    """The variables of one model, in value-reference order (``time`` first).

    Raises
    ------
    KeyError
        For a name that is not a key of :data:`MODELS`.
    """
    if model not in MODELS:
        raise KeyError(f"unknown model {model!r}: one of {', '.join(MODELS)}")
    return [v for v in VARIABLES if model in v.models]


DEFAULT_PRESET = "nonlinear"
"""The preset whose values are the FMUs' start values."""


@lru_cache(maxsize=8)
def _preset_values(preset: str = DEFAULT_PRESET) -> dict[str, Any]:
    from tmpjump.model.presets import preset_jumper  # only when start values are asked for

    return preset_jumper(preset).to_dict()


def start_value(variable: Variable, preset: str = DEFAULT_PRESET) -> Number | None:
    """The start value of a row in SI: an int for Integer and Enumeration rows, else a float.

    ``"preset"`` and ``"preset:<name>"`` are taken from ``preset`` (default the ``nonlinear``
    preset; another one builds a variant FMU, e.g. a cross-check case); an Enumeration's choice
    becomes the value of its item. None: the variable has no start value.
    """
    start = variable.start
    if isinstance(start, str):
        if not (start == "preset" or start.startswith("preset:")):
            raise ValueError(f"start {start!r} of {variable.name}: a number, 'preset' or 'preset:<name>'")
        value = _preset_values(preset)[start.split(":", 1)[1] if ":" in start else variable.name]
        if variable.type == "Enumeration":
            return ENUMERATIONS[str(variable.declared_type)].value_of(value)
        start = value
    if start is None:
        return None
    if variable.type in ("Integer", "Enumeration"):
        return int(start)
    if variable.type == "Boolean":
        return bool(start)
    return float(start)


def used_units(variables: Iterable[Any]) -> list[tuple[Unit, tuple[tuple[str, float], ...]]]:
    """The units the variables use, by name, each with only the display units they use.

    Both builders write ``UnitDefinitions`` from this list, so the two kinds of FMU define the
    same units with the same display units. ``variables``: rows of this table, or anything with
    ``unit`` and ``display_unit`` attributes (the pythonfmu adapter's rows).
    """
    variables = list(variables)
    out = []
    for name in sorted({v.unit for v in variables if v.unit}):
        unit = UNITS[name]
        displays = tuple((d, f) for d, f in unit.display if any(v.display_unit == d for v in variables))
        out.append((unit, displays))
    return out


def table_problems() -> list[str]:
    """Every inconsistency of the table (an empty list when it is sound); the builders refuse to
    build from a table with problems."""
    problems: list[str] = []
    for model in MODELS:
        rows = model_variables(model)
        names = [v.name for v in rows]
        for name in sorted({n for n in names if names.count(n) > 1}):
            problems.append(f"{model}: {name} appears more than once")
        known = set(names)
        for v in rows:
            if v.unit is not None and v.unit not in UNITS:
                problems.append(f"{model}.{v.name}: unit {v.unit!r} has no definition in UNITS")
            if v.display_unit is not None and (v.unit not in UNITS
                                               or v.display_unit not in dict(UNITS[v.unit].display)):
                problems.append(f"{model}.{v.name}: display unit {v.display_unit!r} is not one of unit {v.unit!r}")
            if (v.type == "Enumeration") != (v.declared_type is not None) or \
                    (v.declared_type is not None and v.declared_type not in ENUMERATIONS):
                problems.append(f"{model}.{v.name}: Enumeration rows need a declared_type of ENUMERATIONS")
            for d in v.depends or ():
                if d not in known:
                    problems.append(f"{model}.{v.name}: depends on {d!r}, which {model} does not have")
            if v.derivative_of is not None and v.derivative_of not in known:
                problems.append(f"{model}.{v.name}: derivative of unknown state {v.derivative_of!r}")
            if v.causality in ("parameter", "input") and v.start is None:
                problems.append(f"{model}.{v.name}: a {v.causality} needs a start value")
    problems += _order_problems()
    for name, enumeration in ENUMERATIONS.items():
        choices = tuple(item.choice for item in sorted(enumeration.items, key=lambda i: i.value))
        values = [item.value for item in enumeration.items]
        if choices != ENUMERATION_CHOICES.get(name) or sorted(values) != list(range(len(values))):
            problems.append(f"enumeration {name}: items {choices} with values {values}, expected "
                            f"{ENUMERATION_CHOICES.get(name)} numbered from 0 (tmpjump.model.design)")
    return problems


def _order_problems() -> list[str]:
    """The parameter rows of each model must follow the one parameter order (the design's and the
    experiment's fields, :data:`tmpjump.model.jumper.PARAMETER_ORDER`); rows the order does not
    know (``u0``) may sit anywhere."""
    from tmpjump.model.jumper import PARAMETER_ORDER  # the slaves at run time never need it

    problems = []
    for model in MODELS:
        rows = [v.name for v in model_variables(model) if v.causality == "parameter" and v.name in PARAMETER_ORDER]
        expected = [name for name in PARAMETER_ORDER if name in rows]
        if rows != expected:
            problems.append(f"{model}: parameters in the order {rows}, expected {expected} "
                            "(tmpjump.model.jumper.PARAMETER_ORDER)")
    return problems
