"""``tmpjump ssp``: the jumper system as an SSP 1.0 archive.

- The .ssd and every .ssv validate against the SSP 1.0 XML schemas (those FMPy ships), and a
  broken archive does not (the check can fail).
- libcosim (libcosimpy's ``CosimExecution.from_ssp_file``, an engine this project did not write)
  loads it, and its release jump at the same step is the harness's own system co-simulation's, to
  the last bit: the same FMUs, connections and start values.
- The parameter sets are the paper's prototypes (the independent oracle's preset table), and
  FMPy's SSP reader opens the archive.
- The connectors are grouped by terminal (the bellow's FMI 3 terminals, the point masses'):
  listed terminal by terminal, the connectors of a terminal at one place, and the terminals as a
  component annotation; connecting the terminals gives exactly the harness's system connections.
"""

from __future__ import annotations

import io
import math
import zipfile
from pathlib import Path

import pytest

import oracle_model as oracle
from tmpjump.harness.ssp import PRESETS, validate_ssp, write_system_ssp

STEP = 6.25e-5  # s, the coarsest step of the harness's convergence study
T_END = 0.63    # s, past the landing (0.61 s at this step)


@pytest.fixture(scope="module")
def archive(native_fmus, tmp_path_factory) -> tuple[Path, Path, Path]:
    from tmpjump.harness.massfmu import build_mass_fmu

    work = tmp_path_factory.mktemp("ssp")
    mass = build_mass_fmu(work)
    spring = native_fmus["fmi2/TMPSpringDamper"]
    return write_system_ssp(work / "TMPJumperSystem.ssp", spring, mass, STEP), spring, mass


def test_archive_validates_against_the_ssp_schemas(archive, tmp_path) -> None:
    ssp = archive[0]
    with zipfile.ZipFile(ssp) as z:
        names = set(z.namelist())
    assert {"SystemStructure.ssd", "resources/TMPSpringDamper.fmu", "resources/TMPMass.fmu"} <= names
    assert {f"resources/{p}/{c}.ssv" for p in PRESETS for c in ("lower", "upper", "bellow")} <= names
    assert validate_ssp(ssp) == []
    # the validation can fail: a connection without its required endConnector
    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(broken, "w") as dst:
        for name in src.namelist():
            data = src.read(name)
            if name == "SystemStructure.ssd":
                data = data.replace(b' endConnector="u"', b"", 1)
            dst.writestr(name, data)
    problems = validate_ssp(broken)
    assert problems and "endConnector" in problems[0]


def test_parameter_sets_are_the_papers_prototypes(archive) -> None:
    from fmpy.ssp.ssd import read_ssv

    ssp = archive[0]
    for preset in PRESETS:
        ref = oracle.PRESETS[preset]
        H0 = ref["N"] * ref["d"] * math.sin(ref["theta_M0"])
        sets = {c: {p.name: p.value for p in read_ssv(str(ssp), f"resources/{preset}/{c}.ssv").parameters}
                for c in ("lower", "upper", "bellow")}
        for name in ("N", "alpha", "c", "d", "l", "m", "kM_hat", "kS_hat", "eta", "m1", "m2", "u_max"):
            assert float(sets["bellow"][name]) == pytest.approx(ref[name], rel=1e-15), (preset, name)
        assert float(sets["lower"]["m"]) == ref["m1"] and float(sets["upper"]["m"]) == ref["m2"]
        assert float(sets["upper"]["offset"]) == pytest.approx(H0, rel=1e-14)
        assert float(sets["upper"]["y0"]) == pytest.approx(H0 - ref["u_max"], rel=1e-13)
        assert sets["lower"]["ground"] in (True, "true", 1) and sets["upper"]["ground"] in (False, "false", 0)


