"""FMI 3 terminals and icons of the FMUs (tmpjump.fmi.terminals, tmpjump.fmi.icons) and their checks.

- The generated ``terminalsAndIcons.xml`` of both models validates against the schema fmpy ships
  (``fmi3TerminalsAndIcons.xsd``, read by xmlschema here and by lxml as a second reader); a file
  without a required attribute does not.
- Every member names a variable of the model with a causality its variableKind allows; a table
  naming a missing variable, or a local under ``signal``, is refused (the check can fail).
- The flange members carry MODEL.md's sign convention: the bellow pushes its plates apart with F,
  so the cut force on the bellow is +F at the lower plate (inflow) and -F at the upper (outflow);
  the built FMU confirms F > 0 for a compression u > 0.
- fmu_manipulation_toolbox's own terminal matching (``Terminal.connect``, bus rule) pairs the
  bellow's upper flange with the jumper's upper mass on member ``f``: F with F_ext.
- The built FMUs: FMI 3 carry the XML and the pictures where FMI 3 puts them, the harness's checks
  pass on them and fail on a tampered copy; FMI 2 (native and pythonfmu) carry ``model.png``.
- The icons: PNGs of the stated size, reproducible, drawn from the preset's geometry.
"""

from __future__ import annotations

import io
import math
import zipfile
from pathlib import Path

import pytest

from tmpjump.fmi import icons, interface, terminals
from tmpjump.harness import terminal_files


def _write(tmp_path: Path, model: str) -> Path:
    path = tmp_path / f"{model}.xml"
    path.write_text(terminals.terminals_and_icons_xml(model))
    return path


@pytest.mark.parametrize("model", list(interface.MODELS))
def test_generated_xml_validates_against_fmpys_schema(model: str, tmp_path: Path) -> None:
    from lxml import etree

    path = _write(tmp_path, model)
    assert terminal_files.schema_problems(path) == []
    schema = etree.XMLSchema(file=str(terminal_files.schema_path()))
    assert schema.validate(etree.parse(str(path))), schema.error_log
    # the check can fail: a terminal without its required matchingRule
    broken = tmp_path / "broken.xml"
    broken.write_text(path.read_text().replace(' matchingRule="bus"', "", 1))
    problems = terminal_files.schema_problems(broken)
    assert problems and "matchingRule" in problems[0]


def test_terminal_table_fits_the_interface_table(monkeypatch: pytest.MonkeyPatch) -> None:
    assert terminals.terminal_problems() == []
    spring = terminals.TERMINALS[interface.SPRING]
    bad = terminals.Terminal("bad", "bus", "_x", "", (terminals.Member("no_such", "a"),
                                                      terminals.Member("u", "a")), "parameters", (0, 0, 1, 1))
    monkeypatch.setitem(terminals.TERMINALS, interface.SPRING, spring + (bad,))
    problems = terminals.terminal_problems()
    assert any("no_such" in p for p in problems)
    assert any("member name a appears more than once" in p for p in problems)
    local = terminals.Terminal("local", "bus", "_x", "", (terminals.Member("der(y1)", "d"),), "parameters",
                               (0, 0, 1, 1))
    monkeypatch.setitem(terminals.TERMINALS, interface.JUMPER, terminals.TERMINALS[interface.JUMPER] + (local,))
    assert any("der(y1) is a local" in p for p in terminals.terminal_problems())


def test_every_input_and_output_is_in_a_terminal() -> None:
    for model in interface.MODELS:
        grouped = {m.variable for t in terminals.TERMINALS[model] for m in t.members}
        connectable = {v.name for v in interface.model_variables(model) if v.causality in ("input", "output")}
        assert connectable <= grouped, model


def test_flanges_carry_the_bellow_force_with_modelicas_sign() -> None:
    spring = {t.name: t for t in terminals.TERMINALS[interface.SPRING]}
    assert spring["flange_a"].kind.endswith("Translational.Interfaces.Flange_a")
    assert spring["flange_b"].kind.endswith("Translational.Interfaces.Flange_b")
    # F > 0 pushes the plates apart (MODEL.md): on the lower plate the outside pushes back up with +F
    # (the cut force on the bellow along the upward axis: a flow into it), on the upper plate down with -F.
    assert spring["flange_a"].members == (terminals.Member("F", "f", "inflow"),)
    assert spring["flange_b"].members == (terminals.Member("F", "f", "outflow"),)
    jumper = {t.name: t for t in terminals.TERMINALS[interface.JUMPER]}
    # F_ext > 0 pushes m2 down: the cut force on the jumper along the upward axis is -F_ext
    assert terminals.Member("F_ext", "f", "outflow") in jumper["upper_mass"].members
    assert {m.variable for m in jumper["upper_mass"].members} == {"y2", "v2", "F_ext"}
    assert {m.variable for m in jumper["lower_mass"].members} == {"y1", "v1"}


