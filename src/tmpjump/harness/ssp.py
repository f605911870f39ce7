"""The harness's jumper system as an SSP 1.0 archive (System Structure and Parameterization).

The system of :mod:`tmpjump.harness.cosim`, TMPSpringDamper between two TMPMass point masses with
ground contact, written so that another co-simulation engine can load it instead of rebuilding it
in code::

    SystemStructure.ssd              the system: components, their connectors (with units), the
                                     connections, units, a default experiment
    resources/TMPSpringDamper.fmu    the native FMI 2 force element (ME + CS)
    resources/TMPMass.fmu            the harness's point mass (FMI 2 CS), twice: lower and upper
    resources/<preset>/<component>.ssv   parameter sets of the paper's two prototypes
                                     (``nonlinear`` first: the default of engines that apply one)

Each component binds one parameter set per preset; the sets of a preset share its name, so an
engine that selects a configuration by name (libcosim's parameter-set names) picks a preset. The
enumeration ``crease_law`` is left at the FMU's start value (secant, as in both presets): libcosim
cannot set enumerations. The upper mass's ``F_down`` is free: the external force on the system.

The connectors are grouped by terminal: the bellow's FMI 3 terminals (:mod:`tmpjump.fmi.terminals`;
the FMI 2 FMU in the archive has the same variables) and the point mass's (:data:`MASS_TERMINALS`).
The system's connections are what the terminal connections :data:`TERMINAL_CONNECTIONS` make
(:func:`connections_from_terminals`; the tests check they are the harness's ``SYSTEM_CONNECTIONS``,
every value taken with sign +1). SSP 1.0 has no connector groups, so the grouping
is written with what it does have: the connectors are listed terminal by terminal, each with a
``ConnectorGeometry`` at its terminal's place on the icon (the connectors of one terminal share
it), and the component carries an annotation of type :data:`TERMINALS_ANNOTATION` holding the FMI 3
``<Terminals>`` element itself, limited to the members that are connectors, so that a tool that
reads FMI 3 terminals reads these with the same code.

:func:`validate_ssp` checks the archive against the SSP 1.0 XML schemas that FMPy ships
(``fmpy/ssp/schema``), with lxml.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path
from typing import Any, Sequence
from xml.sax.saxutils import quoteattr

from fmpy import read_model_description

from tmpjump.fmi import terminals as fmi_terminals
from tmpjump.fmi.fmu_archive import archive_bytes
from tmpjump.harness.cosim import SYSTEM_CONNECTIONS, SystemSetup, _mass_starts
from tmpjump.harness.fmus import HarnessError, inspect_fmu, parameter_values
from tmpjump.model.presets import preset_jumper

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
TERMINALS_ANNOTATION = "tmpjump.fmi3.terminals"
"""The annotation type of a component's FMI 3 terminals (a project-scoped name: tmpjump owns no domain)."""

PRESETS: tuple[str, ...] = ("nonlinear", "linear")
SSD_NAME = "SystemStructure.ssd"
SPRING_RESOURCE = "resources/TMPSpringDamper.fmu"
MASS_RESOURCE = "resources/TMPMass.fmu"
COMPONENTS: tuple[tuple[str, str], ...] = (("lower", MASS_RESOURCE), ("upper", MASS_RESOURCE),
                                          ("bellow", SPRING_RESOURCE))
DEFAULT_STEP = 6.25e-5
"""s: the coarsest communication step of the harness's convergence study (``cosim.STEPS``): held
forces need small steps where the stretched bellow is stiff (see :mod:`tmpjump.harness.cosim`)."""
STOP_TIME = 0.65  # s: past the nonlinear prototype's landing (0.608 s)

_SSC_TYPE = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean"}
_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _number(value: float) -> str:
    return repr(float(value))  # shortest text that reads back as the same double


