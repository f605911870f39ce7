"""FMI 3 terminals of the tmpjump FMUs: which variables form a connector, generated from the interface table.

An FMI 3 FMU groups variables into terminals in ``terminalsAndIcons/terminalsAndIcons.xml``
(FMI 3.0.2, section 2.4.9, schema ``fmi3TerminalsAndIcons.xsd``). A terminal has a ``matchingRule``
(``plug``: every member must find its partner by ``memberName``; ``bus``: those that find one are
connected), an optional ``terminalKind`` and members, each a model variable with a ``variableKind``:
``signal`` (connected values are equal) or ``inflow``/``outflow`` (values obeying Kirchhoff's law:
the flows into a connection node sum to zero). A terminal does not change a variable's causality.

Both models use one axis, pointing up (the ground at 0, the lower plate ``flange_a``, the upper
``flange_b``); a force member follows Modelica's flange convention, the cut force acting *on this
FMU* along the axis is the ``inflow``. docs/ARCHITECTURE.md ("FMI 3 terminals and icons") says
why each variable is where it is and how an importer maps the flanges onto causal connections.

The hand-written part below names the members of the physical terminals; the ``design`` terminal
(every parameter and calculated parameter, for parameter propagation) and the ``observables``
terminal (every other output) are filled from :mod:`tmpjump.fmi.interface`, so a new row of the
table lands in a terminal without an edit here. :func:`terminal_problems` checks the result
against the table (the builders refuse a table with problems); the built FMU's file is checked by
the harness (:mod:`tmpjump.harness.static`).
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from tmpjump.fmi import interface

FMI_VERSION = "3.0"
XML_PATH = "terminalsAndIcons/terminalsAndIcons.xml"
"""Where FMI 3 puts the file in the FMU archive."""

FLANGE_A = "Modelica.Mechanics.Translational.Interfaces.Flange_a"
FLANGE_B = "Modelica.Mechanics.Translational.Interfaces.Flange_b"
# Vendor terminal kinds start with "_<vendor>" (FMI 3.0.2, 2.4.9.2.2).
COMPRESSION_KIND = "_tmpjump_BellowCompression"
MASS_MOTION_KIND = "_tmpjump_MassMotion"
DESIGN_KIND = "_tmpjump_BellowDesign"
OBSERVABLES_KIND = "_tmpjump_Observables"

VARIABLE_KINDS: dict[str, tuple[str, ...]] = {
    "signal": ("input", "output", "parameter", "calculatedParameter"),
    "inflow": ("input", "output", "parameter", "calculatedParameter"),
    "outflow": ("input", "output", "parameter", "calculatedParameter"),
}
"""The predefined variable kinds and the causalities FMI 3.0.2 (table "Predefined kinds of variables") allows."""

MATCHING_RULES = ("plug", "bus", "sequence")
"""The matching rules of FMI 3.0 that need a member name for each member except ``sequence``."""

Extent = tuple[float, float, float, float]
"""x1, y1, x2, y2 in the icon's coordinate system (:data:`COORDINATES`)."""

COORDINATES: Extent = (-100.0, -100.0, 100.0, 100.0)
"""The icon's coordinate system: FMI's default extent, y up; :data:`MM_PER_UNIT` scales it to 20 mm."""
MM_PER_UNIT = 0.1


@dataclass(frozen=True)
class Member:
    """One terminal member: a variable of the interface table under a member name.

    Parameters
    ----------
    variable : str
        The model variable's name (:data:`tmpjump.fmi.interface.VARIABLES`).
    member_name : str
        The name matched against the other terminal's members (``plug``/``bus``).
    kind : str
        ``signal``, ``inflow`` or ``outflow`` (:data:`VARIABLE_KINDS`).
    """

    variable: str
    member_name: str
    kind: str = "signal"


@dataclass(frozen=True)
class Terminal:
    """One terminal: its rule, kind, members and where it sits on the icon.

    Parameters
    ----------
    name : str
        Unique among the model's terminals.
    matching_rule : str
        ``plug`` or ``bus``.
    kind : str
        The ``terminalKind``: a Modelica flange's class name or a ``_tmpjump_`` kind.
    description : str
        What it is, with the sign convention of the force and the causality of its members.
    members : tuple of Member
        In the order written.
    icon : str
        The ``iconBaseName``: the terminal's picture ``terminalsAndIcons/<icon>.png`` (and ``.svg``).
    extent : Extent
        Its position on the model's icon.
    """

    name: str
    matching_rule: str
    kind: str
    description: str
    members: tuple[Member, ...]
    icon: str
    extent: Extent


