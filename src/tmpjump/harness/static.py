"""Static checks: fmpy's validator, ``fmutool -check``, the interface of docs/ARCHITECTURE.md, and the
FMI 3 terminals and icons (:mod:`tmpjump.harness.terminal_files`).

The expected interface below is docs/ARCHITECTURE.md ("FMU interface") written as data: every
variable's name, causality and SI dimension. Units are compared by their base-unit exponents
(the FMU's ``UnitDefinitions``), so ``N.s/m`` and ``kg/s`` are the same unit, while a
millimetre where a metre is expected is caught by the unit's ``factor``.
"""

from __future__ import annotations

import math
import re
import subprocess
from dataclasses import dataclass
from xml.etree import ElementTree

from fmpy.validation import validate_fmu

from tmpjump.model.design import CREASE_LAWS
from tmpjump.model.presets import preset_jumper
from tmpjump.paths import environment_tool

from tmpjump.fmi import interface as fmu_interface
from tmpjump.fmi.terminals import claimed_causalities
from tmpjump.harness import terminal_files
from tmpjump.harness.checks import Check, at_most
from tmpjump.harness.fmus import FMUInfo, crease_law_value, parameter_values

GROUP = "static"

# SI dimensions as exponents of (kg, m, s, rad); None = dimensionless, no unit required.
Dim = tuple[int, int, int, int]
LENGTH: Dim = (0, 1, 0, 0)
VELOCITY: Dim = (0, 1, -1, 0)
ACCELERATION: Dim = (0, 1, -2, 0)
TIME: Dim = (0, 0, 1, 0)
MASS: Dim = (1, 0, 0, 0)
ANGLE: Dim = (0, 0, 0, 1)
FORCE: Dim = (1, 1, -2, 0)
STIFFNESS: Dim = (1, 0, -2, 0)
DAMPING: Dim = (1, 0, -1, 0)
ENERGY: Dim = (1, 2, -2, 0)
# Crease stiffness per unit length, (N m/rad)/m: N/rad, or N if the radian is left out.
CREASE_STIFFNESS: tuple[Dim, ...] = ((1, 1, -2, -1), (1, 1, -2, 0))


@dataclass(frozen=True)
class Expected:
    """One variable of docs/ARCHITECTURE.md: name, causality, type family and dimension(s)."""

    name: str
    causality: str
    kind: str = "Real"  # Real, Integer, Boolean, or Enum (an Enumeration, or an Integer 0/1 in pythonfmu)
    dims: tuple[Dim, ...] | None = None


def _p(name: str, dim: Dim | tuple[Dim, ...] | None = None, kind: str = "Real") -> Expected:
    dims = dim if dim is None or isinstance(dim[0], tuple) else (dim,)
    return Expected(name, "parameter", kind, dims)


COMMON: tuple[Expected, ...] = (
    _p("N", kind="Integer"), _p("alpha", ANGLE), _p("c", LENGTH), _p("d", LENGTH), _p("l", LENGTH),
    _p("m", LENGTH), _p("kM_hat", CREASE_STIFFNESS), _p("kS_hat", CREASE_STIFFNESS), _p("theta_M0", ANGLE),
    _p("theta_1", ANGLE), _p("theta_2", ANGLE), _p("main_fold_coefficient"), _p("crease_law", kind="Enum"),
    _p("eta"), _p("m1", MASS), _p("m2", MASS), _p("u_max", LENGTH),
    Expected("H0", "calculatedParameter", dims=(LENGTH,)),
    Expected("k_eq", "calculatedParameter", dims=(STIFFNESS,)),
    Expected("C", "calculatedParameter", dims=(DAMPING,)),
)

EXPECTED: dict[str, tuple[Expected, ...]] = {
    "TMPSpringDamper": COMMON + (
        Expected("u", "input", dims=(LENGTH,)), Expected("u_dot", "input", dims=(VELOCITY,)),
        Expected("F", "output", dims=(FORCE,)), Expected("F_spring", "output", dims=(FORCE,)),
        Expected("F_damper", "output", dims=(FORCE,)), Expected("theta_M", "output", dims=(ANGLE,)),
        Expected("folding_ratio", "output"), Expected("energy", "output", dims=(ENERGY,)),
    ),
    "TMPJumper": COMMON + (
        _p("u0", LENGTH), _p("g", ACCELERATION),
        Expected("F_ext", "input", dims=(FORCE,)),
        Expected("y1", "output", dims=(LENGTH,)), Expected("v1", "output", dims=(VELOCITY,)),
        Expected("y2", "output", dims=(LENGTH,)), Expected("v2", "output", dims=(VELOCITY,)),
        Expected("u", "output", dims=(LENGTH,)), Expected("F_spring", "output", dims=(FORCE,)),
        Expected("F_damper", "output", dims=(FORCE,)), Expected("R_ground", "output", dims=(FORCE,)),
        Expected("airborne", "output", kind="Boolean"), Expected("airtime", "output", dims=(TIME,)),
        Expected("clearance", "output", dims=(LENGTH,)), Expected("t_liftoff", "output", dims=(TIME,)),
        Expected("t_landing", "output", dims=(TIME,)), Expected("jumps", "output", kind="Integer"),
        # the launch (first flight) and the best flight so far (docs/ARCHITECTURE.md, wave 2)
        Expected("launch_airtime", "output", dims=(TIME,)), Expected("launch_clearance", "output", dims=(LENGTH,)),
        Expected("launch_t_liftoff", "output", dims=(TIME,)), Expected("launch_t_landing", "output", dims=(TIME,)),
        Expected("best_airtime", "output", dims=(TIME,)), Expected("best_clearance", "output", dims=(LENGTH,)),
    ),
}

