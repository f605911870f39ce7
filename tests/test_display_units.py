"""Display units: every factor of every FMU against physical constants, and the ``(value, unit)`` path.

The expected factors and base units are written here from their definitions (1 m = 1000 mm,
1 kg = 1000 g, 1 s = 1000 ms, 1 rad = 180/pi deg), not read from the package's unit table, and
checked in the model description of each FMU kind (native FMI 2 and FMI 3, pythonfmu) for both
models. Then fmpy's ``start_values={"m1": (17.7, "g")}`` path, which divides by the FMU's own
factor, must hand the model the SI value (0.0177 kg) for every parameter and input with a display
unit, and the model must compute with it (H0 = N d sin theta_M0, theta_M of the spring-damper by
eq. 2, from the same numbers converted here). The Python side's messages (bounds.Bound, the C
glue's range check) must show the same display values.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description, simulate_fmu

# FMI: display value = factor * SI value + offset. From the definitions of the units.
DISPLAY_FACTORS = {
    ("m", "mm"): 1000.0,
    ("m/s", "mm/s"): 1000.0,
    ("s", "ms"): 1000.0,
    ("kg", "g"): 1000.0,
    ("rad", "deg"): 180.0 / math.pi,
}
# SI base-unit exponents of every unit the FMUs use.
BASE_UNITS = {
    "s": {"s": 1}, "m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2}, "rad": {"rad": 1},
    "kg": {"kg": 1}, "N": {"kg": 1, "m": 1, "s": -2}, "N/m": {"kg": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1},
    "N/rad": {"kg": 1, "m": 1, "s": -2, "rad": -1}, "J": {"kg": 1, "m": 2, "s": -2},
}
# The conventional display unit of each SI unit that has one (lengths in mm, angles in deg, ...).
DISPLAY_OF = {unit: display for unit, display in DISPLAY_FACTORS}

# The nonlinear prototype in the user's units (MODEL.md "Presets"), for the (value, unit) path.
USER_VALUES = {
    "alpha": 30.0, "c": 21.1, "d": 34.2, "l": 39.9, "m": 23.2, "theta_M0": 60.0, "theta_1": 38.0,
    "theta_2": 70.0, "m1": 17.7, "m2": 17.6, "u_max": 110.0, "u0": 110.0, "u": 50.0, "u_dot": 120.0,
}

KINDS = ["fmi2/TMPJumper", "fmi2/TMPSpringDamper", "fmi3/TMPJumper", "fmi3/TMPSpringDamper",
         "python/TMPJumper", "python/TMPSpringDamper"]


class _FMUs:
    """The FMU of a kind; the pythonfmu ones are built only when a test asks for one."""

    def __init__(self, request: pytest.FixtureRequest) -> None:
        self.request = request

    def __getitem__(self, kind: str) -> Path:
        folder, name = kind.split("/")
        if folder == "python":
            return self.request.getfixturevalue("python_fmus")[name]
        return self.request.getfixturevalue("native_fmus")[kind]


@pytest.fixture()
def fmus(request: pytest.FixtureRequest) -> _FMUs:
    return _FMUs(request)


def _unit_definitions(fmu: Path) -> ET.Element:
    with zipfile.ZipFile(fmu) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    units = root.find("UnitDefinitions")
    assert units is not None
    return units


@pytest.mark.parametrize("kind", KINDS)
def test_every_display_unit_factor_is_the_physical_one(fmus, kind) -> None:
    seen = set()
    for unit in _unit_definitions(fmus[kind]):
        name = unit.get("name")
        base = unit.find("BaseUnit")
        exponents = {k: int(v) for k, v in (base.attrib if base is not None else {}).items()
                     if k not in ("factor", "offset")}
        assert exponents == BASE_UNITS[name], (kind, name, exponents)
        assert float((base.attrib if base is not None else {}).get("factor", 1.0)) == 1.0  # SI itself
        for display in unit.findall("DisplayUnit"):
            key = (name, display.get("name"))
            assert key in DISPLAY_FACTORS, (kind, key)
            assert float(display.get("factor")) == pytest.approx(DISPLAY_FACTORS[key], rel=1e-15), (kind, key)
            assert float(display.get("offset", 0.0)) == 0.0, (kind, key)
            seen.add(key)
    assert ("kg", "g") in seen and ("m", "mm") in seen and ("rad", "deg") in seen


@pytest.mark.parametrize("kind", KINDS)
def test_every_variable_shows_its_quantity_in_the_conventional_unit(fmus, kind) -> None:
    """Lengths in mm, speeds in mm/s, angles in deg, masses in g, times in ms (where displayed)."""
    md = read_model_description(str(fmus[kind]))
    shown = 0
    for v in md.modelVariables:
        if v.displayUnit:
            assert v.displayUnit == DISPLAY_OF[v.unit], (kind, v.name, v.unit, v.displayUnit)
            shown += 1
        elif v.unit in ("m", "kg", "rad") and v.causality == "parameter":
            pytest.fail(f"{kind}: parameter {v.name} in {v.unit} has no display unit")
    assert shown >= 12


def _settable_with_display_unit(fmu: Path) -> list[str]:
    md = read_model_description(str(fmu))
    return [v.name for v in md.modelVariables
            if v.displayUnit and v.causality in ("parameter", "input") and v.variability != "constant"]


@pytest.mark.parametrize("kind", KINDS)
def test_start_values_in_display_units_reach_the_model_in_si(fmus, kind) -> None:
    """("m1", (17.7, "g")) gives m1 = 0.0177 kg, and so for every parameter and input with a display
    unit; the model computes with them (H0 = N d sin theta_M0; the spring-damper's theta_M, eq. 2)."""
    fmu = fmus[kind]
    names = _settable_with_display_unit(fmu)
    assert {"m1", "m2", "c", "alpha"} <= set(names)
    md = read_model_description(str(fmu))
    display = {v.name: v.displayUnit for v in md.modelVariables}
    start = {name: (USER_VALUES[name], display[name]) for name in names}
    if "u0" in start:
        del start["u0"]  # the released jumper starts at u_max; u0 would start another experiment
    spring_damper = "SpringDamper" in kind
    output = list(start) + ["H0"] + (["theta_M"] if spring_damper else [])
    result = simulate_fmu(str(fmu), fmi_type="CoSimulation", start_values=start, output=output,
                          stop_time=0.01, output_interval=0.01)
    first = result[0]
    expected_si = {name: USER_VALUES[name] / DISPLAY_FACTORS[(v_unit, display[name])]
                   for name in start for v_unit in [next(v.unit for v in md.modelVariables if v.name == name)]}
    assert expected_si["m1"] == 0.0177  # the example, by the test's own factor
    for name, value in expected_si.items():
        assert float(first[name]) == pytest.approx(value, rel=1e-15), (kind, name)
    deg = math.pi / 180.0
    H0 = 8 * 34.2e-3 * math.sin(60.0 * deg)
    assert float(first["H0"]) == pytest.approx(H0, rel=1e-14), kind
    if spring_damper:   # eq. 2 at u = 50 mm: sin(theta_M) = sin(theta_M0) - u / (N d)
        assert float(first["theta_M"]) == pytest.approx(math.asin(math.sin(60.0 * deg) - 50e-3 / (8 * 34.2e-3)),
                                                        rel=1e-13), kind


def test_a_native_fmu_reports_a_bad_mass_in_grams(fmus) -> None:
    """The C glue's range check shows the value and the range in the display unit too (factor 1000)."""
    messages: list[str] = []

    def logger(component, instance, status, category, message) -> None:  # noqa: ANN001 - fmpy's callback
        messages.append(message.decode() if isinstance(message, bytes) else str(message))

    with pytest.raises(Exception):
        simulate_fmu(str(fmus["fmi2/TMPJumper"]), start_values={"m1": (-5.0, "g")}, stop_time=0.01,
                     logger=logger, debug_logging=True)
    text = " ".join(messages)
    from tmpjump.model.bounds import PARAMETER_BOUNDS as BOUNDS  # the range in SI only; shown here by the test

    low, high = BOUNDS["m1"].min * 1000.0, BOUNDS["m1"].max * 1000.0
    assert "-0.0050000000000000001 kg (-5 g)" in text, text
    assert f"{low:.9g} g <= m1 <= {high:.9g} g" in text, text


@pytest.mark.parametrize("name, value, shown", [
    ("alpha", 30.0 * math.pi / 180.0, "(30 deg)"),
    ("c", 0.0211, "(21.1 mm)"),
    ("m1", 0.0177, "(17.7 g)"),
])
def test_python_messages_show_the_display_value(name, value, shown) -> None:
    from tmpjump.model.bounds import PARAMETER_BOUNDS as BOUNDS

    assert BOUNDS[name].shown(value).endswith(shown)
    text = BOUNDS[name].allowed
    low = {"alpha": "1 deg", "c": "0.1 mm", "m1": "0.1 g"}[name]
    assert text.startswith(f"{low} <= {name} <= "), text
