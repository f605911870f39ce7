"""What an FMU under test is: its model, FMI version, interfaces, and its parameter values.

The harness reads this from the FMU's ``modelDescription.xml`` (through fmpy) and never from
the project's source: an FMU is a black box with the interface of docs/ARCHITECTURE.md.
"""

from __future__ import annotations

import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import fmpy
from fmpy.model_description import ModelDescription, ScalarVariable

from tmpjump.model.design import CREASE_LAWS
from tmpjump.model.jumper import Jumper
from tmpjump.errors import TMPJumpError
from tmpjump.fmi import interface
from tmpjump.fmi.archive_safety import UnsafeFMUError, check_fmu_archive

MODELS: tuple[str, ...] = tuple(interface.MODELS)
"""The models of the project (the interface table's list)."""
"""The model identifiers of docs/ARCHITECTURE.md the harness knows how to validate."""

PRESETS: tuple[str, ...] = ("nonlinear", "linear")
"""The two prototypes of the paper; the FMUs' start values are the first."""

DESIGN_PARAMETERS: tuple[str, ...] = tuple(
    v.name for v in interface.VARIABLES if v.causality == "parameter" and v.models == interface.BOTH)
"""The parameters both FMUs have, in the one parameter order (the interface table follows it)."""
JUMPER_PARAMETERS: tuple[str, ...] = ("u0", "g")


class HarnessError(TMPJumpError):
    """The harness cannot run on this input (not an FMU of ours, a tool missing, ...)."""


@dataclass
class FMUInfo:
    """One FMU under test.

    Attributes
    ----------
    path : Path
        The .fmu file.
    label : str
        ``<kind>/<model>``, e.g. ``fmi2/TMPJumper`` or ``python/TMPSpringDamper``.
    model : str
        ``TMPSpringDamper`` or ``TMPJumper``.
    description : ModelDescription
        fmpy's reading of modelDescription.xml.
    unzipdir : Path
        The extracted FMU (removed by :meth:`cleanup`).
    """

    path: Path
    label: str
    model: str
    description: ModelDescription
    unzipdir: Path
    variables: dict[str, ScalarVariable] = field(default_factory=dict)

    @property
    def fmi_major(self) -> int:
        return int(self.description.fmiVersion.split(".")[0])

    @property
    def interfaces(self) -> tuple[str, ...]:
        """``ME`` and/or ``CS``, as the FMU declares them."""
        out = []
        if self.description.modelExchange is not None:
            out.append("ME")
        if self.description.coSimulation is not None:
            out.append("CS")
        return tuple(out)

    def has(self, name: str) -> bool:
        return name in self.variables

    def cleanup(self) -> None:
        shutil.rmtree(self.unzipdir, ignore_errors=True)


def fmu_label(path: Path) -> str:
    """``<parent folder>/<file stem>``: ``build/fmus/fmi3/TMPJumper.fmu`` -> ``fmi3/TMPJumper``."""
    return f"{path.parent.name}/{path.stem}"


MAX_MODEL_DESCRIPTION_BYTES = 64 * 1024 * 1024
"""The largest modelDescription.xml read (uncompressed), bytes."""


def check_model_description_root(path: Path) -> None:
    """Raise HarnessError unless the archive's modelDescription.xml starts with an
    ``<fmiModelDescription>`` element that declares an FMI version 2 or 3.

    fmpy reads any XML file and fails on a wrong root with an AttributeError about ``None``;
    this says what the file is not. Only the first element is parsed.
    """
    try:
        with zipfile.ZipFile(path) as archive:
            try:
                info = archive.getinfo("modelDescription.xml")
            except KeyError:
                raise HarnessError(f"{path} is not an FMU: it holds no modelDescription.xml") from None
            if info.file_size > MAX_MODEL_DESCRIPTION_BYTES:
                raise HarnessError(f"{path}: its modelDescription.xml is {info.file_size:,} bytes; at most "
                                   f"{MAX_MODEL_DESCRIPTION_BYTES:,} are read")
            with archive.open(info) as xml:
                _, root = next(ET.iterparse(xml, events=("start",)))
    except HarnessError:
        raise
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
        raise HarnessError(f"{path} is not a readable FMU: {exc}") from exc
    except (ET.ParseError, StopIteration) as exc:
        raise HarnessError(f"{path} is not an FMU: its modelDescription.xml is not XML ({exc})") from None
    tag = root.tag.rsplit("}", 1)[-1]
    if tag != "fmiModelDescription":
        raise HarnessError(f"{path} is not an FMU: its modelDescription.xml has the root element <{tag}>, "
                           "not <fmiModelDescription>")
    version = root.get("fmiVersion") or ""
    if not version.startswith(("2.", "3.")):
        raise HarnessError(f"{path} is not an FMI 2 or FMI 3 FMU: its modelDescription.xml declares "
                           f"fmiVersion={version!r} (2.0 or 3.0 expected)")


