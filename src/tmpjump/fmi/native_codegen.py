"""Generate the native FMUs' model descriptions and C variable headers from one table.

The table is :mod:`tmpjump.fmi.interface`, the interface of every tmpjump FMU (the pythonfmu
FMUs are made from the same rows). From it this module writes, for each model,

* the FMI 2.0 ``modelDescription.xml`` (ModelExchange and CoSimulation in one file),
* the FMI 3.0 ``modelDescription.xml`` and ``sources/buildDescription.xml``,
* the C header ``<Model>_variables.h``: value references, the struct of all values, the
  variable table the generic FMI glue uses for get/set, bounds and start values, the state,
  derivative and event-indicator lists, the log categories and the instantiation token.

The XML is written with the project's one model-description writer (:mod:`tmpjump.fmi.description_xml`),
which the pythonfmu builder uses too. Start values come from the ``nonlinear`` preset of :mod:`tmpjump.model.presets`
(:func:`tmpjump.fmi.interface.start_value`), so nothing is typed twice. Output is deterministic
(no time stamps): building twice gives identical files.
"""

from __future__ import annotations

import hashlib
import math
import uuid
from dataclasses import dataclass

from tmpjump.fmi import description_xml as xml
from tmpjump.fmi import interface as interface
from tmpjump.fmi import terminals
from tmpjump.errors import TMPJumpError
from tmpjump.fmi.interface import Variable

GENERATION_TOOL = "tmpjump native_codegen"
TOKEN_NAMESPACE = uuid.UUID("5b0f4c1e-7d3a-4a53-9a0e-5d2c7f1b9e64")


def check_table() -> None:
    """Refuse to generate from an inconsistent table.

    Raises
    ------
    TMPJumpError
        Listing :func:`tmpjump.fmi.interface.table_problems` (and
        :func:`tmpjump.fmi.terminals.terminal_problems`), or if the log categories do not
        begin with the five that the C glue indexes by number (fmu_model.h, TMP_LOG_*).
    """
    problems = interface.table_problems()
    if problems:
        raise TMPJumpError("the FMU interface table tmpjump.fmi.interface is inconsistent: " + "; ".join(problems))
    problems = terminals.terminal_problems()
    if problems:
        raise TMPJumpError("the FMI 3 terminals of tmpjump.fmi.terminals do not fit the interface table: "
                           + "; ".join(problems))
    expected = ["logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError", "logCalls"]
    names = [name for name, _ in interface.LOG_CATEGORIES]
    if names[:len(expected)] != expected:
        raise TMPJumpError(f"fmu_interface.LOG_CATEGORIES must begin with {expected} (fmu_model.h relies on it)")


@dataclass(frozen=True)
class ModelTable:
    """One model's variables with their value references, FMI 2 indices and start values."""

    model: str
    variables: list[Variable]
    starts: dict[str, float | None]

    @property
    def info(self) -> interface.ModelInfo:
        """The model's description and DefaultExperiment."""
        return interface.MODELS[self.model]

    @property
    def vr(self) -> dict[str, int]:
        """Value reference by name (the position in the model's list)."""
        return {v.name: i for i, v in enumerate(self.variables)}

    @property
    def fmi2_variables(self) -> list[Variable]:
        """The variables of the FMI 2 description: all but the independent ``time``.

        FMI 2 makes the independent variable optional, and the FMI Library (libcosim's parser)
        rejects one without a start value, which the standard forbids it to have; its value
        reference stays reserved, so the C table is the same for FMI 2 and FMI 3.
        """
        return [v for v in self.variables if v.causality != "independent"]

    @property
    def index(self) -> dict[str, int]:
        """FMI 2 ScalarVariable index (1-based position in the FMI 2 list) by name."""
        return {v.name: i + 1 for i, v in enumerate(self.fmi2_variables)}

    def by_name(self, name: str) -> Variable:
        return self.variables[self.vr[name]]

    @property
    def states(self) -> list[Variable]:
        return [v for v in self.variables if v.state]

    @property
    def derivatives(self) -> list[Variable]:
        """Derivatives in the order of the states."""
        by_state = {v.derivative_of: v for v in self.variables if v.derivative_of}
        return [by_state[s.name] for s in self.states]

    @property
    def event_indicators(self) -> list[Variable]:
        return [v for v in self.variables if v.event_indicator]

    @property
    def token(self) -> str:
        """Instantiation token: a UUID derived from the model's variable list (stable across builds)."""
        text = self.model + "\n" + "\n".join(
            f"{v.name}|{v.causality}|{v.variability}|{v.type}|{self.starts.get(v.name)}" for v in self.variables)
        return "{" + str(uuid.uuid5(TOKEN_NAMESPACE, hashlib.sha256(text.encode()).hexdigest())) + "}"


