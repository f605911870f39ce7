"""The interface of the pythonfmu FMUs: the shared table :mod:`tmpjump.fmi.interface`, as pythonfmu sees it.

Nothing is declared here: every row comes from :mod:`tmpjump.fmi.interface`, the one table of
every tmpjump FMU (the native ones are generated from it too). This adapter only maps the rows
to what pythonfmu 0.7 (FMI 2 Co-Simulation) can express:

* the Model Exchange rows (``time``, ``der(...)``, the event indicators) are left out;
* an Enumeration parameter (``crease_law``, ``liftoff``) becomes an Integer with ``min``/``max``
  the item values and the item list appended to its description
  (``crease_law``: 0 = secant, 1 = tangent; ``liftoff``: 0 = contact_force, 1 = spring_only);
* the ModelStructure dependencies of an output keep only the inputs (a Co-Simulation FMU
  declares no states).

Everything else (descriptions, units, display units, bounds, start values, DefaultExperiment,
model descriptions) is the shared row as it is. The slave classes register their pythonfmu
variables from :data:`VARIABLES`, and the builder (``tmpjump.fmi.python_fmus``) renders the
units, bounds and model structure of ``modelDescription.xml`` from the same rows. This module
imports nothing from pythonfmu.
"""

from __future__ import annotations

from dataclasses import dataclass

from tmpjump.fmi import interface as shared
from tmpjump.fmi.interface import ENUMERATIONS, Enumeration, Number

PARAMETER = "parameter"
CALCULATED_PARAMETER = "calculatedParameter"
INPUT = "input"
OUTPUT = "output"

UNITS = shared.UNITS
"""The unit definitions (:class:`tmpjump.fmi.interface.Unit` by name)."""


@dataclass(frozen=True)
class Var:
    """One FMI 2 scalar variable of a pythonfmu FMU (a row of :mod:`tmpjump.fmi.interface`, mapped).

    Parameters
    ----------
    name, causality, description, variability, unit, display_unit, min, max, start
        As in the shared row; an Enumeration's ``min``/``max`` are its item values and its
        description ends with the item list.
    type : str
        ``Real``, ``Integer`` or ``Boolean`` (an Enumeration is an Integer here).
    initial : str, optional
        FMI ``initial``: exact for parameters, calculated for what the model computes, none for inputs.
    depends_on : tuple of str
        For outputs: the inputs it depends on directly (ModelStructure/Outputs ``dependencies``);
        empty when it depends on the internal state only.
    enumeration : Enumeration, optional
        The enumeration an Integer stands for (maps the value to tmpjump's choice).
    """

    name: str
    causality: str
    description: str
    type: str
    variability: str
    initial: str | None = None
    unit: str | None = None
    display_unit: str | None = None
    min: Number | None = None
    max: Number | None = None
    start: Number | None = None
    depends_on: tuple[str, ...] = ()
    enumeration: Enumeration | None = None


def _var(row: shared.Variable, inputs: set[str]) -> Var:
    description, kind, low, high, enumeration = row.description, row.type, row.min, row.max, None
    if row.type == "Enumeration":
        enumeration = ENUMERATIONS[str(row.declared_type)]
        values = [item.value for item in enumeration.items]
        description = f"{row.description}: {enumeration.integer_description}"
        kind, low, high = "Integer", min(values), max(values)
    if row.causality not in (PARAMETER, CALCULATED_PARAMETER, INPUT, OUTPUT):
        raise ValueError(f"{row.name}: causality {row.causality!r} has no pythonfmu counterpart")
    return Var(row.name, row.causality, description, kind, row.variability, initial=row.fmi_initial,
               unit=row.unit, display_unit=row.display_unit, min=low, max=high, start=shared.start_value(row),
               depends_on=tuple(d for d in row.depends or () if d in inputs), enumeration=enumeration)


def pythonfmu_variables(model: str) -> tuple[Var, ...]:
    """The variables of one pythonfmu FMU in value-reference order (vr = position)."""
    rows = [row for row in shared.model_variables(model) if not row.me_only]
    inputs = {row.name for row in rows if row.causality == INPUT}
    return tuple(_var(row, inputs) for row in rows)


VARIABLES: dict[str, tuple[Var, ...]] = {model: pythonfmu_variables(model) for model in shared.MODELS}
"""The interface of each FMU by model identifier, in value-reference order (vr = position)."""

DEFAULT_EXPERIMENTS: dict[str, dict[str, float]] = {
    model: dict(start_time=info.start_time, stop_time=info.stop_time, step_size=info.step_size,
                tolerance=info.tolerance)
    for model, info in shared.MODELS.items()}
"""Keyword arguments of ``pythonfmu.DefaultExperiment`` by model."""

MODEL_DESCRIPTIONS: dict[str, str] = {model: info.description for model, info in shared.MODELS.items()}
