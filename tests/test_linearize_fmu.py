"""``tmpjump linearize --fmu``: a named control.StateSpace of any Model Exchange FMU.

- A small linear FMU written for this test (tests/linear_fmu/linear_system.c, FMI 2 without and
  FMI 3 with directional derivatives) has known matrices: the tool must return them, and its
  operating points must be the closed forms (x(T) = expm(A T) x0, the steady state x = 0).
- Our TMPJumper FMUs (FMI 2, FMI 3) at the ground steady state and in flight against the analytic
  Jacobian of the Python model; the finite differences against the directional derivatives.
- The harness's point-mass FMU (FMI 2, finite differences): the exact double integrator.
- A Co-Simulation-only FMU and TMPSpringDamper (no states): one-line errors.
"""

from __future__ import annotations

import inspect
import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from tmpjump.harness.fmu_linearize import LinearizeError, linearization, linearize_fmu

SOURCE = Path(__file__).parent / "linear_fmu" / "linear_system.c"
# the matrices of linear_system.c, copied by hand: the FMU is the code under test here
A = np.array([[0.0, 1.0], [-4.0, -0.5]])
B = np.array([[0.0, 0.0], [1.0, 2.0]])
C = np.array([[1.0, 0.0], [0.5, -1.0]])
D = np.array([[0.0, 0.25], [0.0, 0.0]])
X0 = np.array([0.5, -20.0])

_VARIABLES = [  # name, vr, causality, variability, extra
    ("x1", 0, "local", "continuous", 'initial="exact" start="0.5"'),
    ("x2", 1, "local", "continuous", 'initial="exact" start="-20" nominal="100"'),
    ("der(x1)", 2, "local", "continuous", "derivative"),
    ("der(x2)", 3, "local", "continuous", "derivative"),
    ("u1", 4, "input", "continuous", 'start="0"'),
    ("u2", 5, "input", "continuous", 'start="0"'),
    ("y1", 6, "output", "continuous", ""),
    ("y2", 7, "output", "continuous", ""),
]


def _fmi2_description(me: bool = True) -> str:
    rows = []
    for k, (name, vr, caus, var, extra) in enumerate(_VARIABLES, start=1):
        if extra == "derivative":
            inner = f'derivative="{vr - 1}"'
        else:
            inner = extra.replace('initial="exact" ', "")
        initial = ' initial="exact"' if 'initial="exact"' in extra else ""
        rows.append(f'<ScalarVariable name="{name}" valueReference="{vr}" causality="{caus}" variability="{var}"'
                    f'{initial}><Real {inner}/></ScalarVariable>')
    interface = ('<ModelExchange modelIdentifier="LinearSystem"/>' if me
                 else '<CoSimulation modelIdentifier="LinearSystem"/>')
    return f'''<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="LinearSystem" guid="{{linear-system-2}}" numberOfEventIndicators="0">
  {interface}
  <ModelVariables>
    {"".join(rows)}
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="7"/><Unknown index="8"/></Outputs>
    <Derivatives><Unknown index="3"/><Unknown index="4"/></Derivatives>
  </ModelStructure>
</fmiModelDescription>
'''


def _fmi3_description() -> str:
    rows = ['<Float64 name="time" valueReference="8" causality="independent" variability="continuous"/>']
    for name, vr, caus, var, extra in _VARIABLES:
        if extra == "derivative":
            extra = f'derivative="{vr - 2}"'
        rows.append(f'<Float64 name="{name}" valueReference="{vr}" causality="{caus}" variability="{var}" {extra}/>')
    return f'''<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="LinearSystem" instantiationToken="{{linear-system-3}}">
  <ModelExchange modelIdentifier="LinearSystem" providesDirectionalDerivatives="true"/>
  <ModelVariables>
    {"".join(rows)}
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="6"/><Output valueReference="7"/>
    <ContinuousStateDerivative valueReference="2"/><ContinuousStateDerivative valueReference="3"/>
  </ModelStructure>
</fmiModelDescription>
'''


def _stubs(fmi: int) -> str:
    """Every FMI function fmpy binds that linear_system.c does not define, returning Error (3)."""
    from fmpy.fmi2 import FMU2Model
    from fmpy.fmi3 import FMU3Model

    cls = FMU3Model if fmi == 3 else FMU2Model
    wanted = {n for n, _ in inspect.getmembers(cls) if n.startswith(f"fmi{fmi}")}
    section = SOURCE.read_text().split("#else /* FMI 2 */")[0 if fmi == 3 else 1]
    defined = set(re.findall(rf"^(?:const char \*|(?:fmi{fmi}Status|fmi{fmi}Instance|fmi2Component|void) )(fmi{fmi}\w+)\(",
                             section, re.MULTILINE))
    defined |= set(re.findall(r"^OK_CALL\((\w+)\)", section, re.MULTILINE))
    return "\n".join(f"int {n}(void) {{ return 3; }}" for n in sorted(wanted - defined)) + "\n"