JUMPER_STATES: tuple[str, ...] = ("y1", "v1", "y2", "v2")

_KIND_TYPES = {
    "Real": {"Real", "Float64"},
    "Integer": {"Integer", "Int32", "Int64", "UInt32", "UInt64", "Int16", "Int8"},
    "Boolean": {"Boolean"},
    "Enum": {"Enumeration", "Integer", "Int32", "Int64"},
}

START_VALUE_TOLERANCE = 1e-12
"""Relative deviation allowed between a parameter's start value and the nonlinear preset (the XML
writes doubles with enough digits to round-trip, so only the last bit may differ)."""


def fmpy_validation(info: FMUInfo) -> Check:
    """fmpy.validation.validate_fmu: the number of problems it reports."""
    try:
        problems = validate_fmu(str(info.path))
    except Exception as exc:  # noqa: BLE001 - a crash of the validator is a finding, not a harness error
        return Check(info.label, GROUP, "fmpy validate_fmu: problems", math.nan, 0, detail=f"validator failed: {exc}")
    return at_most(info.label, GROUP, "fmpy validate_fmu: problems", len(problems), 0,
                   detail="; ".join(problems[:5]) + (" ..." if len(problems) > 5 else ""))


def fmutool_check(info: FMUInfo) -> Check:
    """``fmutool -input FMU -check`` (fmu-manipulation-toolbox): the number of errors it reports."""
    command = environment_tool("fmutool")  # this interpreter's, even when its environment is not activated
    name = "fmutool -check: errors"
    if command is None:
        return Check(info.label, GROUP, name, math.nan, 0, detail="fmutool is not installed "
                     "(pip install fmu-manipulation-toolbox)")
    proc = subprocess.run([*command, "-input", str(info.path), "-check"], capture_output=True, text=True, timeout=300)
    text = proc.stdout + proc.stderr
    errors = [line.split("|", 1)[-1].strip() for line in text.splitlines() if line.startswith("ERROR")]
    total = re.search(r"-check: (\d+) error", text)
    count = int(total.group(1)) if total else len(errors)
    if proc.returncode != 0 and count == 0:
        count, errors = 1, [f"exit status {proc.returncode}"]
    return at_most(info.label, GROUP, name, count, 0, detail="; ".join(errors[:5]))


def _dimension(info: FMUInfo, unit_name: str | None) -> tuple[Dim, float] | None:
    """(exponents of kg, m, s, rad; factor) of a unit from the FMU's UnitDefinitions."""
    if unit_name is None:
        return None
    for unit in info.description.unitDefinitions:
        if unit.name == unit_name and unit.baseUnit is not None:
            b = unit.baseUnit
            if any(getattr(b, k, 0) for k in ("A", "K", "mol", "cd")):
                return ((99, 99, 99, 99), b.factor)  # a dimension this model never uses
            return ((b.kg, b.m, b.s, b.rad), b.factor)
    return None


def interface_problems(info: FMUInfo) -> list[str]:
    """Every difference between the FMU's variables and docs/ARCHITECTURE.md (names, causality, types, units)."""
    problems: list[str] = []
    for exp in EXPECTED[info.model]:
        var = info.variables.get(exp.name)
        if var is None:
            problems.append(f"{exp.name}: missing")
            continue
        if var.causality != exp.causality:
            problems.append(f"{exp.name}: causality {var.causality}, expected {exp.causality}")
        if var.type not in _KIND_TYPES[exp.kind]:
            problems.append(f"{exp.name}: type {var.type}, expected {exp.kind}")
        if exp.dims is not None:
            unit = var.unit or (var.declaredType.unit if var.declaredType is not None else None)
            dim = _dimension(info, unit)
            if unit is None:
                problems.append(f"{exp.name}: no unit")
            elif dim is None:
                problems.append(f"{exp.name}: unit {unit!r} has no BaseUnit in UnitDefinitions")
            elif dim[0] not in exp.dims or not math.isclose(dim[1], 1.0):
                problems.append(f"{exp.name}: unit {unit!r} is not SI {exp.dims[0]} (kg, m, s, rad)")
    if "ME" in info.interfaces and info.model == "TMPJumper":
        states = [d.variable.derivative.name for d in info.description.derivatives
                  if d.variable.derivative is not None]
        if tuple(states) != JUMPER_STATES:
            problems.append(f"ME states {states}, expected {list(JUMPER_STATES)}")
        if info.description.numberOfEventIndicators < 2:
            problems.append(f"ME: {info.description.numberOfEventIndicators} event indicators, expected "
                            ">= 2 (lift-off and landing)")
    return problems