def model_table(model: str, preset: str = interface.DEFAULT_PRESET) -> ModelTable:
    """The variables of ``model`` with start values resolved from ``preset`` (default: nonlinear)."""
    variables = interface.model_variables(model)
    starts: dict[str, float | None] = {}
    for v in variables:
        start = interface.start_value(v, preset)
        starts[v.name] = None if start is None else float(start)
    return ModelTable(model, variables, starts)


# ---- formatting helpers of the C header ----------------------------------------------------------

def _c_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _display_factor(v: Variable) -> float:
    """display value = factor * SI value, for the error messages of the C glue (1 without a display unit)."""
    if v.unit is None or v.display_unit is None:
        return 1.0
    return dict(interface.UNITS[v.unit].display)[v.display_unit]


def _c_double(x: float | None) -> str:
    if x is None:
        return "0.0"
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    return repr(float(x))


# ---- modelDescription.xml ----------------------------------------------------------------------

def _type_definitions(mt: ModelTable, fmi: int) -> list[str]:
    used = [e for name, e in interface.ENUMERATIONS.items() if any(v.declared_type == name for v in mt.variables)]
    if not used:
        return []
    lines = ["  <TypeDefinitions>"]
    for enumeration in used:
        head = xml.attrs(name=enumeration.name, description=enumeration.description)
        items = [xml.attrs(name=i.name, value=str(i.value), description=i.description) for i in enumeration.items]
        if fmi == 2:
            lines.append(f"    <SimpleType {head}>")
            lines.append("      <Enumeration>")
            lines += [f"        <Item {item}/>" for item in items]
            lines.append("      </Enumeration>")
            lines.append("    </SimpleType>")
        else:
            lines.append(f"    <EnumerationType {head}>")
            lines += [f"      <Item {item}/>" for item in items]
            lines.append("    </EnumerationType>")
    lines.append("  </TypeDefinitions>")
    return lines


def _fmi2_variable(mt: ModelTable, v: Variable) -> list[str]:
    head = dict(name=v.name, valueReference=str(mt.vr[v.name]), description=v.description,
                causality=v.causality, variability=v.variability, initial=v.fmi_initial)
    start = xml.start_text(v.type, mt.starts[v.name])
    if v.type == "Real":
        typed = dict(unit=v.unit, displayUnit=v.display_unit, min=xml.bound_text(v.type, v.min),
                     max=xml.bound_text(v.type, v.max), nominal=None if v.nominal is None else float(v.nominal),
                     start=start, derivative=str(mt.index[v.derivative_of]) if v.derivative_of else None)
    elif v.type == "Integer":
        typed = dict(min=xml.bound_text(v.type, v.min), max=xml.bound_text(v.type, v.max), start=start)
    elif v.type == "Boolean":
        typed = dict(start=start)
    else:
        typed = dict(declaredType=v.declared_type, start=start)
    return xml.scalar_variable_fmi2(mt.index[v.name], head, v.type, typed)


def _has_cs_events(mt: ModelTable) -> bool:
    """Does the FMI 3 Co-Simulation of this model offer event mode, early return and intermediate
    updates at its events (fmu_fmi3.c decides the same from the number of event indicators)?"""
    return bool(mt.event_indicators)