def _build(out: Path, fmi: int, me: bool = True) -> Path:
    import fmpy

    compiler = os.environ.get("CC", "gcc")
    if shutil.which(compiler) is None:
        pytest.fail("this test builds its FMU with gcc")
    out.mkdir(parents=True, exist_ok=True)
    stubs = out / f"stubs{fmi}.c"
    stubs.write_text(_stubs(fmi))
    lib = out / "LinearSystem.so"
    subprocess.run([compiler, "-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-fPIC", "-shared",
                    f"-DFMI_MAJOR={fmi}", f"-I{Path(fmpy.__file__).parent / 'c-code'}", str(SOURCE), str(stubs),
                    "-o", str(lib)], check=True)
    fmu = out / f"LinearSystem{fmi}{'' if me else 'CS'}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", _fmi3_description() if fmi == 3 else _fmi2_description(me))
        z.write(lib, f"binaries/{'x86_64-linux' if fmi == 3 else 'linux64'}/LinearSystem.so")
    return fmu


@pytest.fixture(scope="module")
def linear_fmus(tmp_path_factory) -> dict[int, Path]:
    root = tmp_path_factory.mktemp("linear-fmu")
    return {fmi: _build(root / f"fmi{fmi}", fmi) for fmi in (2, 3)}


@pytest.mark.parametrize("fmi", [2, 3])
def test_linear_fmu_gives_its_matrices(linear_fmus, fmi) -> None:
    lin = linearization(linear_fmus[fmi])
    # FMI 2 version: no directional derivatives, central differences; FMI 3: both, compared
    assert lin.method == ("directional derivatives" if fmi == 3 else "finite differences")
    # Central differences of a linear map have no truncation error, only rounding, eps |y| / h:
    # 2.2e-16 * 20 / 6e-6 = 7e-10 for y2 ~ 20 and the step h = 6e-6 x nominal; directional
    # derivatives are exact.
    for M, ref in ((lin.A, A), (lin.B, B), (lin.C, C), (lin.D, D)):
        np.testing.assert_allclose(M, ref, rtol=0, atol=0.0 if fmi == 3 else 5e-9)
    if fmi == 3:
        assert set(lin.difference) == set("ABCD") and max(lin.difference.values()) < 5e-9
    else:
        assert lin.difference is None
    np.testing.assert_array_equal(lin.x, X0)
    sys = linearize_fmu(linear_fmus[fmi])
    assert sys.state_labels == ["x1", "x2"] and sys.input_labels == ["u1", "u2"]
    assert sys.output_labels == ["y1", "y2"]


def test_linear_fmu_operating_points(linear_fmus) -> None:
    at = linearization(linear_fmus[3], at_time=1.5)
    # the free response of the linear system: x(T) = expm(A T) x0 (integrated at rtol 1e-11)
    np.testing.assert_allclose(at.x, expm(A * 1.5) @ X0, rtol=1e-8, atol=1e-9)
    assert at.time == 1.5
    steady = linearization(linear_fmus[2], steady_state=True, inputs=["u2"], outputs=["y2"])
    np.testing.assert_allclose(steady.x, [0.0, 0.0], atol=1e-9)  # A is invertible: x* = 0 for u = 0
    np.testing.assert_allclose(steady.B, B[:, [1]], atol=5e-9)
    np.testing.assert_allclose(steady.C, C[[1], :], atol=5e-9)


def test_our_jumper_fmus_at_the_ground_steady_state(native_fmus) -> None:
    from tmpjump.model.presets import preset_jumper
    from tmpjump.simulation.linearize import linearize

    model = linearize(preset_jumper("nonlinear"), "ground")   # the analytic Jacobian
    for key in ("fmi2/TMPJumper", "fmi3/TMPJumper"):
        lin = linearization(native_fmus[key], steady_state=True, outputs=["y2", "u"])
        assert lin.method == "directional derivatives"
        np.testing.assert_allclose(lin.x, model.operating_point.x, rtol=1e-9, atol=1e-12)
        for M, ref in ((lin.A, model.A), (lin.B, model.B), (lin.C, model.C), (lin.D, model.D)):
            np.testing.assert_allclose(M, ref, rtol=1e-9, atol=1e-9 * np.max(np.abs(ref)))
        # the harness's criterion for the three constructions of A, B, C, D
        assert max(lin.difference.values()) < 1e-6