def interface_check(info: FMUInfo) -> Check:
    problems = interface_problems(info)
    return at_most(info.label, GROUP, "interface vs docs/ARCHITECTURE.md: mismatches", len(problems), 0,
                   detail="; ".join(problems[:8]) + (" ..." if len(problems) > 8 else ""))


def start_value_deviations(info: FMUInfo) -> dict[str, float]:
    """Relative deviation of each parameter's start value (modelDescription.xml) from the nonlinear preset."""
    expected = parameter_values(info, preset_jumper("nonlinear"))
    out: dict[str, float] = {}
    for name, value in expected.items():
        var = info.variables[name]
        if var.start is None:
            out[name] = math.inf
            continue
        start = var.start
        if name == "crease_law" and isinstance(start, str) and not start.lstrip("-").isdigit():
            start = crease_law_value(info, start) if start in CREASE_LAWS else math.nan
        try:
            actual = float(start)
        except (TypeError, ValueError):
            out[name] = math.inf
            continue
        out[name] = abs(actual - value) / max(abs(value), 1e-300) if value != 0 else abs(actual)
    return out


def start_values_check(info: FMUInfo) -> Check:
    dev = start_value_deviations(info)
    worst = max(dev, key=lambda k: dev[k]) if dev else ""
    bad = [f"{k} (rel. deviation {v:.3g})" for k, v in dev.items() if not v <= START_VALUE_TOLERANCE]
    return at_most(info.label, GROUP, "start values vs nonlinear preset: max rel. deviation",
                   dev.get(worst, math.nan), START_VALUE_TOLERANCE,
                   detail=("differs: " + ", ".join(bad)) if bad else f"{len(dev)} parameters")


def directional_derivative_check(info: FMUInfo) -> list[Check]:
    """Native ME FMUs must declare providesDirectionalDerivative(s) (docs/ARCHITECTURE.md)."""
    if "ME" not in info.interfaces:
        return []
    # Read the XML itself: fmpy 0.3 maps only the FMI 2 spelling (providesDirectionalDerivative);
    # FMI 3 spells it providesDirectionalDerivatives.
    root = ElementTree.parse(info.unzipdir / "modelDescription.xml").getroot()
    me = root.find("ModelExchange")
    attribute = "providesDirectionalDerivatives" if info.fmi_major >= 3 else "providesDirectionalDerivative"
    provides = me is not None and me.get(attribute, "false") == "true"
    return [at_most(info.label, GROUP, "ME provides directional derivatives (0 = yes)", 0 if provides else 1, 0,
                    detail=f"{attribute}=\"{'true' if provides else 'false'}\"")]


def _joined(problems: list[str], first: int = 5) -> str:
    return "; ".join(problems[:first]) + (" ..." if len(problems) > first else "")


def terminals_checks(info: FMUInfo) -> list[Check]:
    """FMI 3: terminalsAndIcons.xml against fmpy's XSD, and its members and pictures against the FMU;
    FMI 2: ``model.png`` is a PNG. Every FMU of ours has the file; the claimed causalities are the
    interface table's (:func:`tmpjump.fmi.terminals.claimed_causalities`)."""
    if info.fmi_major < 3:
        problems = terminal_files.fmi2_icon_problems(info.unzipdir)
        return [at_most(info.label, GROUP, "model.png icon: problems", len(problems), 0, detail=_joined(problems))]
    causalities = {name: str(v.causality) for name, v in info.variables.items()}
    claimed = claimed_causalities(info.model) if info.model in fmu_interface.MODELS else None
    schema, content = terminal_files.terminals_and_icons_problems(
        info.unzipdir, str(info.description.fmiVersion), causalities, claimed)
    return [at_most(info.label, GROUP, "terminalsAndIcons.xml vs fmi3TerminalsAndIcons.xsd: errors", len(schema), 0,
                    detail=_joined(schema)),
            at_most(info.label, GROUP, "terminal members and icons vs the FMU: mismatches", len(content), 0,
                    detail=_joined(content))]


def static_checks(info: FMUInfo) -> list[Check]:
    """All static checks of one FMU."""
    return [fmpy_validation(info), fmutool_check(info), interface_check(info), start_values_check(info),
            *directional_derivative_check(info), *terminals_checks(info)]
