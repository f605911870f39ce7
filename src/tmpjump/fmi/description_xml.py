"""The one writer of the FMUs' model descriptions: attribute text, numbers, and the FMI 2 sections.

Both builders write their ``modelDescription.xml`` with these functions: the native one
(:mod:`tmpjump.fmi.native_codegen`, FMI 2 and FMI 3) and the pythonfmu one
(:mod:`tmpjump.fmi.python_fmus`, FMI 2, which reads pythonfmu's file only for what pythonfmu decides:
its CoSimulation capabilities and log categories). So the two kinds of FMU spell a number, a unit
or a ScalarVariable the same way, and the text is deterministic (no time stamps, fixed attribute
order: the order of the keyword arguments).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any
from xml.sax.saxutils import quoteattr

from tmpjump.fmi import interface


def number(x: float) -> str:
    """A float as the shortest text that reads back to the same double (integral values without ``.0``).

    Raises
    ------
    ValueError
        For NaN or an infinity, which an FMI attribute cannot hold.
    """
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"non-finite number {x!r} in a model description")
    if x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def attrs(**kw: Any) -> str:
    """``key="value"`` pairs in argument order; None is left out, bools are ``true``/``false``,
    floats :func:`number`; a trailing ``_`` of a key is dropped (for Python keywords)."""
    parts = []
    for key, value in kw.items():
        if value is None:
            continue
        if isinstance(value, bool):
            value = "true" if value else "false"
        elif isinstance(value, float):
            value = number(value)
        parts.append(f"{key.rstrip('_')}={quoteattr(str(value))}")
    return " ".join(parts)


def tag(element: str, /, **kw: Any) -> str:
    """A self-closing element: ``<element a="1"/>``, or ``<element/>`` without attributes."""
    body = attrs(**kw)
    return f"<{element} {body}/>" if body else f"<{element}/>"


def start_text(kind: str, value: Any) -> str | None:
    """A start value as FMI writes it for a variable of type ``kind`` (Real, Integer, Boolean, Enumeration)."""
    if value is None:
        return None
    if kind == "Boolean":
        return "true" if value else "false"
    if kind in ("Integer", "Enumeration"):
        return str(int(value))
    return number(value)


def bound_text(kind: str, value: Any) -> str | None:
    """A min or max attribute of a variable of type ``kind``."""
    if value is None:
        return None
    return str(int(value)) if kind in ("Integer", "Enumeration") else number(value)


def unit_definitions(variables: Iterable[Any]) -> list[str]:
    """``UnitDefinitions`` of the units ``variables`` use, each with the display units they use
    (:func:`tmpjump.fmi.interface.used_units`); the same text in FMI 2 and FMI 3."""
    lines = ["  <UnitDefinitions>"]
    for unit, displays in interface.used_units(variables):
        lines.append(f"    <Unit {attrs(name=unit.name)}>")
        lines.append(f"      {tag('BaseUnit', **{k: str(e) for k, e in unit.base})}")
        lines += [f"      {tag('DisplayUnit', name=d, factor=float(f))}" for d, f in displays]
        lines.append("    </Unit>")
    lines.append("  </UnitDefinitions>")
    return lines


def log_categories(categories: Iterable[tuple[str, str | None]]) -> list[str]:
    """``LogCategories`` of (name, description) pairs."""
    return ["  <LogCategories>", *[f"    {tag('Category', name=n, description=d)}" for n, d in categories],
            "  </LogCategories>"]


def default_experiment(info: interface.ModelInfo) -> str:
    """The model's ``DefaultExperiment`` element."""
    return "  " + tag("DefaultExperiment", startTime=float(info.start_time), stopTime=float(info.stop_time),
                      tolerance=float(info.tolerance), stepSize=float(info.step_size))


def scalar_variable_fmi2(index: int, head: dict[str, Any], kind: str, typed: dict[str, Any]) -> list[str]:
    """One FMI 2 ``ScalarVariable`` (preceded by a comment with its 1-based ``index``).

    ``head``: the ScalarVariable's attributes (name, valueReference, description, causality,
    variability, initial); ``kind``: Real, Integer, Boolean or Enumeration; ``typed``: the type
    element's attributes in FMI order.
    """
    return [f"    <!-- index {index} -->", f"    <ScalarVariable {attrs(**head)}>",
            f"      {tag(kind, **typed)}", "    </ScalarVariable>"]


def model_structure_fmi2(outputs: list[tuple[int, str | None]], derivatives: list[tuple[int, str | None]],
                         initial: list[int]) -> list[str]:
    """FMI 2 ``ModelStructure``: (index, dependencies or None) of outputs and derivatives, the
    indices of the initial unknowns (in index order, as the standard requires)."""
    lines = ["  <ModelStructure>"]
    for name, unknowns in (("Outputs", outputs), ("Derivatives", derivatives)):
        if unknowns:
            lines.append(f"    <{name}>")
            lines += [f"      {tag('Unknown', index=str(i), dependencies=d)}" for i, d in unknowns]
            lines.append(f"    </{name}>")
    if initial:
        lines.append("    <InitialUnknowns>")
        lines += [f"      {tag('Unknown', index=str(i))}" for i in sorted(initial)]
        lines.append("    </InitialUnknowns>")
    lines.append("  </ModelStructure>")
    return lines