def test_our_jumper_fmu_in_flight(native_fmus) -> None:
    """At t = 0.3 s the jumper flies: A is the flight Jacobian at the FMU's own state there."""
    from tmpjump.model.dynamics import FLIGHT, JumperSystem
    from tmpjump.model.presets import preset_jumper

    lin = linearization(native_fmus["fmi3/TMPJumper"], at_time=0.3, outputs=["y1", "u"])
    system = JumperSystem(preset_jumper("nonlinear"))
    ref_A = system.jacobian(lin.x, FLIGHT)
    np.testing.assert_allclose(lin.A, ref_A, rtol=1e-9, atol=1e-9 * np.max(np.abs(ref_A)))
    np.testing.assert_allclose(lin.B[:, 0], system.input_jacobian(FLIGHT).ravel(), rtol=1e-12)
    assert lin.x[0] > 0.1  # really airborne
    assert max(lin.difference.values()) < 1e-6


def test_the_harness_point_mass_fmu(tmp_path) -> None:
    """TMPMass (the harness's point mass, FMI 2, no directional derivatives) in flight: the exact
    double integrator m y'' = F_up - F_down - m g, with the link outputs u = offset - (y - y_ref),
    u_dot = v_ref - v."""
    from tmpjump.harness.massfmu import build_mass_fmu

    mass = build_mass_fmu(tmp_path)
    m = 0.03
    free = {"ground": False, "m": m, "y0": 1.0, "offset": 0.2}
    lin = linearization(mass, start_values=free, outputs=["y", "v", "u", "u_dot"])
    assert lin.method == "finite differences" and lin.inputs == ["F_up", "F_down", "y_ref", "v_ref"]
    expected = {"A": [[0, 1], [0, 0]], "B": [[0, 0, 0, 0], [1 / m, -1 / m, 0, 0]],
                "C": [[1, 0], [0, 1], [-1, 0], [0, -1]], "D": [[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}
    for name, ref in expected.items():
        # central differences of linear functions: rounding only (eps |f| / h ~ 1e-10 here)
        np.testing.assert_allclose(getattr(lin, name), ref, rtol=1e-8, atol=1e-8)
    with pytest.raises(LinearizeError, match="no steady state"):   # a free mass falls: dv/dt = -g
        linearization(mass, steady_state=True, start_values=free)
    # resting on the ground nothing moves whatever the state (zero rows of A): the start is steady
    rest = linearization(mass, steady_state=True, outputs=["R"])
    assert rest.residual == 0.0 and not rest.A.any()
    np.testing.assert_allclose(rest.D, [[-1.0, 1.0, 0.0, 0.0]], atol=1e-8)   # R = m g - (F_up - F_down)
    # the ME interface in fmpy's own CVode loop: dropped from 1 m it lands at sqrt(2 h / g)
    from fmpy import simulate_fmu

    drop = simulate_fmu(str(mass), fmi_type="ModelExchange", stop_time=0.6, start_values={"y0": 1.0},
                        output=["t_landing", "contact"], relative_tolerance=1e-10, output_interval=0.01)
    assert drop["contact"][-1] and drop["t_landing"][-1] == pytest.approx(np.sqrt(2 / 9.81), abs=1e-8)


def test_fmus_that_cannot_be_linearised(native_fmus, tmp_path) -> None:
    cs_only = _build(tmp_path, 2, me=False)
    with pytest.raises(LinearizeError, match="LinearSystem2CS.fmu has no Model Exchange interface"):
        linearization(cs_only)
    with pytest.raises(LinearizeError, match="TMPSpringDamper.fmu has no continuous states"):
        linearization(native_fmus["fmi3/TMPSpringDamper"])
    with pytest.raises(LinearizeError, match="'F' is not a continuous Real input"):
        linearization(native_fmus["fmi2/TMPJumper"], inputs=["F"])


def test_cli(native_fmus, linear_fmus, tmp_path, capsys) -> None:
    import json

    from tmpjump.cli import main

    def run(*args: str) -> tuple[int, str, str]:
        status = main(["linearize", *args])
        captured = capsys.readouterr()
        return status, captured.out, captured.err

    bode = tmp_path / "bode.png"
    status, out, err = run("--fmu", str(linear_fmus[2]), "--json", "--bode", str(bode))
    assert status == 0, err
    result = json.loads(out)
    np.testing.assert_allclose(result["A"], A, atol=5e-9)
    assert result["states"] == ["x1", "x2"] and result["method"] == "finite differences"
    assert bode.stat().st_size > 10_000
    for args, message in ((("--fmu", str(native_fmus["fmi2/TMPSpringDamper"])), "has no continuous states"),
                          (("--fmu", str(linear_fmus[3]), "--mode", "flight"), "--mode is for the built-in"),
                          (("--steady-state",), "needs --fmu")):
        status, _, err = run(*args)
        assert status == 2 and err.startswith("error:") and message in err
        assert len(err.strip().splitlines()) == 1
    status, out, _ = run("--mode", "flight")  # without --fmu: the built-in jumper
    assert status == 0 and "operating point (flight)" in out