def inspect_fmu(path: Path | str, models: tuple[str, ...] | None = MODELS) -> FMUInfo:
    """Read and extract one FMU.

    ``models``: the model names accepted (None: any FMU, e.g. for ``tmpjump linearize --fmu``).

    Raises
    ------
    HarnessError
        If the file is not a readable FMU, has an entry that would be extracted outside its folder
        (:mod:`tmpjump.fmi.archive_safety`), or its model is not one of ``models``.
    """
    path = Path(path)
    try:
        check_fmu_archive(path)  # a regular file of bounded size, checked before fmpy or libcosim extract anything
    except UnsafeFMUError as exc:
        raise HarnessError(str(exc)) from exc
    check_model_description_root(path)
    try:
        description = fmpy.read_model_description(str(path), validate=False)
    except Exception as exc:  # fmpy raises plain Exceptions for unreadable archives
        raise HarnessError(f"{path} is not a readable FMU: {exc}") from exc
    ids = [i.modelIdentifier for i in (description.modelExchange, description.coSimulation) if i is not None]
    if models is None:
        model = description.modelName
    else:
        model = description.modelName if description.modelName in models else next((i for i in ids if i in models),
                                                                                   None)
    if model is None:
        raise HarnessError(f"{path}: model {description.modelName!r} is not one of {', '.join(models or ())}")
    unzipdir = Path(tempfile.mkdtemp(prefix=f"harness_{path.stem}_"))
    fmpy.extract(str(path), str(unzipdir))
    return FMUInfo(path=path, label=fmu_label(path), model=model, description=description, unzipdir=unzipdir,
                   variables={v.name: v for v in description.modelVariables})


def crease_law_value(info: FMUInfo, law: str) -> int:
    """The FMU's value of ``crease_law``: an Enumeration item (native) or the Integer 0/1 (pythonfmu)."""
    var = info.variables["crease_law"]
    if var.type == "Enumeration" and var.declaredType is not None and var.declaredType.items:
        for item in var.declaredType.items:
            if item.name == law:
                return int(item.value)
        raise HarnessError(f"{info.label}: the crease_law enumeration has no item {law!r}")
    return CREASE_LAWS.index(law)


def parameter_values(info: FMUInfo, jumper: Jumper) -> dict[str, Any]:
    """Every parameter of the interface that the FMU has, set to ``jumper``'s values (SI).

    The jumper's initial compression ``u0`` is its release compression ``u_max``.
    """
    source = jumper.to_dict()
    source["u0"] = jumper.u_max
    names = DESIGN_PARAMETERS + (JUMPER_PARAMETERS if info.model == "TMPJumper" else ())
    out: dict[str, Any] = {}
    for name in names:
        if not info.has(name):
            continue
        if name == "crease_law":
            out[name] = crease_law_value(info, source[name])
        elif name == "N":
            out[name] = int(source[name])
        else:
            out[name] = float(source[name])
    return out


def xml_start_values(info: FMUInfo) -> dict[str, Any]:
    """The start values that modelDescription.xml declares for the parameters and inputs.

    An importer that uses the FMU out of the box sets these (fmpy's ``apply_default_start_values``
    is a no-op in fmpy 0.3, so the harness passes them explicitly): a start value in the XML that
    differs from the binary's own default then changes the simulation, as it would for a user.
    """
    out: dict[str, Any] = {}
    for v in info.description.modelVariables:
        if v.start is None or v.causality not in ("parameter", "input") or v.variability == "constant":
            continue
        if v.type == "Boolean":
            out[v.name] = str(v.start).lower() in ("true", "1")
        elif v.type in ("Integer", "Enumeration") or v.type.startswith(("Int", "UInt")):
            out[v.name] = int(v.start)
        else:
            out[v.name] = float(v.start)
    return out


def open_fmus(paths: list[Path]) -> tuple[list[FMUInfo], list[tuple[Path, str]]]:
    """Inspect every path; returns the FMUs and the (path, reason) of those that could not be read."""
    infos, problems = [], []
    for p in paths:
        try:
            infos.append(inspect_fmu(p))
        except HarnessError as exc:
            problems.append((Path(p), str(exc)))
    return infos, problems