def _parameter_sets(spring_path: Path, mass_path: Path) -> dict[str, dict[str, dict[str, Any]]]:
    """preset -> component -> {parameter: value}, SI (the harness's own start values of the system)."""
    spring = inspect_fmu(spring_path)
    try:
        out: dict[str, dict[str, dict[str, Any]]] = {}
        for preset in PRESETS:
            jumper = preset_jumper(preset)
            lower, upper = _mass_starts(SystemSetup.release(spring_path, mass_path, preset))
            bellow = {k: v for k, v in parameter_values(spring, jumper).items() if k != "crease_law"}
            out[preset] = {"lower": lower, "upper": upper, "bellow": bellow}
        return out
    finally:
        spring.cleanup()


def _units_xml(md_list: Sequence[Any], prefix: str, indent: str) -> list[str]:
    """ssc:Unit elements of every unit the FMUs define (the same base-unit exponents)."""
    units: dict[str, Any] = {}
    for md in md_list:
        for unit in md.unitDefinitions:
            units.setdefault(unit.name, unit)
    lines = []
    for name, unit in units.items():
        base = unit.baseUnit
        attrs = []
        if base is not None:
            attrs = [f'{b}="{getattr(base, b)}"' for b in _BASE_UNITS if getattr(base, b, 0)]
            if float(getattr(base, "factor", 1.0) or 1.0) != 1.0:
                attrs.append(f'factor="{_number(base.factor)}"')
            if float(getattr(base, "offset", 0.0) or 0.0) != 0.0:
                attrs.append(f'offset="{_number(base.offset)}"')
        lines.append(f'{indent}<{prefix}:Unit name={quoteattr(name)}><{prefix}:BaseUnit {" ".join(attrs)}/>'
                     f'</{prefix}:Unit>')
    return lines


MASS_TERMINALS: tuple[fmi_terminals.Terminal, ...] = (
    fmi_terminals.Terminal(
        "flange_top", "bus", fmi_terminals.FLANGE_B,
        "The mass's top face. Axis up: s = y, v = v (outputs); f is the input F_down, the force pushing "
        "the mass down, so the cut force on the mass along the axis is -F_down (outflow)",
        (fmi_terminals.Member("y", "s"), fmi_terminals.Member("v", "v"), fmi_terminals.Member("F_down", "f", "outflow")),
        "flange_b", (-10.0, 90.0, 10.0, 110.0)),
    fmi_terminals.Terminal(
        "flange_bottom", "bus", fmi_terminals.FLANGE_A,
        "The mass's bottom face: s = y, v = v (outputs); f is the input F_up, the force pushing the mass "
        "up (inflow)",
        (fmi_terminals.Member("y", "s"), fmi_terminals.Member("v", "v"), fmi_terminals.Member("F_up", "f", "inflow")),
        "flange_a", (-10.0, -110.0, 10.0, -90.0)),
    fmi_terminals.Terminal(
        "reference", "bus", fmi_terminals.MASS_MOTION_KIND,
        "The motion of the body the link starts from (inputs y_ref, v_ref)",
        (fmi_terminals.Member("y_ref", "s"), fmi_terminals.Member("v_ref", "v")), "signal_input",
        (-110.0, -10.0, -90.0, 10.0)),
    fmi_terminals.Terminal(
        "compression", "plug", fmi_terminals.COMPRESSION_KIND,
        "The link's compression u = offset - (y - y_ref) and rate u_dot = v_ref - v (outputs): the "
        "inputs of a bellow between the reference body and this mass",
        (fmi_terminals.Member("u", "u"), fmi_terminals.Member("u_dot", "u_dot")), "signal_output",
        (90.0, -10.0, 110.0, 10.0)),
    fmi_terminals.Terminal(
        "observables", "bus", fmi_terminals.OBSERVABLES_KIND, "The other outputs (no physical connection)",
        tuple(fmi_terminals.Member(n, n) for n in ("R", "t_liftoff", "t_landing", "y_max", "liftoffs", "airtime",
                                                  "clearance", "contact")),
        "signal_output", (90.0, -80.0, 110.0, -60.0)),
)
"""Terminals of the harness's point mass TMPMass (an FMI 2 FMU: written only here, for the SSP),
in the conventions of :mod:`tmpjump.fmi.terminals`."""

