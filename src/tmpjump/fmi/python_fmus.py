"""Build the pythonfmu FMUs: ``python/TMPSpringDamper.fmu`` and ``python/TMPJumper.fmu`` (FMI 2 CS).

Steps, for each model:

1. stage the sources in a temporary directory: the slave script (``fmu_src/pythonfmu/<Model>.py``),
   the shared slave modules ``tmpjump_slave.py`` and ``tmpjump_interface.py``, and a clean copy of
   the ``tmpjump`` package (no byte code), so that the FMU carries every file of ours it needs and
   runs wherever Python with numpy and scipy is installed;
2. run ``python -m pythonfmu build`` on it in a subprocess (so that the builder's imports do not
   leak into the calling process), with FMU state handling and serialization enabled, and put
   the wrapper binary compiled from pythonfmu's sources with our fixes
   (:mod:`tmpjump.fmi.pythonfmu_wrapper`) in place of pythonfmu's ``binaries/linux64`` one;
3. write ``modelDescription.xml`` from the interface table (:mod:`tmpjump.fmi.interface`, the
   table of every tmpjump FMU, as ``tmpjump_interface`` maps it for pythonfmu) with the writer the
   native FMUs use (:mod:`tmpjump.fmi.description_xml`): descriptions, SI units with
   ``UnitDefinitions`` and display units, min/max, exact (shortest round-trip) start values, a
   complete ``ModelStructure`` (pythonfmu writes no ``InitialUnknowns``, which fmpy's validator
   rejects), a GUID derived from the content and no generation date; from pythonfmu's own file
   only its CoSimulation capabilities, log categories and root attributes are kept;
4. write the FMU as a reproducible zip (sorted entries, fixed time stamps): re-running the build
   on the same sources gives byte-identical files;
5. check the result with ``fmpy.validation.validate_fmu``; any problem fails the build.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from types import ModuleType
from typing import Any

from tmpjump.fmi import description_xml
from tmpjump.fmi import icons
from tmpjump.fmi import interface as fmu_interface
from tmpjump.fmi import pythonfmu_wrapper
from tmpjump.fmi.fmu_archive import write_fmu_archive
from tmpjump.errors import TMPJumpError
from tmpjump.paths import PACKAGE_DIR, fmu_src_dir

SLAVE_MODULES: tuple[str, ...] = ("tmpjump_interface.py", "tmpjump_slave.py")
BUILD_TIMEOUT_S = 600.0

_GUID_NAMESPACE = uuid.UUID("6f0c0eb1-cde4-50d4-8a5e-7c3a2b1f0e11")
_NO_GUID = "{00000000-0000-0000-0000-000000000000}"


def build(out_dir: Path) -> list[Path]:
    """Build both pythonfmu FMUs into ``out_dir/python/``.

    Parameters
    ----------
    out_dir : Path
        Root of the FMU outputs (``build/fmus`` by default).

    Returns
    -------
    list of Path
        ``out_dir/python/TMPSpringDamper.fmu`` and ``out_dir/python/TMPJumper.fmu``.

    Raises
    ------
    TMPJumpError
        If pythonfmu (with an export library for this platform) or fmpy is missing, if pythonfmu
        fails, or if the finished FMU does not validate.
    """
    _check_tools()
    problems = fmu_interface.table_problems()
    if problems:
        raise TMPJumpError("the FMU interface table tmpjump.fmi.interface is inconsistent: " + "; ".join(problems))
    target = Path(out_dir) / "python"
    target.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    wrapper = pythonfmu_wrapper.build_wrapper()
    with tempfile.TemporaryDirectory(prefix="tmpjump-pythonfmu-") as tmp:
        stage = _stage_sources(fmu_src_dir(), Path(tmp) / "stage")
        interface = _load_interface(stage / "tmpjump_interface.py")
        for name in fmu_interface.MODELS:
            raw = _run_pythonfmu(stage, name, Path(tmp) / "raw")
            fmu = target / f"{name}.fmu"
            binaries = {f"binaries/{pythonfmu_wrapper.PLATFORM_DIR}/{name}.so": wrapper}
            write_fmu_archive(fmu, _finished_entries(raw, name, interface.VARIABLES[name], interface.UNITS,
                                                       binaries))
            _validate(fmu)
            written.append(fmu)
    return written


# -- tools -------------------------------------------------------------------------------------
def _check_tools() -> None:
    """Raise TMPJumpError unless pythonfmu (with a binary for this platform) and fmpy are installed."""
    if importlib.util.find_spec("pythonfmu") is None:
        raise TMPJumpError("building the Python FMUs needs pythonfmu, which is not installed "
                           "(pip install 'pythonfmu>=0.6.5,<0.7.1')")
    from importlib.metadata import version

    from pythonfmu.builder import FmuBuilder

    pythonfmu_version = version("pythonfmu")
    from pythonfmu.osutil import get_platform

    if not FmuBuilder.has_binary():
        raise TMPJumpError(f"pythonfmu {pythonfmu_version} has no FMI export library for this platform "
                           f"({get_platform()}); the Python FMUs cannot be built here")
    if importlib.util.find_spec("fmpy") is None:
        raise TMPJumpError("building the Python FMUs needs fmpy to validate them, which is not installed "
                           "(pip install 'fmpy>=0.3.20,<0.4')")


# -- staging and pythonfmu ---------------------------------------------------------------------
def _stage_sources(src: Path, stage: Path) -> Path:
    """Copy the slave scripts, the shared slave modules and the tmpjump package to ``stage``."""
    slaves = src / "pythonfmu"
    needed = [slaves / f"{n}.py" for n in fmu_interface.MODELS] + [slaves / m for m in SLAVE_MODULES]
    missing = [str(p) for p in needed if not p.is_file()]
    if missing:
        raise TMPJumpError("the pythonfmu slave sources are incomplete: missing " + ", ".join(missing))
    stage.mkdir(parents=True)
    for path in needed:
        shutil.copy2(path, stage / path.name)
    shutil.copytree(PACKAGE_DIR, stage / "tmpjump",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.pyo", "harness", "fmu_src"))
    return stage


def _load_interface(path: Path) -> ModuleType:
    """Import the staged interface table under a private module name."""
    spec = importlib.util.spec_from_file_location("_tmpjump_fmu_interface_build", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while it executes
    try:
        spec.loader.exec_module(module)
    finally:
        sys.modules.pop(spec.name, None)
    return module


def _run_pythonfmu(stage: Path, name: str, raw_dir: Path) -> Path:
    """Run ``pythonfmu build`` for one model in a subprocess; return the raw FMU."""
    raw_dir.mkdir(exist_ok=True)
    command = [sys.executable, "-m", "pythonfmu", "build", "-f", str(stage / f"{name}.py"),
               "-d", str(raw_dir), "--handle-state", "--serialize-state",
               *[str(stage / m) for m in SLAVE_MODULES], str(stage / "tmpjump")]
    env = dict(os.environ)
    # The staged tmpjump, not an installed one, is what pythonfmu introspects and packs.
    env["PYTHONPATH"] = os.pathsep.join([str(stage), *filter(None, [env.get("PYTHONPATH")])])
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    try:
        done = subprocess.run(command, cwd=stage.parent, env=env, capture_output=True, text=True,
                              timeout=BUILD_TIMEOUT_S)
    except subprocess.TimeoutExpired as exc:
        raise TMPJumpError(f"pythonfmu build of {name} did not finish within {BUILD_TIMEOUT_S:.0f} s") from exc
    fmu = raw_dir / f"{name}.fmu"
    if done.returncode != 0 or not fmu.is_file():
        tail = (done.stderr or done.stdout).strip().splitlines()[-15:]
        raise TMPJumpError(f"pythonfmu build of {name} failed (exit {done.returncode}): " + " | ".join(tail))
    return fmu


# -- modelDescription.xml ----------------------------------------------------------------------
def _typed_attributes(spec: Any, units: dict[str, Any]) -> dict[str, Any]:
    """The type element's attributes of one variable (FMI order: unit, displayUnit, min, max, start)."""
    attributes: dict[str, Any] = {}
    if spec.unit:
        if spec.unit not in units:
            raise TMPJumpError(f"unit {spec.unit!r} of {spec.name} has no definition")
        attributes["unit"] = spec.unit
        if spec.display_unit:
            if spec.display_unit not in dict(units[spec.unit].display):
                raise TMPJumpError(f"display unit {spec.display_unit!r} of {spec.name} is not defined")
            attributes["displayUnit"] = spec.display_unit
    attributes["min"] = description_xml.bound_text(spec.type, spec.min)
    attributes["max"] = description_xml.bound_text(spec.type, spec.max)
    if spec.initial != "calculated":
        attributes["start"] = description_xml.start_text(spec.type, spec.start)
    return attributes


