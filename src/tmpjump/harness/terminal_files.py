"""Checking an FMU's terminals and icons: the FMI 3 ``terminalsAndIcons/`` folder, the FMI 2 ``model.png``.

For an FMI 3 FMU (FMI 3.0.2, section 2.4.9):

* ``terminalsAndIcons/terminalsAndIcons.xml`` validates against ``fmi3TerminalsAndIcons.xsd``, the
  schema fmpy ships (``fmpy/schema/fmi3``), and its ``fmiVersion`` is the model description's;
* every variable a terminal names (members and stream members, nested terminals too) exists in
  ``modelDescription.xml`` with a causality its ``variableKind`` allows (``signal``, ``inflow``,
  ``outflow``: input, output, parameter, calculatedParameter), and with the causality the builder's
  table claims (:func:`tmpjump.fmi.terminals.claimed_causalities`) where one is given;
* ``plug`` and ``bus`` members have a ``memberName``, unique within the terminal, and terminal names
  are unique among siblings;
* the pictures exist: ``icon.png`` when the XML places an ``<Icon>``, ``icon.svg`` only next to an
  ``icon.png``, and ``<iconBaseName>.png`` for every terminal drawn, none reaching outside the folder.

For an FMI 2 FMU the optional ``model.png`` is checked to be a PNG.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path, PurePosixPath
from typing import Any
from xml.etree import ElementTree

FOLDER = "terminalsAndIcons"
XML_NAME = f"{FOLDER}/terminalsAndIcons.xml"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
PREDEFINED_KINDS: dict[str, tuple[str, ...]] = {
    kind: ("input", "output", "parameter", "calculatedParameter") for kind in ("signal", "inflow", "outflow")}
NAMED_RULES = ("plug", "bus")


def schema_path() -> Path:
    """fmpy's copy of the FMI 3 terminals-and-icons schema."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "schema" / "fmi3" / "fmi3TerminalsAndIcons.xsd"


@lru_cache(maxsize=1)
def _schema() -> Any:
    import xmlschema

    return xmlschema.XMLSchema(str(schema_path()))


def schema_problems(xml_path: Path) -> list[str]:
    """The XSD errors of one terminalsAndIcons.xml (empty: valid), by xmlschema."""
    schema = _schema()
    return [f"{xml_path.name}: {error.reason} (at {error.path})" for error in schema.iter_errors(str(xml_path))]


def _is_png(path: Path) -> bool:
    with path.open("rb") as f:
        return f.read(len(PNG_SIGNATURE)) == PNG_SIGNATURE


def _picture_problems(folder: Path, base: str, what: str) -> list[str]:
    """A picture ``base``.png (required, a PNG) with an optional ``base``.svg, inside ``folder``."""
    relative = PurePosixPath(base)
    if relative.is_absolute() or ".." in relative.parts:
        return [f"{what}: iconBaseName {base!r} leaves {FOLDER}/"]
    png = folder / f"{base}.png"
    if not png.is_file():
        return [f"{what}: {FOLDER}/{base}.png is missing"]
    return [] if _is_png(png) else [f"{what}: {FOLDER}/{base}.png is not a PNG"]


def _member_problems(terminal: ElementTree.Element, path: str, causalities: dict[str, str],
                     claimed: dict[str, str] | None) -> list[str]:
    problems: list[str] = []
    rule = terminal.get("matchingRule", "")
    names: list[str] = []
    for member in terminal.findall("TerminalMemberVariable"):
        variable, kind, name = member.get("variableName", ""), member.get("variableKind", ""), member.get("memberName")
        where = f"{path}.{name or variable}"
        if rule in NAMED_RULES:
            if name is None:
                problems.append(f"{where}: a {rule} member needs a memberName")
            else:
                names.append(name)
        causality = causalities.get(variable)
        if causality is None:
            problems.append(f"{where}: variable {variable!r} is not in modelDescription.xml")
            continue
        allowed = PREDEFINED_KINDS.get(kind)
        if allowed is not None and causality not in allowed:
            problems.append(f"{where}: {variable} is a {causality}, which variableKind {kind} does not allow")
        if claimed is not None and claimed.get(variable) not in (None, causality):
            problems.append(f"{where}: {variable} is a {causality} in modelDescription.xml, the terminals' "
                            f"table says {claimed[variable]}")
    problems += [f"{path}: memberName {n} appears more than once" for n in sorted(set(names)) if names.count(n) > 1]
    for stream in terminal.findall("TerminalStreamMemberVariable"):
        for key in ("inStreamVariableName", "outStreamVariableName"):
            if stream.get(key, "") not in causalities:
                problems.append(f"{path}: {key} {stream.get(key)!r} is not in modelDescription.xml")
    return problems


def _terminal_problems(parent: ElementTree.Element, path: str, folder: Path, causalities: dict[str, str],
                       claimed: dict[str, str] | None) -> list[str]:
    problems: list[str] = []
    children = parent.findall("Terminal")
    names = [t.get("name", "") for t in children]
    problems += [f"{path or 'Terminals'}: terminal {n} appears more than once"
                 for n in sorted(set(names)) if names.count(n) > 1]
    for terminal in children:
        here = f"{path}.{terminal.get('name')}" if path else str(terminal.get("name"))
        problems += _member_problems(terminal, here, causalities, claimed)
        graphic = terminal.find("TerminalGraphicalRepresentation")
        if graphic is not None:
            problems += _picture_problems(folder, graphic.get("iconBaseName", ""), here)
        problems += _terminal_problems(terminal, here, folder, causalities, claimed)
    return problems


def terminals_and_icons_problems(unzipdir: Path, fmi_version: str, causalities: dict[str, str],
                                 claimed: dict[str, str] | None = None) -> tuple[list[str], list[str]]:
    """(schema problems, content problems) of an extracted FMI 3 FMU's ``terminalsAndIcons/``.

    Parameters
    ----------
    unzipdir : Path
        The extracted FMU.
    fmi_version : str
        The model description's ``fmiVersion``.
    causalities : dict
        variable name -> causality, from the model description.
    claimed : dict, optional
        variable name -> the causality the builder meant its terminal members to have.
    """
    xml_path = unzipdir / XML_NAME
    if not xml_path.is_file():
        return [f"no {XML_NAME}"], []
    schema = schema_problems(xml_path)
    try:
        root = ElementTree.parse(xml_path).getroot()
    except ElementTree.ParseError as exc:
        return schema or [f"{XML_NAME}: {exc}"], []
    folder = unzipdir / FOLDER
    problems: list[str] = []
    if root.get("fmiVersion") != fmi_version:
        problems.append(f"fmiVersion {root.get('fmiVersion')!r}, the model description's is {fmi_version!r}")
    graphical = root.find("GraphicalRepresentation")
    if graphical is not None and graphical.find("Icon") is not None:
        problems += _picture_problems(folder, "icon", "Icon")
    if (folder / "icon.svg").is_file() and not (folder / "icon.png").is_file():
        problems.append(f"{FOLDER}/icon.svg without the {FOLDER}/icon.png it needs")
    terminals = root.find("Terminals")
    if terminals is not None:
        problems += _terminal_problems(terminals, "", folder, causalities, claimed)
    return schema, problems


def fmi2_icon_problems(unzipdir: Path) -> list[str]:
    """An FMI 2 FMU's optional ``model.png``: a PNG if present."""
    path = unzipdir / "model.png"
    if not path.is_file():
        return []
    return [] if _is_png(path) else ["model.png is not a PNG"]