TERMINAL_TABLES: dict[str, tuple[fmi_terminals.Terminal, ...]] = {
    "TMPSpringDamper": fmi_terminals.TERMINALS["TMPSpringDamper"], "TMPMass": MASS_TERMINALS}
"""The terminals of each model of the system, by model name."""

TERMINAL_CONNECTIONS: tuple[tuple[str, str, str, str], ...] = (
    ("lower", "flange_top", "bellow", "flange_a"), ("upper", "flange_bottom", "bellow", "flange_b"),
    ("upper", "reference", "lower", "flange_top"), ("upper", "compression", "bellow", "compression"))
"""The system as terminal connections: (instance, terminal, instance, terminal)."""


def _group(terminals: tuple[fmi_terminals.Terminal, ...]) -> dict[str, fmi_terminals.Terminal]:
    """variable -> the first terminal it is a member of."""
    out: dict[str, fmi_terminals.Terminal] = {}
    for t in terminals:
        for m in t.members:
            out.setdefault(m.variable, t)
    return out


def connections_from_terminals(causalities: dict[str, dict[str, str]]) -> list[tuple[str, str, str, str, float]]:
    """The variable connections that :data:`TERMINAL_CONNECTIONS` make, each from an output to an
    input, with the sign the input takes (:func:`tmpjump.fmi.terminals.value_sign`).

    ``causalities``: instance -> variable -> causality.

    Raises
    ------
    HarnessError
        If a member pair joins two inputs or two outputs (no causal connection can realise it).
    """
    models = {name: "TMPSpringDamper" if source == SPRING_RESOURCE else "TMPMass" for name, source in COMPONENTS}
    out = []
    for a, ta, b, tb in TERMINAL_CONNECTIONS:
        first = next(t for t in TERMINAL_TABLES[models[a]] if t.name == ta)
        second = next(t for t in TERMINAL_TABLES[models[b]] if t.name == tb)
        for ma, mb in fmi_terminals.connect(first, second):
            ca, cb = causalities[a][ma.variable], causalities[b][mb.variable]
            sign = fmi_terminals.value_sign(ma, mb)
            if (ca, cb) == ("output", "input"):
                out.append((a, ma.variable, b, mb.variable, sign))
            elif (ca, cb) == ("input", "output"):
                out.append((b, mb.variable, a, ma.variable, sign))
            else:
                raise HarnessError(f"{a}.{ta}.{ma.member_name} ({ca}) and {b}.{tb}.{mb.member_name} ({cb}): "
                                   "a connection needs one output and one input")
    return out


def _connector_variables(md: Any) -> list[Any]:
    """The inputs and outputs of an FMU with a type SSP engines connect (Real, Integer, Boolean), in
    the order of its terminals (:data:`TERMINAL_TABLES`) where it has some."""
    variables = [v for v in md.modelVariables if v.causality in ("input", "output") and v.type in _SSC_TYPE]
    terminals = TERMINAL_TABLES.get(md.modelName)
    if terminals is None:
        return variables
    order = {t.name: i for i, t in enumerate(terminals)}
    group = _group(terminals)
    return sorted(variables, key=lambda v: order[group[v.name].name] if v.name in group else len(order))


def _connector_geometry(model: str, name: str) -> str:
    """``ConnectorGeometry`` at the centre of the connector's terminal on the icon (SSP: 0..1, y up)."""
    t = _group(TERMINAL_TABLES.get(model, ())).get(name)
    if t is None:
        return ""
    x1, y1, x2, y2 = fmi_terminals.COORDINATES
    cx, cy = (t.extent[0] + t.extent[2]) / 2.0, (t.extent[1] + t.extent[3]) / 2.0
    x = min(1.0, max(0.0, (cx - x1) / (x2 - x1)))
    y = min(1.0, max(0.0, (cy - y1) / (y2 - y1)))
    return f'<ssd:ConnectorGeometry x="{_number(x)}" y="{_number(y)}"/>'