def _members_of(model: str, causalities: tuple[str, ...], taken: set[str]) -> tuple[Member, ...]:
    """Every variable of ``model`` with one of ``causalities`` not in ``taken``, as signal members."""
    return tuple(Member(v.name, v.name) for v in interface.model_variables(model)
                 if v.causality in causalities and v.name not in taken)


def _with_generated(model: str, physical: tuple[Terminal, ...], design_extent: Extent,
                    observables_extent: Extent) -> tuple[Terminal, ...]:
    """The physical terminals followed by ``design`` and ``observables``, filled from the interface table."""
    taken = {m.variable for t in physical for m in t.members}
    design = Terminal(
        "design", "bus", DESIGN_KIND,
        "The bellow's design and the experiment's parameters (parameters and calculated parameters, "
        "SI units): connected, their values are meant to be equal, so one design propagates to every "
        "FMU of a system",
        _members_of(model, ("parameter", "calculatedParameter"), taken), "parameters", design_extent)
    observables = Terminal(
        "observables", "bus", OBSERVABLES_KIND,
        "The other outputs (for plotting and monitoring; no physical connection)",
        _members_of(model, ("output",), taken), "signal_output", observables_extent)
    return physical + (design, observables)


_SPRING_PHYSICAL: tuple[Terminal, ...] = (
    Terminal(
        "flange_a", "bus", FLANGE_A,
        "Lower plate of the bellow. Axis up, from flange_a to flange_b. Member f is the output F, the "
        "bellow force (positive pushing the plates apart, MODEL.md): the cut force on the bellow at "
        "flange_a is +F (inflow). No position member: the FMU takes the plates' relative motion "
        "(terminal compression)",
        (Member("F", "f", "inflow"),), "flange_a", (-10.0, -110.0, 10.0, -90.0)),
    Terminal(
        "flange_b", "bus", FLANGE_B,
        "Upper plate of the bellow. Member f is the output F: the cut force on the bellow at "
        "flange_b is -F (outflow), so the bellow pushes the body at flange_b up with F",
        (Member("F", "f", "outflow"),), "flange_b", (-10.0, 90.0, 10.0, 110.0)),
    Terminal(
        "compression", "plug", COMPRESSION_KIND,
        "Relative motion of the plates (inputs): u = H0 - (s_b - s_a), the compression from the "
        "resting height H0 (> 0 shortens the bellow), and u_dot = -(v_b - v_a), from the positions s "
        "and velocities v at flange_a and flange_b",
        (Member("u", "u"), Member("u_dot", "u_dot")), "signal_input", (-110.0, -10.0, -90.0, 10.0)),
)

_JUMPER_PHYSICAL: tuple[Terminal, ...] = (
    Terminal(
        "upper_mass", "bus", FLANGE_B,
        "The upper mass m2 as a flange. Axis up from the ground. s = y2 and v = v2 (outputs, states); "
        "f is the input F_ext, the external force on m2 positive downward: the cut force on the jumper "
        "along the axis is -F_ext (outflow)",
        (Member("y2", "s"), Member("v2", "v"), Member("F_ext", "f", "outflow")), "flange_b",
        (-10.0, 90.0, 10.0, 110.0)),
    Terminal(
        "lower_mass", "bus", MASS_MOTION_KIND,
        "The lower mass m1: s = y1, its height above the ground, and v = v1 (outputs, states). No force "
        "member: the ground acts on m1 inside the FMU",
        (Member("y1", "s"), Member("v1", "v")), "signal_output", (90.0, -80.0, 110.0, -60.0)),
)

TERMINALS: dict[str, tuple[Terminal, ...]] = {
    interface.SPRING: _with_generated(interface.SPRING, _SPRING_PHYSICAL, (-110.0, 60.0, -90.0, 80.0),
                                      (90.0, -10.0, 110.0, 10.0)),
    interface.JUMPER: _with_generated(interface.JUMPER, _JUMPER_PHYSICAL, (-110.0, 60.0, -90.0, 80.0),
                                      (90.0, -10.0, 110.0, 10.0)),
}
"""The terminals of each model, in the order written (and painted)."""