def test_connectors_are_grouped_by_terminal(archive) -> None:
    from xml.etree import ElementTree

    from tmpjump.harness.ssp import SSC_NS, SSD_NAME, SSD_NS, TERMINAL_TABLES, TERMINALS_ANNOTATION

    with zipfile.ZipFile(archive[0]) as z:
        root = ElementTree.fromstring(z.read(SSD_NAME))
    for component, model in (("bellow", "TMPSpringDamper"), ("lower", "TMPMass"), ("upper", "TMPMass")):
        element = next(c for c in root.iter(f"{{{SSD_NS}}}Component") if c.get("name") == component)
        connectors = element.findall(f"{{{SSD_NS}}}Connectors/{{{SSD_NS}}}Connector")
        names = [c.get("name") for c in connectors]
        group: dict[str, str] = {}
        for t in TERMINAL_TABLES[model]:
            for m in t.members:
                group.setdefault(m.variable, t.name)
        assert set(names) <= set(group), component  # every connector in a terminal
        order = [t.name for t in TERMINAL_TABLES[model]]
        assert [order.index(group[n]) for n in names] == sorted(order.index(group[n]) for n in names)
        places: dict[str, set] = {}
        for c in connectors:
            geometry = c.find(f"{{{SSD_NS}}}ConnectorGeometry")
            places.setdefault(group[c.get("name")], set()).add((geometry.get("x"), geometry.get("y")))
        assert all(len(p) == 1 for p in places.values())
        annotation = element.find(f"{{{SSD_NS}}}Annotations/{{{SSC_NS}}}Annotation")
        assert annotation.get("type") == TERMINALS_ANNOTATION
        members = {(t.get("name"), m.get("memberName"), m.get("variableName"), m.get("variableKind"))
                   for t in annotation.find("Terminals") for m in t}
        assert {m[2] for m in members} == set(names)
        if component == "bellow":
            assert places["compression"] == {("0.0", "0.5")}  # the left edge, where the icon draws the input
            assert ("flange_a", "f", "F", "inflow") in members and ("flange_b", "f", "F", "outflow") in members


def test_the_terminal_connections_are_the_harness_system() -> None:
    """The system wired by terminals (flanges, the compression plug, the reference motion) gives the
    harness's hand-written connections, whose co-simulation matches the reference solver
    (test_libcosim_runs_the_ssp_like_the_harness), every value taken as it is (sign +1): the flow
    kinds of the flanges are consistent with the physics."""
    from tmpjump.fmi import interface
    from tmpjump.harness import massfmu
    from tmpjump.harness.cosim import SYSTEM_CONNECTIONS
    from tmpjump.harness.ssp import connections_from_terminals

    mass = {row[0]: row[3] for row in massfmu.VARIABLES}
    causalities = {"lower": mass, "upper": mass,
                   "bellow": {v.name: v.causality for v in interface.model_variables("TMPSpringDamper")}}
    connections = connections_from_terminals(causalities)
    assert sorted(c[:4] for c in connections) == sorted(SYSTEM_CONNECTIONS)
    assert all(c[4] == 1.0 for c in connections)


def test_fmpy_reads_the_system(archive) -> None:
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(archive[0]))  # validates the .ssd again, with FMPy's own reader
    assert [e.name for e in ssd.system.elements] == ["lower", "upper", "bellow"]
    assert [(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections][:2] == [
        ("upper", "u", "bellow", "u"), ("upper", "u_dot", "bellow", "u_dot")]
    assert len(ssd.system.connections) == 6
    assert {u.name for u in ssd.units} >= {"m", "m/s", "N", "kg"}


def test_libcosim_runs_the_ssp_like_the_harness(archive) -> None:
    from tmpjump.harness.cosim import SystemSetup, run_ssp_libcosim, run_system_libcosim

    ssp, spring, mass = archive
    poll = int(round(T_END / STEP))
    from_ssp = run_ssp_libcosim(ssp, STEP, T_END, poll)
    harness = run_system_libcosim(SystemSetup.release(spring, mass), STEP, T_END, poll)
    assert from_ssp.error is None and harness.error is None, (from_ssp.error, harness.error)
    assert math.isfinite(from_ssp.airtime) and from_ssp.airtime > 0.5
    for name in ("t_liftoff", "t_landing", "airtime", "clearance"):
        assert getattr(from_ssp, name) == getattr(harness, name), name
    assert list(from_ssp.y2) == list(harness.y2)


def test_cli_writes_a_valid_archive(tmp_path, capsys) -> None:
    from tmpjump.cli import main

    out = tmp_path / "system.ssp"
    assert main(["ssp", "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert validate_ssp(out) == []
    assert main(["ssp", "--out", str(tmp_path / "system.zip")]) == 2
    assert "ends in .ssp" in capsys.readouterr().err
    with zipfile.ZipFile(out) as z:  # the FMUs inside are real FMUs
        with zipfile.ZipFile(io.BytesIO(z.read("resources/TMPSpringDamper.fmu"))) as fmu:
            assert "modelDescription.xml" in fmu.namelist()