def _force_on_body(kind: str, value: float) -> float:
    """The force on the body connected at a flange, along the axis, from a force member's value:
    the body feels the reaction of the cut force on the FMU (an inflow is that cut force)."""
    return -value if kind == "inflow" else value


def test_the_built_fmus_follow_their_terminals_signs(native_fmus) -> None:
    """Run the FMI 3 FMUs: a compressed bellow pushes the body at flange_a down and the one at flange_b
    up (as a compressed spring must), and a positive F_ext pushes m2 down (MODEL.md)."""
    from fmpy import simulate_fmu

    spring = {t.name: t for t in terminals.TERMINALS[interface.SPRING]}
    F = simulate_fmu(str(native_fmus["fmi3/TMPSpringDamper"]), fmi_type="CoSimulation", start_values={"u": 0.005},
                     stop_time=0.01, output=["F"])["F"][-1]
    assert F > 0.0
    assert _force_on_body(spring["flange_a"].members[0].kind, F) < 0.0  # the lower body, pushed down
    assert _force_on_body(spring["flange_b"].members[0].kind, F) > 0.0  # the upper body, pushed up

    def v2_after(F_ext: float) -> float:
        return float(simulate_fmu(str(native_fmus["fmi3/TMPJumper"]), fmi_type="CoSimulation",
                                  start_values={"F_ext": F_ext, "u0": 0.0}, stop_time=0.01,
                                  output=["v2"])["v2"][-1])

    upper = {m.member_name: m for m in {t.name: t for t in terminals.TERMINALS[interface.JUMPER]}["upper_mass"].members}
    # the cut force on the jumper along the upward axis, from the member's kind: -F_ext for an outflow
    cut = -0.5 if upper["f"].kind == "outflow" else 0.5
    assert math.copysign(1.0, v2_after(0.5) - v2_after(0.0)) == math.copysign(1.0, cut)


def test_fmu_manipulation_toolbox_matches_the_flanges() -> None:
    """Its bus rule pairs members by memberName: the bellow's upper flange's f (F) with the jumper's F_ext."""
    from xml.etree import ElementTree

    from fmu_manipulation_toolbox.terminals import Terminals

    def parsed(model: str) -> dict:
        reader = Terminals.__new__(Terminals)
        reader.terminals = {}
        root = ElementTree.fromstring(terminals.terminals_and_icons_xml(model))
        for element in root.find("Terminals"):
            reader.add_terminal(element)
        return reader.terminals

    spring, jumper = parsed(interface.SPRING), parsed(interface.JUMPER)
    assert spring["flange_b"].connect(jumper["upper_mass"]) == [("F", "F_ext")]
    assert spring["compression"].connect(spring["compression"]) == [("u", "u"), ("u_dot", "u_dot")]


def _member_variables(fmu: Path) -> list[str]:
    from xml.etree import ElementTree

    with zipfile.ZipFile(fmu) as z:
        root = ElementTree.fromstring(z.read(terminals.XML_PATH))
    return [m.get("variableName", "") for m in root.iter("TerminalMemberVariable")]


@pytest.mark.parametrize("model", list(interface.MODELS))
def test_built_fmi3_fmus_carry_terminals_and_icons(native_fmus, model: str, tmp_path: Path) -> None:
    from tmpjump.harness.fmus import inspect_fmu
    from tmpjump.harness.static import terminals_checks

    fmu = native_fmus[f"fmi3/{model}"]
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
        assert z.read(terminals.XML_PATH).decode() == terminals.terminals_and_icons_xml(model)
    assert {"terminalsAndIcons/icon.png", "terminalsAndIcons/icon.svg"} <= names
    assert {f"terminalsAndIcons/{t.icon}.png" for t in terminals.TERMINALS[model]} <= names
    info = inspect_fmu(fmu)
    try:
        checks = terminals_checks(info)
        assert [c.measured for c in checks] == [0, 0], [c.detail for c in checks]
        # every member exists in the FMU's own model description with the table's causality
        for variable in _member_variables(fmu):
            assert info.variables[variable].causality == terminals.claimed_causalities(model)[variable]
    finally:
        info.cleanup()

    # the checks can fail: a member renamed, a picture missing
    tampered = tmp_path / fmu.name
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tampered, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == terminals.XML_PATH:
                data = data.replace(b'variableName="F', b'variableName="G', 1)
            if item.filename != "terminalsAndIcons/parameters.png":
                dst.writestr(item, data)
    info = inspect_fmu(tampered)
    try:
        detail = terminals_checks(info)[1].detail
        assert "is not in modelDescription.xml" in detail and "parameters.png is missing" in detail
    finally:
        info.cleanup()