def terminal_problems() -> list[str]:
    """Every inconsistency of :data:`TERMINALS` with the interface table (empty when sound).

    Checked: each member names a variable of the model whose causality its kind allows; member
    names are unique within a terminal, terminal names within a model; every input and output of
    the model is a member of some terminal (so that a system tool sees the whole interface grouped).
    """
    problems: list[str] = []
    for model, terminals in TERMINALS.items():
        rows = {v.name: v for v in interface.model_variables(model)}
        names = [t.name for t in terminals]
        problems += [f"{model}: terminal {n} appears more than once" for n in sorted(set(names)) if names.count(n) > 1]
        for t in terminals:
            if t.matching_rule not in MATCHING_RULES:
                problems.append(f"{model}.{t.name}: matchingRule {t.matching_rule!r} is not one of {MATCHING_RULES}")
            if not t.members:
                problems.append(f"{model}.{t.name}: no members")
            member_names = [m.member_name for m in t.members]
            problems += [f"{model}.{t.name}: member name {n} appears more than once"
                         for n in sorted(set(member_names)) if member_names.count(n) > 1]
            for m in t.members:
                row = rows.get(m.variable)
                if row is None:
                    problems.append(f"{model}.{t.name}: member {m.member_name} names {m.variable!r}, "
                                    f"which {model} does not have")
                elif m.kind not in VARIABLE_KINDS:
                    problems.append(f"{model}.{t.name}.{m.member_name}: variableKind {m.kind!r} is not one of "
                                    f"{tuple(VARIABLE_KINDS)}")
                elif row.causality not in VARIABLE_KINDS[m.kind]:
                    problems.append(f"{model}.{t.name}.{m.member_name}: {m.variable} is a {row.causality}, "
                                    f"which variableKind {m.kind} does not allow")
        grouped = {m.variable for t in terminals for m in t.members}
        problems += [f"{model}: {v.name} ({v.causality}) is in no terminal" for v in rows.values()
                     if v.causality in ("input", "output") and v.name not in grouped]
    return problems


def claimed_causalities(model: str) -> dict[str, str]:
    """variable -> causality of every member of ``model``'s terminals, as the interface table has it."""
    rows = {v.name: v.causality for v in interface.model_variables(model)}
    return {m.variable: rows[m.variable] for t in TERMINALS[model] for m in t.members}


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(float(x))


def _extent(x: Extent) -> str:
    return " ".join(f'{k}="{_num(v)}"' for k, v in zip(("x1", "y1", "x2", "y2"), x))


def terminals_and_icons_xml(model: str) -> str:
    """``terminalsAndIcons/terminalsAndIcons.xml`` of ``model`` (deterministic text)."""
    x1, y1, x2, y2 = COORDINATES
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<fmiTerminalsAndIcons fmiVersion="{FMI_VERSION}">',
             "  <GraphicalRepresentation>",
             f'    <CoordinateSystem {_extent(COORDINATES)} suggestedScalingFactorTo_mm="{_num(MM_PER_UNIT)}"/>',
             f"    <Icon {_extent((x1, y1, x2, y2))}/>",
             "  </GraphicalRepresentation>",
             "  <Terminals>"]
    for t in TERMINALS[model]:
        lines.append(f"    <Terminal name={quoteattr(t.name)} matchingRule={quoteattr(t.matching_rule)} "
                     f"terminalKind={quoteattr(t.kind)} description={quoteattr(t.description)}>")
        for m in t.members:
            lines.append(f"      <TerminalMemberVariable variableName={quoteattr(m.variable)} "
                         f"memberName={quoteattr(m.member_name)} variableKind={quoteattr(m.kind)}/>")
        lines.append(f"      <TerminalGraphicalRepresentation {_extent(t.extent)} iconBaseName={quoteattr(t.icon)}/>")
        lines.append("    </Terminal>")
    lines += ["  </Terminals>", "</fmiTerminalsAndIcons>", ""]
    return "\n".join(lines)


def terminal_icon_names(model: str) -> list[str]:
    """The distinct ``iconBaseName`` of ``model``'s terminals, in first-use order."""
    return list(dict.fromkeys(t.icon for t in TERMINALS[model]))


def connect(a: Terminal, b: Terminal) -> list[tuple[Member, Member]]:
    """The member pairs of a connection of terminal ``a`` to ``b``, matched by member name.

    Each side's rule is applied from its own side (FMI 3.0.2, 2.4.9.2.2): a ``plug`` terminal
    connects only if every one of its members finds a partner, a ``bus`` terminal with those that do.
    Returns an empty list when a plug rule is not met.
    """
    theirs = {m.member_name: m for m in b.members}
    mine = {m.member_name: m for m in a.members}
    if (a.matching_rule == "plug" and set(mine) - set(theirs)) or \
            (b.matching_rule == "plug" and set(theirs) - set(mine)):
        return []
    return [(m, theirs[m.member_name]) for m in a.members if m.member_name in theirs]


def value_sign(a: Member, b: Member) -> float:
    """+1 if a connection makes the values of ``a`` and ``b`` equal, -1 if opposite.

    Signals are equal. Flows obey Kirchhoff's law at the node: the inflows sum to zero, an outflow
    counting negative; so an inflow meets an outflow of the same value, and two inflows (or two
    outflows) meet with opposite values.
    """
    flows = ("inflow", "outflow")
    if a.kind in flows and b.kind in flows:
        return 1.0 if a.kind != b.kind else -1.0
    return 1.0