def _fmi3_variable(mt: ModelTable, v: Variable) -> str:
    tag = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "Enumeration": "Enumeration"}[v.type]
    start = xml.start_text(v.type, mt.starts[v.name])
    common = dict(name=v.name, valueReference=str(mt.vr[v.name]), description=v.description,
                  causality=v.causality, variability=v.variability, initial=v.fmi_initial,
                  intermediateUpdate=True if _has_cs_events(mt) and v.causality == "output" else None)
    if v.type == "Real":
        extra = dict(unit=v.unit, displayUnit=v.display_unit, min=xml.bound_text(v.type, v.min),
                     max=xml.bound_text(v.type, v.max), nominal=None if v.nominal is None else float(v.nominal),
                     start=start, derivative=str(mt.vr[v.derivative_of]) if v.derivative_of else None)
    elif v.type == "Integer":
        extra = dict(min=xml.bound_text(v.type, v.min), max=xml.bound_text(v.type, v.max), start=start)
    elif v.type == "Enumeration":
        extra = dict(declaredType=v.declared_type, start=start)
    else:
        extra = dict(start=start)
    return f"    <{tag} {xml.attrs(**common, **extra)}/>"


def _dependencies(mt: ModelTable, v: Variable, key: dict[str, int]) -> str | None:
    if v.depends is None:
        return None
    return " ".join(str(key[name]) for name in v.depends)


def _initial_unknowns(mt: ModelTable) -> list[Variable]:
    """Outputs and states/derivatives computed at initialisation, and calculated parameters."""
    out = []
    for v in mt.variables:
        computed = v.initial in ("calculated", "approx")
        if (v.causality == "output" and computed) or v.causality == "calculatedParameter":
            out.append(v)
        elif (v.state or v.derivative_of) and computed:
            out.append(v)
    return out


def _source_files(model: str) -> list[str]:
    """The C files that make one model's binary (besides the FMI-version glue)."""
    files = ["fmu_instance.c", "tmp_physics.c"]
    if model == "TMPJumper":
        files += ["tmp_ode.c", "tmp_simulate.c", "model_jumper.c"]
    else:
        files += ["model_springdamper.c"]
    return files


def source_files(model: str, fmi: int) -> list[str]:
    """Every C source of an FMU of ``model`` for FMI ``fmi`` (2 or 3), in compile order."""
    return [f"fmu_fmi{fmi}.c"] + _source_files(model)


def model_description_fmi2(mt: ModelTable) -> str:
    """The FMI 2.0 modelDescription.xml of one model (ME and CS)."""
    info = mt.info
    caps = dict(canGetAndSetFMUstate=True, canSerializeFMUstate=True, providesDirectionalDerivative=True)
    sources = ["      <File " + xml.attrs(name=f) + "/>" for f in source_files(mt.model, 2)]
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             "<fmiModelDescription " + xml.attrs(
                 fmiVersion="2.0", modelName=mt.model, guid=mt.token, description=info.description,
                 generationTool=GENERATION_TOOL, variableNamingConvention="structured",
                 numberOfEventIndicators=str(len(mt.event_indicators))) + ">",
             "  <ModelExchange " + xml.attrs(modelIdentifier=mt.model, completedIntegratorStepNotNeeded=True,
                                          **caps) + ">",
             "    <SourceFiles>", *sources, "    </SourceFiles>",
             "  </ModelExchange>",
             "  <CoSimulation " + xml.attrs(modelIdentifier=mt.model, canHandleVariableCommunicationStepSize=True,
                                         canInterpolateInputs=False, maxOutputDerivativeOrder="0", **caps) + ">",
             "    <SourceFiles>", *sources, "    </SourceFiles>",
             "  </CoSimulation>"]
    lines += xml.unit_definitions(mt.variables) + _type_definitions(mt, 2) + xml.log_categories(interface.LOG_CATEGORIES)
    lines.append(xml.default_experiment(mt.info))
    lines.append("  <ModelVariables>")
    for v in mt.fmi2_variables:
        lines += _fmi2_variable(mt, v)
    lines.append("  </ModelVariables>")
    lines += xml.model_structure_fmi2(
        [(mt.index[v.name], _dependencies(mt, v, mt.index)) for v in mt.variables if v.causality == "output"],
        [(mt.index[v.name], _dependencies(mt, v, mt.index)) for v in mt.derivatives],
        [mt.index[v.name] for v in _initial_unknowns(mt) if v.name in mt.index])
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"