def _connectors(md: Any, indent: str) -> list[str]:
    """Every connectable input and output of an FMU, grouped by terminal (module docstring)."""
    lines = [f"{indent}<ssd:Connectors>"]
    for v in _connector_variables(md):
        unit = f" unit={quoteattr(v.unit)}" if v.type == "Real" and v.unit else ""
        lines.append(f'{indent}  <ssd:Connector name={quoteattr(v.name)} kind="{v.causality}">'
                     f'<ssc:{_SSC_TYPE[v.type]}{unit}/>{_connector_geometry(md.modelName, v.name)}</ssd:Connector>')
    lines.append(f"{indent}</ssd:Connectors>")
    return lines


def _terminals_annotation(md: Any, indent: str) -> list[str]:
    """The component's FMI 3 ``<Terminals>``, members limited to its connectors, as an SSP annotation."""
    terminals = TERMINAL_TABLES.get(md.modelName)
    if terminals is None:
        return []
    connectors = {v.name for v in _connector_variables(md)}
    body = []
    for t in terminals:
        members = [m for m in t.members if m.variable in connectors]
        if not members:
            continue
        body.append(f"{indent}      <Terminal name={quoteattr(t.name)} matchingRule={quoteattr(t.matching_rule)} "
                    f"terminalKind={quoteattr(t.kind)} description={quoteattr(t.description)}>")
        body += [f"{indent}        <TerminalMemberVariable variableName={quoteattr(m.variable)} "
                 f"memberName={quoteattr(m.member_name)} variableKind={quoteattr(m.kind)}/>" for m in members]
        body.append(f"{indent}      </Terminal>")
    return [f"{indent}<ssd:Annotations>", f"{indent}  <ssc:Annotation type={quoteattr(TERMINALS_ANNOTATION)}>",
            f"{indent}    <Terminals>", *body, f"{indent}    </Terminals>",
            f"{indent}  </ssc:Annotation>", f"{indent}</ssd:Annotations>"]


def ssv_text(preset: str, component: str, values: dict[str, Any], md: Any) -> str:
    """One parameter set (.ssv) of one component."""
    types = {v.name: v for v in md.modelVariables}
    rows = []
    for name, value in values.items():
        var = types[name]
        if var.type == "Boolean":
            body = f'<ssv:Boolean value="{"true" if value else "false"}"/>'
        elif var.type == "Integer":
            body = f'<ssv:Integer value="{int(value)}"/>'
        else:
            unit = f" unit={quoteattr(var.unit)}" if var.unit else ""
            body = f'<ssv:Real value="{_number(value)}"{unit}/>'
        rows.append(f"    <ssv:Parameter name={quoteattr(name)}>{body}</ssv:Parameter>")
    units = _units_xml([md], "ssc", "    ")
    return "\n".join([
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<ssv:ParameterSet xmlns:ssv="{SSV_NS}" xmlns:ssc="{SSC_NS}" version="1.0" name={quoteattr(preset)}>',
        "  <ssv:Parameters>", *rows, "  </ssv:Parameters>",
        *(["  <ssv:Units>", *units, "  </ssv:Units>"] if units else []),
        "</ssv:ParameterSet>", ""])


