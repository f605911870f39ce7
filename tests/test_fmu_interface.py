"""One interface in every FMU: the pythonfmu and the native FMI 2 FMU of each model agree.

Both kinds are generated from ``tmpjump.fmi.interface``; this module checks the *built* files
(``modelDescription.xml`` read as XML, not the table), so a builder that drops or rewrites an
attribute is caught. For every variable the two have in common: causality, variability,
initial, unit, displayUnit, min, max, start and description are the same. The one allowed
difference is an Enumeration of the native FMU written as an Integer by pythonfmu (which has no
enumerations): then the Integer's min/max are the item values and its description is the
native one followed by the item list. The native FMU may have more variables only where they
are Model Exchange only (locals: derivatives and event indicators).

The ``liftoff`` parameter of the pythonfmu jumper is checked to do what its description says,
against the independent oracle (tests/oracle_model.py).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

import oracle_model as oracle
import pytest

MODELS = ("TMPSpringDamper", "TMPJumper")
COMPARED = ("causality", "variability", "initial", "description")
NUMBERS = ("min", "max", "start")


class Description:
    """The parts of one FMI 2 modelDescription.xml that the comparison needs, straight from the XML."""

    def __init__(self, fmu: Path) -> None:
        with zipfile.ZipFile(fmu) as archive:
            self.root = ET.fromstring(archive.read("modelDescription.xml"))
        self.variables: dict[str, dict[str, Any]] = {}
        self.names: list[str] = []
        for node in self.root.find("ModelVariables"):
            typed = node[0]
            row = {key: node.get(key) for key in COMPARED}
            row.update(type=typed.tag, **{key: typed.get(key) for key in ("unit", "displayUnit", "declaredType",
                                                                           *NUMBERS)})
            self.variables[node.get("name")] = row
            self.names.append(node.get("name"))
        self.units = {u.get("name"): u for u in self.root.find("UnitDefinitions")}
        self.enumerations: dict[str, list[tuple[int, str]]] = {}
        types = self.root.find("TypeDefinitions")
        for simple in [] if types is None else types:
            items = simple.find("Enumeration")
            if items is not None:
                self.enumerations[simple.get("name")] = [(int(i.get("value")), i.get("name")) for i in items]

    def output_dependencies(self) -> dict[str, set[str]]:
        """ModelStructure/Outputs: output name -> the names it depends on (index = 1-based position)."""
        out = {}
        for unknown in self.root.find("ModelStructure").find("Outputs"):
            name = self.names[int(unknown.get("index")) - 1]
            out[name] = {self.names[int(i) - 1] for i in (unknown.get("dependencies") or "").split()}
        return out

    def display_factor(self, unit: str, display: str) -> float | None:
        for node in self.units[unit].findall("DisplayUnit"):
            if node.get("name") == display:
                return float(node.get("factor"))
        return None


def _same_number(a: str | None, b: str | None) -> bool:
    if a is None or b is None:
        return a is b
    if a in ("true", "false") or b in ("true", "false"):
        return a == b
    return float(a) == float(b)  # written as "1000.0" by one builder, "1000" by the other: same double


@pytest.fixture(scope="module")
def descriptions(python_fmus: dict[str, Path], native_fmus: dict[str, Path]) -> dict[str, tuple[Description, Description]]:
    """(pythonfmu, native FMI 2) model descriptions by model."""
    return {m: (Description(python_fmus[m]), Description(native_fmus[f"fmi2/{m}"])) for m in MODELS}


def _differences(py: dict[str, Any], native: dict[str, Any], enumeration: list[tuple[int, str]] | None) -> list[str]:
    """Every attribute in which a pythonfmu variable differs from its native twin."""
    problems = []
    expected = dict(native)
    if enumeration is not None:  # the allowed difference: Enumeration -> Integer
        values = [value for value, _ in enumeration]
        expected.update(type="Integer", declaredType=None, min=str(min(values)), max=str(max(values)))
        listed = py["description"] or ""
        if not listed.startswith(native["description"] + ": ") or \
                not all(f"{value} = {name}" in listed for value, name in enumeration):
            problems.append(f"description {listed!r} is not {native['description']!r} + the items {enumeration}")
        expected["description"] = py["description"]
    for key in ("type", "declaredType", "unit", "displayUnit", *COMPARED):
        if py[key] != expected[key]:
            problems.append(f"{key}: pythonfmu {py[key]!r}, native {expected[key]!r}")
    for key in NUMBERS:
        if not _same_number(py[key], expected[key]):
            problems.append(f"{key}: pythonfmu {py[key]!r}, native {expected[key]!r}")
    return problems


def test_the_table_is_consistent() -> None:
    from tmpjump.fmi.interface import table_problems

    assert table_problems() == []


@pytest.mark.parametrize("model", MODELS)
def test_common_variables_agree(descriptions, model: str) -> None:
    py, native = descriptions[model]
    assert set(py.variables) <= set(native.variables), set(py.variables) - set(native.variables)
    extra = {n for n in native.variables if n not in py.variables}
    assert all(native.variables[n]["causality"] == "local" for n in extra), extra  # ME only
    problems = {}
    for name, row in py.variables.items():
        twin = native.variables[name]
        enumeration = native.enumerations[twin["declaredType"]] if twin["type"] == "Enumeration" else None
        found = _differences(row, twin, enumeration)
        if found:
            problems[name] = found
    assert problems == {}


@pytest.mark.parametrize("model", MODELS)
def test_units_and_display_units_agree(descriptions, model: str) -> None:
    py, native = descriptions[model]
    for name, row in py.variables.items():
        if row["unit"] is None:
            continue
        base = [dict(d.find("BaseUnit").attrib) for d in (py.units[row["unit"]], native.units[row["unit"]])]
        assert base[0] == base[1], (name, row["unit"])
        if row["displayUnit"] is not None:
            factors = [d.display_factor(row["unit"], row["displayUnit"]) for d in (py, native)]
            assert factors[0] is not None and factors[0] == factors[1], (name, row["displayUnit"], factors)


@pytest.mark.parametrize("model", MODELS)
def test_model_level_attributes_agree(descriptions, model: str) -> None:
    py, native = descriptions[model]
    assert py.root.get("description") == native.root.get("description")
    experiments = [d.root.find("DefaultExperiment").attrib for d in (py, native)]
    assert set(experiments[0]) == set(experiments[1])
    for key in experiments[0]:
        assert float(experiments[0][key]) == float(experiments[1][key]), key


@pytest.mark.parametrize("model", MODELS)
def test_output_dependencies_on_inputs_agree(descriptions, model: str) -> None:
    """pythonfmu (Co-Simulation, no states) declares the input dependencies; the native FMU the same plus states."""
    py, native = descriptions[model]
    inputs = {n for n, row in native.variables.items() if row["causality"] == "input"}
    native_deps = {name: deps & inputs for name, deps in native.output_dependencies().items()}
    assert py.output_dependencies() == native_deps


def test_pythonfmu_jumper_has_the_liftoff_criterion(python_fmus: dict[str, Path]) -> None:
    """liftoff = 0 (contact force) and 1 (spring only) lift off when the oracle says, 2 is refused."""
    from fmpy import simulate_fmu

    times = {}
    for value, criterion in ((0, "contact-force"), (1, "spring-only")):
        result = simulate_fmu(str(python_fmus["TMPJumper"]), stop_time=0.05, step_size=0.01, output_interval=0.01,
                              start_values={"liftoff": value}, output=["t_liftoff", "jumps"])
        expected = oracle.jump({**oracle.PRESETS["nonlinear"], "liftoff": criterion})["t_liftoff"]
        assert int(result["jumps"][-1]) == 1
        times[value] = float(result["t_liftoff"][-1])
        # 1e-6: the solver tolerances (rtol 1e-10) and the oracle's quadrature, as in test_python_fmus.py
        assert times[value] == pytest.approx(expected, rel=1e-6), criterion
    # the spring alone pulls later than spring plus damper: about 1 % here, far above the tolerance
    assert times[1] > 1.005 * times[0]
    from test_python_fmu_behaviour import refused_simulation

    done = refused_simulation(python_fmus["TMPJumper"], {"liftoff": 2})  # invalid: Error, logged
    assert "RAISED FMICallException fmi2ExitInitializationMode failed with status 3" in done.stdout, done.stdout
    assert "invalid liftoff = 2" in done.stdout