def model_description_fmi3(mt: ModelTable) -> str:
    """The FMI 3.0 modelDescription.xml of one model (ME and CS)."""
    info = mt.info
    caps = dict(canGetAndSetFMUState=True, canSerializeFMUState=True, providesDirectionalDerivatives=True,
                providesAdjointDerivatives=True)
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             "<fmiModelDescription " + xml.attrs(
                 fmiVersion="3.0", modelName=mt.model, instantiationToken=mt.token, description=info.description,
                 generationTool=GENERATION_TOOL, variableNamingConvention="structured") + ">",
             "  <ModelExchange " + xml.attrs(modelIdentifier=mt.model, needsCompletedIntegratorStep=False, **caps) + "/>",
             "  <CoSimulation " + xml.attrs(modelIdentifier=mt.model, canHandleVariableCommunicationStepSize=True,
                                         maxOutputDerivativeOrder="0", hasEventMode=_has_cs_events(mt),
                                         providesIntermediateUpdate=_has_cs_events(mt),
                                         mightReturnEarlyFromDoStep=_has_cs_events(mt),
                                         canReturnEarlyAfterIntermediateUpdate=_has_cs_events(mt),
                                         **caps) + "/>"]
    lines += xml.unit_definitions(mt.variables) + _type_definitions(mt, 3) + xml.log_categories(interface.LOG_CATEGORIES)
    lines.append(xml.default_experiment(mt.info))
    lines.append("  <ModelVariables>")
    lines += [_fmi3_variable(mt, v) for v in mt.variables]
    lines.append("  </ModelVariables>")
    lines.append("  <ModelStructure>")
    for v in mt.variables:
        if v.causality == "output":
            lines.append("    <Output " + xml.attrs(valueReference=str(mt.vr[v.name]),
                                                 dependencies=_dependencies(mt, v, mt.vr)) + "/>")
    for v in mt.derivatives:
        lines.append("    <ContinuousStateDerivative " + xml.attrs(valueReference=str(mt.vr[v.name]),
                                                                dependencies=_dependencies(mt, v, mt.vr)) + "/>")
    for v in _initial_unknowns(mt):
        lines.append("    <InitialUnknown " + xml.attrs(valueReference=str(mt.vr[v.name])) + "/>")
    for v in mt.event_indicators:
        lines.append("    <EventIndicator " + xml.attrs(valueReference=str(mt.vr[v.name]),
                                                       dependencies=_dependencies(mt, v, mt.vr)) + "/>")
    lines.append("  </ModelStructure>")
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"