def _check_pythonfmu_variables(root: ET.Element, variables: list[Any]) -> None:
    """pythonfmu must have written our variables: names, value references, causality, variability, type."""
    model_variables = root.find("ModelVariables")
    nodes = [] if model_variables is None else list(model_variables)
    names = [n.get("name") for n in nodes]
    if names != [v.name for v in variables]:
        raise TMPJumpError(f"pythonfmu wrote the variables {names}, expected {[v.name for v in variables]}")
    for i, (node, spec) in enumerate(zip(nodes, variables)):
        if node.get("valueReference") != str(i):
            raise TMPJumpError(f"variable {spec.name} has value reference {node.get('valueReference')}, "
                               f"expected {i}")
        for key in ("causality", "variability"):
            if node.get(key) != getattr(spec, key):
                raise TMPJumpError(f"pythonfmu wrote {key}={node.get(key)!r} for {spec.name}, "
                                   f"expected {getattr(spec, key)!r}")
        if node[0].tag != spec.type:
            raise TMPJumpError(f"pythonfmu wrote a {node[0].tag} for {spec.name}, expected {spec.type}")


def model_description(pythonfmu_xml: bytes, model: str, variables: list[Any], units: dict[str, Any],
                      guid: str) -> str:
    """The pythonfmu FMU's modelDescription.xml, written from the interface table by the project's
    one model-description writer (:mod:`tmpjump.fmi.description_xml`).

    From pythonfmu's own file it keeps what pythonfmu decides: the root's attributes (no generation
    date, for reproducible builds), the CoSimulation capabilities and the log categories its wrapper
    answers to; it checks that pythonfmu registered exactly our variables.

    Parameters
    ----------
    pythonfmu_xml : bytes
        The file written by pythonfmu.
    model : str
        The model (a key of :data:`tmpjump.fmi.interface.MODELS`).
    variables : list of tmpjump_interface.Var
        The FMU's interface in value-reference order.
    units : dict
        ``tmpjump_interface.UNITS`` (:data:`tmpjump.fmi.interface.UNITS`).
    guid : str
        The GUID to write.
    """
    root = ET.fromstring(pythonfmu_xml)
    _check_pythonfmu_variables(root, variables)
    head = {k: v for k, v in root.attrib.items() if k != "generationDateAndTime"}
    head["guid"] = guid
    head["generationTool"] = f"{head.get('generationTool', 'PythonFMU')} + tmpjump.fmi.python_fmus"
    cosim = root.find("CoSimulation")
    if cosim is None or len(cosim):
        raise TMPJumpError("pythonfmu wrote no CoSimulation element, or one with children")
    categories = [(c.get("name", ""), c.get("description")) for c in root.iterfind("LogCategories/Category")]
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', f"<fmiModelDescription {description_xml.attrs(**head)}>",
             f"  {description_xml.tag('CoSimulation', **dict(cosim.attrib))}",
             *description_xml.unit_definitions(variables), *description_xml.log_categories(categories),
             description_xml.default_experiment(fmu_interface.MODELS[model]), "  <ModelVariables>"]
    index = {v.name: i + 1 for i, v in enumerate(variables)}
    for i, spec in enumerate(variables):
        lines += description_xml.scalar_variable_fmi2(
            i + 1, dict(name=spec.name, valueReference=str(i), description=spec.description,
                        causality=spec.causality, variability=spec.variability, initial=spec.initial),
            spec.type, _typed_attributes(spec, units))
    lines.append("  </ModelVariables>")
    # the outputs with their direct input dependencies ("" for none: FMI 2, 2.2.8)
    lines += description_xml.model_structure_fmi2(
        [(index[v.name], " ".join(str(index[d]) for d in v.depends_on)) for v in variables if v.causality == "output"],
        [], [index[v.name] for v in variables
             if v.causality == "calculatedParameter" or (v.causality == "output" and v.initial == "calculated")])
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"