def test_a_causality_other_than_claimed_is_reported(tmp_path: Path) -> None:
    folder = tmp_path / "fmu"
    (folder / "terminalsAndIcons").mkdir(parents=True)
    (folder / terminals.XML_PATH).write_text(terminals.terminals_and_icons_xml(interface.SPRING))
    for name, data in icons.icon_entries(interface.SPRING, 3).items():
        (folder / name).write_bytes(data)
    causalities = {v.name: v.causality for v in interface.model_variables(interface.SPRING)}
    claimed = terminals.claimed_causalities(interface.SPRING)
    assert terminal_files.terminals_and_icons_problems(folder, "3.0", causalities, claimed) == ([], [])
    causalities["u"] = "output"      # the FMU says output where the terminal table claims an input
    causalities["F"] = "local"       # and a local under inflow, which FMI 3 does not allow
    _, problems = terminal_files.terminals_and_icons_problems(folder, "3.0", causalities, claimed)
    assert any("u is a output in modelDescription.xml, the terminals' table says input" in p for p in problems)
    assert any("F is a local, which variableKind inflow does not allow" in p for p in problems)
    _, problems = terminal_files.terminals_and_icons_problems(folder, "3.1", causalities, claimed)
    assert any("fmiVersion" in p for p in problems)


def test_fmi2_fmus_carry_the_icon_as_model_png(native_fmus, python_fmus) -> None:
    expected = {m: icons.model_icon(m)[1] for m in interface.MODELS}
    for model in interface.MODELS:
        for fmu in (native_fmus[f"fmi2/{model}"], python_fmus[model]):
            with zipfile.ZipFile(fmu) as z:
                assert z.read("model.png") == expected[model], fmu
                assert terminals.XML_PATH not in z.namelist()  # FMI 2 has no terminals


@pytest.mark.parametrize("model", list(interface.MODELS))
def test_icons_are_reproducible_pngs_of_the_stated_size(model: str) -> None:
    from matplotlib.image import imread

    svg_text, png_bytes = icons.model_icon(model)
    assert icons.model_icon(model) == (svg_text, png_bytes)
    image = imread(io.BytesIO(png_bytes))
    assert image.shape == (icons.ICON_PIXELS, icons.ICON_PIXELS, 4)
    assert image[0, 0, 3] == 0.0  # transparent background (FMI: "transparent ... files are wanted")
    assert image[:, :, 3].max() == 1.0
    from xml.etree import ElementTree

    root = ElementTree.fromstring(svg_text)
    drawn = root.findall(".//{http://www.w3.org/2000/svg}polygon") + \
        root.findall(".//{http://www.w3.org/2000/svg}polyline")
    assert len(drawn) == len(icons.MODEL_DRAWINGS[model]())


def test_the_drawn_bellow_is_the_presets() -> None:
    from tmpjump.model.presets import preset_jumper

    design = preset_jumper("nonlinear").design
    g = icons.bellow_geometry("nonlinear")
    assert g.cells == design.N == 8
    # H0 = N d sin(theta_M0) (MODEL.md), written out here
    assert math.isclose(g.height, design.N * design.d * math.sin(design.theta_M0), rel_tol=1e-12)
    assert math.isclose(g.height, 8 * 0.0342 * math.sin(math.radians(60.0)), rel_tol=1e-12)
    # the drawing has one outward fold per cell on each side
    outline = icons.spring_damper_drawing()[2]
    assert len(outline.points) == 2 * (2 * design.N + 1)


def test_readme_pictures_are_the_generated_ones() -> None:
    root = Path(__file__).resolve().parents[1] / "docs" / "img"
    for model in interface.MODELS:
        assert (root / f"{model}.svg").read_text() == icons.overview_svg(model), \
            "run tools/draw_icons.py to redraw docs/img"
        assert (root / f"{model}.png").is_file()


def test_tool_draws_into_a_folder(tmp_path: Path) -> None:
    import runpy
    import sys

    script = Path(__file__).resolve().parents[1] / "tools" / "draw_icons.py"
    argv = sys.argv
    sys.argv = [str(script), "--out", str(tmp_path)]
    try:
        runpy.run_path(str(script), run_name="__main__")
    finally:
        sys.argv = argv
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        f"{m}.{ext}" for m in interface.MODELS for ext in ("svg", "png"))


def test_connect_applies_each_sides_rule_and_kirchhoffs_signs() -> None:
    spring = {t.name: t for t in terminals.TERMINALS[interface.SPRING]}
    jumper = {t.name: t for t in terminals.TERMINALS[interface.JUMPER]}
    # bus: only the members both have (f); two outflows meet with opposite values: F_ext = -F
    (pair,) = terminals.connect(spring["flange_b"], jumper["upper_mass"])
    assert (pair[0].variable, pair[1].variable) == ("F", "F_ext")
    assert terminals.value_sign(*pair) == -1.0
    assert terminals.value_sign(spring["flange_a"].members[0], spring["flange_b"].members[0]) == 1.0
    # plug: the compression terminal connects only where both of its members find a partner
    half = terminals.Terminal("half", "bus", "_x", "", (terminals.Member("u", "u"),), "signal_output", (0, 0, 1, 1))
    assert terminals.connect(spring["compression"], half) == []
    assert terminals.connect(half, spring["compression"]) == []
    assert len(terminals.connect(spring["compression"], spring["compression"])) == 2