def ssd_text(spring_md: Any, mass_md: Any, step: float = DEFAULT_STEP, stop_time: float = STOP_TIME) -> str:
    """SystemStructure.ssd of the jumper system."""
    mds = {SPRING_RESOURCE: spring_md, MASS_RESOURCE: mass_md}
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssd:SystemStructureDescription xmlns:ssd="{SSD_NS}" xmlns:ssc="{SSC_NS}" xmlns:ssv="{SSV_NS}" '
             f'xmlns:osp="{OSP_NS}" '
             'version="1.0" name="TMPJumperSystem" generationTool="tmpjump" '
             'description="The TMP jumper as a system: TMPSpringDamper between two TMPMass point masses, the '
             'lower one with ground contact (Sadeghi et al.)">',
             '  <ssd:System name="jumper" description="lower.F_down and upper.F_up take the bellow force; upper.y_ref, '
             'v_ref follow the lower mass; upper.F_down is the free external force">',
             "    <ssd:Elements>"]
    for name, source in COMPONENTS:
        lines.append(f'      <ssd:Component name="{name}" source="{source}" type="application/x-fmu-sharedlibrary">')
        lines += _connectors(mds[source], "        ")
        lines.append("        <ssd:ParameterBindings>")
        for preset in PRESETS:
            lines.append(f'          <ssd:ParameterBinding source="resources/{preset}/{name}.ssv"/>')
        lines.append("        </ssd:ParameterBindings>")
        lines += _terminals_annotation(mds[source], "        ")
        lines.append("      </ssd:Component>")
    lines += ["    </ssd:Elements>", "    <ssd:Connections>"]
    for src, out, dst, inp in SYSTEM_CONNECTIONS:
        lines.append(f'      <ssd:Connection startElement="{src}" startConnector="{out}" endElement="{dst}" '
                     f'endConnector="{inp}"/>')
    lines += ["    </ssd:Connections>", "  </ssd:System>", "  <ssd:Units>"]
    lines += _units_xml([spring_md, mass_md], "ssc", "    ")
    lines += ["  </ssd:Units>",
              f'  <ssd:DefaultExperiment startTime="0" stopTime="{_number(stop_time)}">',
              "    <ssd:Annotations>",
              # (the osp namespace is declared on the root: libcosim reads any attribute of
              # osp:Algorithm as an algorithm)
              '      <ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>'
              f'<osp:FixedStepAlgorithm baseStepSize="{_number(step)}"/></osp:Algorithm></ssc:Annotation>',
              "    </ssd:Annotations>",
              "  </ssd:DefaultExperiment>",
              "</ssd:SystemStructureDescription>", ""]
    return "\n".join(lines)


def write_system_ssp(out: Path, spring_fmu: Path, mass_fmu: Path, step: float = DEFAULT_STEP) -> Path:
    """Write the jumper system with both presets' parameter sets as the SSP archive ``out``."""
    spring_md = read_model_description(str(spring_fmu), validate=False)
    mass_md = read_model_description(str(mass_fmu), validate=False)
    if spring_md.modelName != "TMPSpringDamper" or spring_md.coSimulation is None or spring_md.fmiVersion != "2.0":
        raise HarnessError(f"{spring_fmu}: the SSP needs the FMI 2 Co-Simulation TMPSpringDamper "
                           f"(got {spring_md.modelName}, FMI {spring_md.fmiVersion})")
    sets = _parameter_sets(Path(spring_fmu), Path(mass_fmu))
    entries = {SSD_NAME: ssd_text(spring_md, mass_md, step).encode(),
               SPRING_RESOURCE: Path(spring_fmu).read_bytes(), MASS_RESOURCE: Path(mass_fmu).read_bytes()}
    for preset, components in sets.items():
        for name, values in components.items():
            md = spring_md if name == "bellow" else mass_md
            entries[f"resources/{preset}/{name}.ssv"] = ssv_text(preset, name, values, md).encode()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(out.name + ".partial")
    partial.write_bytes(archive_bytes(entries))
    partial.replace(out)
    return out


def _schema(name: str) -> Any:
    from lxml import etree
    import fmpy

    return etree.XMLSchema(file=str(Path(fmpy.__file__).parent / "ssp" / "schema" / name))


def validate_ssp(path: Path) -> list[str]:
    """Problems of the archive against the SSP 1.0 schemas (empty: valid): the .ssd and every .ssv."""
    from lxml import etree

    problems: list[str] = []
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
        if SSD_NAME not in names:
            return [f"{path}: no {SSD_NAME}"]
        for name in names:
            if name.endswith(".ssd"):
                schema = _schema("SystemStructureDescription.xsd")
            elif name.endswith(".ssv"):
                schema = _schema("SystemStructureParameterValues.xsd")
            else:
                continue
            tree = etree.parse(io.BytesIO(archive.read(name)))
            if not schema.validate(tree):
                problems += [f"{name}:{e.line}: {e.message}" for e in schema.error_log]
    return problems