def _finished_entries(raw_fmu: Path, model: str, variables: list[Any], units: dict[str, Any],
                      binaries: dict[str, bytes]) -> dict[str, bytes]:
    """The archive members of the finished FMU of ``model``: pythonfmu's files with our ``binaries``
    in place of its own (:mod:`tmpjump.fmi.pythonfmu_wrapper`), the icon, and our description."""
    with zipfile.ZipFile(raw_fmu) as archive:
        entries = {i.filename: archive.read(i) for i in archive.infolist()
                   if not i.is_dir() and "__pycache__" not in i.filename and not i.filename.endswith(".pyc")}
    unknown = sorted(set(binaries) - set(entries))
    if unknown:
        raise TMPJumpError(f"pythonfmu wrote no {', '.join(unknown)} to replace in {raw_fmu.name}")
    entries.update(binaries)
    entries.update(icons.icon_entries(model, 2))  # FMI 2 importers read the icon from model.png
    raw = entries.pop("modelDescription.xml")
    # GUID from the content: the same sources give the same GUID, any change gives another.
    digest = hashlib.sha256(model_description(raw, model, variables, units, _NO_GUID).encode())
    for name in sorted(entries):
        digest.update(name.encode() + b"\0" + entries[name])
    guid = "{" + str(uuid.uuid5(_GUID_NAMESPACE, digest.hexdigest())) + "}"
    entries["modelDescription.xml"] = model_description(raw, model, variables, units, guid).encode()
    # The wrapper's fmi2Instantiate refuses any other GUID; it reads this file because importers
    # need not extract modelDescription.xml. Derived from the rest, it adds nothing to the digest.
    entries[pythonfmu_wrapper.GUID_RESOURCE] = (guid + "\n").encode()
    return entries


def _validate(fmu: Path) -> None:
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(fmu))
    if problems:
        raise TMPJumpError(f"{fmu.name} does not validate ({len(problems)} problems): " + "; ".join(problems))