def build_description_fmi3(mt: ModelTable) -> str:
    """sources/buildDescription.xml of the FMI 3 FMU: how to rebuild the binary from sources/."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<fmiBuildDescription fmiVersion="3.0">',
             "  <BuildConfiguration " + xml.attrs(modelIdentifier=mt.model,
                                               description="C99; link with the math library") + ">",
             '    <SourceFileSet language="C99">']
    lines += ["      <SourceFile " + xml.attrs(name=f) + "/>" for f in source_files(mt.model, 3)]
    lines += ["    </SourceFileSet>",
              '    <Library name="m" description="the C math library (libm)"/>',
              "  </BuildConfiguration>",
              "</fmiBuildDescription>"]
    return "\n".join(lines) + "\n"


# ---- the C header --------------------------------------------------------------------------------

_C_TYPE = {"Real": "double", "Integer": "int", "Boolean": "int", "Enumeration": "int"}
_C_TYPE_ENUM = {"Real": "TMP_TYPE_REAL", "Integer": "TMP_TYPE_INTEGER", "Boolean": "TMP_TYPE_BOOLEAN",
                "Enumeration": "TMP_TYPE_ENUMERATION"}
_C_CAUSALITY = {"independent": "TMP_CAUSALITY_INDEPENDENT", "parameter": "TMP_CAUSALITY_PARAMETER",
                "calculatedParameter": "TMP_CAUSALITY_CALCULATED_PARAMETER", "input": "TMP_CAUSALITY_INPUT",
                "output": "TMP_CAUSALITY_OUTPUT", "local": "TMP_CAUSALITY_LOCAL"}
_C_VARIABILITY = {"fixed": "TMP_VARIABILITY_FIXED", "tunable": "TMP_VARIABILITY_TUNABLE",
                  "discrete": "TMP_VARIABILITY_DISCRETE", "continuous": "TMP_VARIABILITY_CONTINUOUS"}


def header_name(model: str) -> str:
    """File name of the generated C header of ``model``."""
    return f"{model}_variables.h"


def variables_header(mt: ModelTable) -> str:
    """The C header of one model: value references, values struct and the variable table."""
    guard = f"{mt.model.upper()}_VARIABLES_H"
    lines = [f"/* {header_name(mt.model)} -- generated by tmpjump.fmi.native_codegen from",
             " * tmpjump/fmu_interface.py; do not edit (edit the table and rebuild). */",
             f"#ifndef {guard}", f"#define {guard}", "",
             "#include <math.h>", "#include <stddef.h>", "", '#include "fmu_model.h"', "",
             f"#define MODEL_IDENTIFIER {_c_string(mt.model)}",
             f"#define MODEL_INSTANTIATION_TOKEN {_c_string(mt.token)}",
             f"#define MODEL_NUMBER_OF_VARIABLES {len(mt.variables)}",
             f"#define MODEL_NUMBER_OF_STATES {len(mt.states)}",
             f"#define MODEL_NUMBER_OF_EVENT_INDICATORS {len(mt.event_indicators)}",
             f"#define MODEL_NUMBER_OF_LOG_CATEGORIES {len(interface.LOG_CATEGORIES)}", "",
             "/* value references */", "enum model_value_reference {"]
    lines += [f"    VR_{v.c_name} = {mt.vr[v.name]}," for v in mt.variables]
    lines += ["};", "", "/* every variable's value, in value-reference order */", "typedef struct model_values {"]
    lines += [f"    {_C_TYPE[v.type]} {v.c_name}; /* {v.name}{' [' + v.unit + ']' if v.unit else ''} */"
              for v in mt.variables]
    lines += ["} model_values;", "",
              "static const tmp_variable model_variables[MODEL_NUMBER_OF_VARIABLES] = {"]
    for v in mt.variables:
        start = mt.starts[v.name]
        lines.append(
            f"    {{VR_{v.c_name}, {_c_string(v.name)}, {_C_TYPE_ENUM[v.type]}, {_C_CAUSALITY[v.causality]}, "
            f"{_C_VARIABILITY[v.variability]}, offsetof(model_values, {v.c_name}), "
            f"{int(start is not None)}, {_c_double(start)}, "
            f"{int(v.min is not None)}, {_c_double(v.min)}, {int(v.max is not None)}, {_c_double(v.max)}, "
            f"{_c_string(v.unit or '')}, {_c_string(v.display_unit or '')}, {_c_double(_display_factor(v))}}},")
    lines.append("};")

    def vr_array(name: str, items: list[Variable]) -> None:
        values = ", ".join(f"VR_{v.c_name}" for v in items) if items else "0"
        note = "" if items else " /* none: C forbids empty arrays, the count is 0 */"
        lines.append(f"static const unsigned {name}[{max(len(items), 1)}] = {{{values}}};{note}")

    lines.append("")
    vr_array("model_state_vrs", mt.states)
    vr_array("model_derivative_vrs", mt.derivatives)
    vr_array("model_event_indicator_vrs", mt.event_indicators)
    cats = ", ".join(_c_string(name) for name, _ in interface.LOG_CATEGORIES)
    lines += [f"static const char *const model_log_categories[MODEL_NUMBER_OF_LOG_CATEGORIES] = {{{cats}}};",
              "", f"#endif /* {guard} */", ""]
    return "\n".join(lines)
