"""The pythonfmu FMUs TMPSpringDamper and TMPJumper (FMI 2 CS): build, model description, accuracy.

Expected values come from outside the FMUs: the MODEL.md preset table (as transcribed in
tests/oracle_model.py), the independent oracle implementation, and the reference solver
:func:`tmpjump.simulation.solver.release_jump` / :func:`tmpjump.simulation.solver.simulate` run in one piece (the
FMU restarts it every communication step and keeps its own flight bookkeeping). The FMUs are
driven by real importers: fmpy (``simulate_fmu`` and its FMU2Slave wrapper) and libcosimpy.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

import oracle_model as oracle
import tmpjump.model.bellow_force as force_module
from tmpjump.model.dynamics import JumperSystem
from tmpjump.simulation.history import StepSequence
from tmpjump.model.kinematics import folding_ratio, theta_M
from tmpjump.model.presets import preset_jumper
from tmpjump.simulation.solver import release_jump, simulate

NAMES = ("TMPSpringDamper", "TMPJumper")
DESIGN_PARAMETERS = ("N", "alpha", "c", "d", "l", "m", "kM_hat", "kS_hat", "theta_M0", "theta_1",
                     "theta_2", "main_fold_coefficient", "crease_law", "eta", "m1", "m2", "u_max")
CALCULATED = ("H0", "k_eq", "C")
SD_OUTPUTS = ("F", "F_spring", "F_damper", "theta_M", "folding_ratio", "energy")
JUMPER_OUTPUTS = ("y1", "v1", "y2", "v2", "u", "F_spring", "F_damper", "R_ground", "airborne", "airtime",
                  "clearance", "t_liftoff", "t_landing", "jumps", "launch_airtime", "launch_clearance",
                  "launch_t_liftoff", "launch_t_landing", "best_airtime", "best_clearance")

# Stop times between the first landing and the next lift-off of the release experiment (reference
# solver: nonlinear lands at 0.6085 s and hops again at 0.6576 s; linear lands at 0.9594 s and
# hops again at 0.9926 s), so that airtime and clearance at the end belong to the release jump.
STOP_TIME = {"nonlinear": 0.63, "linear": 0.975}


def preset_start_values(name: str) -> dict[str, Any]:
    """Start values of a MODEL.md preset for the FMU parameters, from the oracle's transcription."""
    p = oracle.PRESETS[name]
    values = {k: p[k] for k in DESIGN_PARAMETERS if k != "crease_law"}
    values["crease_law"] = {"secant": 0, "tangent": 1}[p["crease_law"]]
    return values


# -- a thin driver of one FMU instance through fmpy's FMU2Slave, with its log captured ------------
class Slave:
    """One FMU instance, instantiated with loggingOn=True; log messages land in ``messages``.

    Parameters
    ----------
    fmu : Path
        The FMU file (for its model description).
    unzipped : Path
        Where it is extracted.
    parameters : dict, optional
        Values set in initialization mode (SI); ``initialize=False`` leaves the instance instantiated.
    """

    def __init__(self, fmu: Path, unzipped: Path, parameters: dict[str, Any] | None = None,
                 instance_name: str = "instance", initialize: bool = True, logging_on: bool = True) -> None:
        md = read_model_description(str(fmu))
        self.variables = {v.name: v for v in md.modelVariables}
        self.messages: list[tuple[int, str, str]] = []
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        from fmpy import calloc, free
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        self.init_status: int | None = None
        """The status of exitInitializationMode (0 OK; 3 Error: the parameters were refused)."""
        if initialize:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
            self.set(**(parameters or {}))
            try:
                self.fmu.exitInitializationMode()
                self.init_status = 0
            except FMICallException as exc:
                self.init_status = exc.status

    def _log(self, env: Any, instance: bytes, status: int, category: bytes, message: bytes) -> None:
        self.messages.append((status, (category or b"").decode(), message.decode()))

    def set(self, **values: Any) -> None:
        for name, value in values.items():
            v = self.variables[name]
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger,
                      "Boolean": self.fmu.setBoolean}[v.type]
            setter([v.valueReference], [value])

    def get(self, *names: str) -> list[Any]:
        out = []
        for name in names:
            v = self.variables[name]
            getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger,
                      "Boolean": self.fmu.getBoolean}[v.type]
            out.append(getter([v.valueReference])[0])
        return out

    def step(self, t: float, h: float) -> int:
        """doStep; returns the FMI status (0 OK, 2 Discard); other failures raise."""
        try:
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except FMICallException as exc:
            if exc.status == 2:
                return 2
            raise
        return 0

    def errors(self) -> list[str]:
        """Messages logged with status Error (3)."""
        return [m for s, _, m in self.messages if s == 3]

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.fixture(scope="session")
def unzipped(python_fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Each FMU extracted once."""
    root = tmp_path_factory.mktemp("unzipped")
    return {name: Path(extract(str(path), unzipdir=str(root / name))) for name, path in python_fmus.items()}


@pytest.fixture
def slave(python_fmus: dict[str, Path], unzipped: dict[str, Path]) -> Iterator[Any]:
    """Factory of :class:`Slave` instances, all closed at the end of the test."""
    made: list[Slave] = []

    def make(name: str, **kwargs: Any) -> Slave:
        s = Slave(python_fmus[name], unzipped[name], **kwargs)
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()


def relative_error(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


# -- build ---------------------------------------------------------------------------------------
def test_build_writes_both_fmus_at_their_fixed_names(python_fmus: dict[str, Path]) -> None:
    assert set(python_fmus) == set(NAMES)
    for name, path in python_fmus.items():
        assert path.parent.name == "python" and path.name == f"{name}.fmu"
        with zipfile.ZipFile(path) as z:
            files = set(z.namelist())
        assert {"modelDescription.xml", f"binaries/linux64/{name}.so", f"resources/{name}.py",
                "resources/tmpjump_slave.py", "resources/tmpjump_interface.py",
                "resources/tmpjump/__init__.py", "resources/tmpjump/simulation/solver.py"} <= files
        assert not any("__pycache__" in f or f.endswith(".pyc") for f in files)


GLIBC_OLDEST = (2, 17)
"""The oldest glibc the binaries load on (RHEL/CentOS 7), as the native FMUs' Linux binaries."""
GLIBC_PARTS = {"libc.so.6", "libm.so.6", "libpthread.so.0", "libdl.so.2", "ld-linux-x86-64.so.2"}


def readelf(*args: str) -> str:
    return subprocess.run(["readelf", *args], capture_output=True, text=True, check=True).stdout


@pytest.mark.parametrize("name", NAMES)
def test_linux_binary_needs_only_glibc_2_17_and_exports_only_the_fmi_api(python_fmus: dict[str, Path],
                                                                         name: str, tmp_path: Path) -> None:
    binary = tmp_path / f"{name}.so"
    with zipfile.ZipFile(python_fmus[name]) as z:
        binary.write_bytes(z.read(f"binaries/linux64/{name}.so"))
    needed = set(re.findall(r"\(NEEDED\)\s+Shared library: \[(.+?)\]", readelf("-d", str(binary))))
    assert needed <= GLIBC_PARTS, needed  # no libstdc++ or libgcc_s of the build machine
    versions = {tuple(map(int, v)) for v in re.findall(r"GLIBC_(\d+)\.(\d+)", readelf("-V", "-W", str(binary)))}
    assert versions and max(versions) <= GLIBC_OLDEST, sorted(versions)
    exported = set()
    for line in readelf("--dyn-syms", "-W", str(binary)).splitlines():
        fields = line.split()
        if len(fields) == 8 and fields[4] in ("GLOBAL", "WEAK") and fields[6] != "UND":
            exported.add(fields[7].split("@")[0])
    assert exported and all(symbol.startswith("fmi2") for symbol in exported), sorted(exported)
    # the interpreter keeps pointers into the binary after fmi2FreeInstance: it must never be unmapped
    assert "NODELETE" in readelf("-d", str(binary))


LIBCOSIM_AND_EXIT = """
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimSlave import CosimLocalSlave

log_output_level(CosimLogLevel.ERROR)
execution = CosimExecution.from_step_size(5_000_000)
execution.add_local_slave(CosimLocalSlave(sys.argv[1], "fmu"))
assert all(execution.step() for _ in range(40))
print("stepped", flush=True)
"""


@pytest.mark.parametrize("name", NAMES)
def test_a_host_that_unloads_the_fmu_exits_cleanly(python_fmus: dict[str, Path], name: str) -> None:
    """libcosim frees the instance and dlcloses the binary before its process exits; a binary that
    was unmapped then (zig's libc++ build without -z nodelete) segfaulted at every exit."""
    done = subprocess.run([sys.executable, "-c", LIBCOSIM_AND_EXIT, str(python_fmus[name])],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and "stepped" in done.stdout, (done.returncode, done.stderr[-2000:])


def test_rebuilding_gives_byte_identical_fmus(python_fmus: dict[str, Path], tmp_path: Path) -> None:
    from tmpjump.fmi.python_fmus import build

    first = build(tmp_path)
    again = build(tmp_path)  # over the existing files
    assert first == again
    for path in again:
        assert path.read_bytes() == python_fmus[path.stem].read_bytes()


def test_build_without_pythonfmu_fails_with_a_clear_message(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import importlib.util

    from tmpjump.errors import TMPJumpError
    from tmpjump.fmi import python_fmus

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "pythonfmu" else real(name, *a))
    with pytest.raises(TMPJumpError, match=r"needs pythonfmu.*pip install"):
        python_fmus.build(tmp_path)
    assert not (tmp_path / "python" / "TMPJumper.fmu").exists()


# -- model description ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validator_reports_zero_problems(python_fmus: dict[str, Path], name: str) -> None:
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(python_fmus[name])) == []


@pytest.mark.parametrize("name", NAMES)
def test_fmutool_check_is_clean(python_fmus: dict[str, Path], name: str) -> None:
    done = subprocess.run(["fmutool", "-input", str(python_fmus[name]), "-check"], capture_output=True,
                          text=True, timeout=120)
    log = done.stdout + done.stderr
    assert done.returncode == 0, log
    assert "This FMU seems to be compliant with FMI-2.0." in log
    assert "No semantic error against the FMI-2 standard." in log
    assert "ERROR" not in log.upper().replace("NO SEMANTIC ERROR", ""), log


@pytest.mark.parametrize("name", NAMES)
def test_model_description_declares_the_interface(python_fmus: dict[str, Path], name: str) -> None:
    md = read_model_description(str(python_fmus[name]))
    v = {x.name: x for x in md.modelVariables}
    jumper = name == "TMPJumper"
    params = DESIGN_PARAMETERS + (("u0", "g", "liftoff") if jumper else ())
    inputs = ("F_ext",) if jumper else ("u", "u_dot")
    outputs = JUMPER_OUTPUTS if jumper else SD_OUTPUTS
    assert set(v) == set(params + CALCULATED + inputs + outputs)
    assert all(x.description for x in md.modelVariables)
    start = preset_start_values("nonlinear")
    for p in params:
        assert (v[p].causality, v[p].variability, v[p].initial) == ("parameter", "fixed", "exact"), p
    for p in DESIGN_PARAMETERS:
        assert float(v[p].start) == pytest.approx(start[p], rel=1e-15), p
    for p in CALCULATED:
        assert (v[p].causality, v[p].variability, v[p].initial, v[p].start) == \
               ("calculatedParameter", "fixed", "calculated", None), p
    for i in inputs:
        assert v[i].causality == "input" and float(v[i].start) == 0.0
    for o in outputs:
        assert v[o].causality == "output" and v[o].initial == "calculated" and v[o].start is None
    assert (v["N"].type, v["N"].min) == ("Integer", "1")
    assert (v["crease_law"].type, v["crease_law"].min, v["crease_law"].max) == ("Integer", "0", "1")
    if jumper:  # an Enumeration in the native FMUs; pythonfmu has none
        assert (v["liftoff"].type, v["liftoff"].min, v["liftoff"].max, v["liftoff"].start) == ("Integer", "0", "1", "0")
    # SI units, display units where natural, the physical bounds of MODEL.md ("Limits")
    for p in ("c", "d", "l", "m", "u_max", "H0"):
        assert (v[p].unit, v[p].displayUnit) == ("m", "mm"), p
    for p in ("alpha", "theta_M0", "theta_1", "theta_2"):
        assert (v[p].unit, v[p].displayUnit) == ("rad", "deg")
        lo, hi = (math.radians(1), math.radians(89)) if p in ("alpha", "theta_M0") else (1e-9, math.pi / 2 - 1e-9)
        assert (float(v[p].min), float(v[p].max)) == pytest.approx((lo, hi), rel=1e-12)
    for p in ("m1", "m2"):
        assert (v[p].unit, v[p].displayUnit) == ("kg", "g")
    assert (float(v["eta"].min), float(v["eta"].max)) == (0.01, 1.0)
    assert (v["k_eq"].unit, v["C"].unit, v["kM_hat"].unit) == ("N/m", "N.s/m", "N/rad")
    units = {u.name: {d.name: d.factor for d in u.displayUnits} for u in md.unitDefinitions}
    assert units["m"]["mm"] == 1000.0 and units["kg"]["g"] == 1000.0
    assert units["rad"]["deg"] == pytest.approx(180.0 / math.pi, rel=1e-15)
    # model structure
    assert {u.variable.name for u in md.outputs} == set(outputs)
    assert {u.variable.name for u in md.initialUnknowns} == set(outputs + CALCULATED)
    assert md.defaultExperiment is not None and md.defaultExperiment.stepSize is not None
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and cs.canHandleVariableCommunicationStepSize
    assert not cs.canBeInstantiatedOnlyOncePerProcess


def test_spring_damper_outputs_declare_their_direct_inputs(python_fmus: dict[str, Path]) -> None:
    md = read_model_description(str(python_fmus["TMPSpringDamper"]))
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert deps["F"] == {"u", "u_dot"} and deps["F_damper"] == {"u_dot"}
    assert deps["F_spring"] == deps["theta_M"] == deps["energy"] == deps["folding_ratio"] == {"u"}
    md = read_model_description(str(python_fmus["TMPJumper"]))
    assert all(u.dependencies == [] for u in md.outputs)  # no direct feedthrough of F_ext


def test_fmu_runs_from_its_own_copy_of_tmpjump(python_fmus: dict[str, Path], tmp_path: Path) -> None:
    """In a fresh interpreter that cannot import the checkout's tmpjump, the FMU brings its own."""
    script = textwrap.dedent(f"""
        import sys
        # an editable install finds tmpjump through a meta path finder and a path hook: drop both
        sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in getattr(f, "__module__", "")]
        sys.path[:] = [p for p in sys.path if "editable" not in p and not p.endswith("src")]
        sys.path_importer_cache.clear()
        try:
            import tmpjump
            raise SystemExit("the checkout's tmpjump is still importable")
        except ImportError:
            pass
        from fmpy import simulate_fmu
        r = simulate_fmu({str(python_fmus["TMPJumper"])!r}, stop_time=0.05, step_size=0.01,
                         output=["jumps", "t_liftoff"])
        print(sys.modules["tmpjump"].__file__)
        print(int(r["jumps"][-1]), float(r["t_liftoff"][-1]))
        # End like the tmpjump console script does after running a pythonfmu FMU: without the exit
        # handlers, whose pythonfmu part can abort a finished process (tmpjump.process_exit).
        import os
        sys.stdout.flush()
        os._exit(0)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                          cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    location, result = done.stdout.strip().splitlines()[-2:]
    assert "src/tmpjump" not in location and Path(location).parent.parent.name == "resources"
    jumps, t_liftoff = result.split()
    expected = oracle.jump(oracle.PRESETS["nonlinear"])["t_liftoff"]  # the independent oracle
    assert int(jumps) == 1 and float(t_liftoff) == pytest.approx(expected, rel=1e-6)


# -- TMPSpringDamper ------------------------------------------------------------------------------
def _grid(design: Any, count: int) -> np.ndarray:
    """Compressions across the reachable range, stopping 0.1 % short of the two fold limits."""
    lo, hi = design.full_stretch_compression, design.full_fold_compression
    margin = 1e-3 * (hi - lo)
    return np.linspace(lo + margin, hi - margin, count)


@pytest.mark.parametrize("preset, crease_law", [("nonlinear", 0), ("linear", 0), ("nonlinear", 1)])
def test_spring_damper_equals_the_reference_on_a_grid(slave: Any, preset: str, crease_law: int) -> None:
    parameters = {**preset_start_values(preset), "crease_law": crease_law}
    sd = slave("TMPSpringDamper", parameters=parameters)
    p = {**oracle.PRESETS[preset], "crease_law": ("secant", "tangent")[crease_law]}
    design = preset_jumper(preset).design.replace(crease_law=p["crease_law"])
    H0, k_eq, C = sd.get(*CALCULATED)
    # the calculated parameters against the independent oracle
    assert relative_error(H0, p["N"] * p["d"] * math.sin(p["theta_M0"])) < 1e-14
    assert relative_error(k_eq, oracle.k_eq(p)) < 1e-11
    assert relative_error(C, oracle.damping(p)) < 1e-11
    for u in _grid(design, 41):
        for u_dot in (-0.7, 0.0, 0.25):
            sd.set(u=float(u), u_dot=u_dot)
            F, F_s, F_d, th, rf, E = sd.get(*SD_OUTPUTS)
            # 1e-12 against the Python reference the FMU wraps
            F_ref = float(force_module.force(design, u))
            assert F_s == pytest.approx(F_ref, rel=1e-12, abs=1e-300)
            assert F_d == pytest.approx(C * u_dot, rel=1e-12, abs=0.0)
            assert F == pytest.approx(F_ref + C * u_dot, rel=1e-12, abs=1e-12 * abs(C * u_dot))
            assert th == pytest.approx(float(theta_M(design, u)), rel=1e-12)
            assert rf == pytest.approx(float(folding_ratio(theta_M(design, u))), rel=1e-12, abs=1e-15)
            assert E == pytest.approx(float(force_module.stored_energy(design, u)), rel=1e-12, abs=1e-300)
        # ... and against the independent oracle: its literal acos form of eq. 4 loses ~4e-12 near the
        # fold limits (MODEL.md notes the precision loss), and its energy is a quadrature (epsrel 1e-13).
        assert F_s == pytest.approx(oracle.force(p, float(u)), rel=1e-10)
        assert th == pytest.approx(oracle.theta_M(p, float(u)), rel=1e-13)
        if crease_law == 0:  # the oracle's tangent law nests two quadratures: too slow for a grid
            assert E == pytest.approx(oracle.energy(p, float(u)), rel=1e-10, abs=1e-15)
    assert sd.step(0.0, 1e-3) == 0 and sd.errors() == []


# -- TMPJumper: the release jump ------------------------------------------------------------------
@pytest.fixture(scope="module")
def references() -> dict[str, dict[str, float]]:
    """Airtime and clearance of the reference solver and of the independent oracle, per preset."""
    out = {}
    for preset in STOP_TIME:
        ref = release_jump(preset_jumper(preset))
        orc = oracle.jump(oracle.PRESETS[preset])
        out[preset] = dict(airtime=ref.airtime, clearance=ref.clearance, t_liftoff=ref.t_liftoff,
                           oracle_airtime=orc["airtime"], oracle_clearance=orc["clearance"])
    return out


@pytest.mark.parametrize("preset", list(STOP_TIME))
@pytest.mark.parametrize("step", [1e-3, 1e-2, 5e-2])
def test_release_jump_through_fmpy_matches_the_reference(python_fmus: dict[str, Path], references: dict,
                                                         preset: str, step: float) -> None:
    result = simulate_fmu(str(python_fmus["TMPJumper"]), stop_time=STOP_TIME[preset], step_size=step,
                          output_interval=step, start_values=preset_start_values(preset),
                          output=list(JUMPER_OUTPUTS))
    end = result[-1]
    ref = references[preset]
    assert int(end["jumps"]) == 1 and not end["airborne"]
    errors = {key: relative_error(float(end[key]), ref[key]) for key in ("airtime", "clearance")}
    print(f"\n{preset} h = {step * 1e3:g} ms: relative error airtime {errors['airtime']:.3e}, "
          f"clearance {errors['clearance']:.3e}")
    assert errors["airtime"] < 1e-5 and errors["clearance"] < 1e-5
    assert relative_error(float(end["airtime"]), ref["oracle_airtime"]) < 1e-5
    assert relative_error(float(end["clearance"]), ref["oracle_clearance"]) < 1e-5
    # lift-off located inside a step, not at a step boundary
    assert relative_error(float(end["t_liftoff"]), ref["t_liftoff"]) < 1e-6
    # after the landing: on the ground at rest, carried by the ground
    assert end["y1"] == 0.0 and end["v1"] == 0.0 and end["R_ground"] > 0.0
    assert float(end["t_landing"]) == pytest.approx(float(end["t_liftoff"]) + float(end["airtime"]), rel=1e-12)


def _staircase_cycles(press: float, cycles: int) -> tuple[tuple[float, ...], tuple[float, ...], float]:
    """F_ext steps: ramp to ``press`` in 10 steps of 30 ms, hold 0.4 s, release at once, rest 1 s."""
    times, values, t = [0.0], [0.0], 0.0
    for _ in range(cycles):
        for k in range(1, 11):
            times.append(round(t + 0.03 * k, 9))
            values.append(press * k / 10)
        t += 0.3 + 0.4
        times.append(round(t, 9))
        values.append(0.0)
        t += 1.0
    return tuple(times), tuple(values), t


def test_compress_release_history_gives_repeated_jumps(python_fmus: dict[str, Path]) -> None:
    """Pressing m2 down and releasing it makes the jumper jump again; every lift-off is counted.

    The jumper starts nearly relaxed (u0 = 4 mm), with more damping than the prototype (eta = 0.4)
    so that the hops after each landing are few and far from marginal. The FMU sees F_ext held over
    each communication step; the input changes only at communication points (fmpy places one at
    every step of the table), so the reference solver gets exactly the same piecewise-constant force.
    """
    times, values, stop = _staircase_cycles(press=4.0, cycles=2)
    start = {"eta": 0.4, "u0": 0.004}
    rows = [(0.0, 0.0)]
    for t, before, after in zip(times[1:], values, values[1:]):
        rows += [(t, before), (t, after)]  # a step: two rows at the same time
    rows.append((stop, values[-1]))
    signal = np.array(rows, dtype=[("time", np.float64), ("F_ext", np.float64)])
    result = simulate_fmu(str(python_fmus["TMPJumper"]), stop_time=stop, step_size=0.01, input=signal,
                          start_values=start,
                          output=["jumps", "airborne", "airtime", "t_liftoff", "t_landing", "clearance"])
    # the same history through the reference solver in one run
    jumper = preset_jumper("nonlinear", eta=start["eta"])
    system = JumperSystem(jumper)
    x0 = system.release_state()
    x0[2] = jumper.H0 - start["u0"]
    flights = simulate(system, StepSequence(times, values), t_end=stop, initial_state=x0).flights
    releases = [t for t, v, w in zip(times[1:], values, values[1:]) if w < v and w == 0.0]
    for release in releases:  # a real jump after every release
        first = next(f for f in flights if f.t_liftoff > release)
        assert first.clearance > 0.1 and first.t_liftoff < release + 0.05
    end = result[-1]
    assert int(end["jumps"]) == len(flights) >= 2 * len(releases)
    last_done = [f for f in flights if f.t_landing is not None][-1]
    assert float(end["airtime"]) == pytest.approx(last_done.airtime, rel=1e-6)
    assert float(end["t_landing"]) == pytest.approx(last_done.t_landing, rel=1e-6)
    # the count rises by one at every lift-off of the reference, and airborne follows the flights
    jumps, airborne, time = result["jumps"], result["airborne"], result["time"]
    for k, f in enumerate(flights, start=1):
        assert np.all(jumps[time < f.t_liftoff - 0.011] < k) and np.all(jumps[time > f.t_liftoff + 0.011] >= k)
        inside = (time > f.t_liftoff + 0.011) & (time < f.t_landing - 0.011)
        assert np.all(airborne[inside])


# -- an importer we did not write: libcosim ------------------------------------------------------
def test_libcosim_runs_both_fmus(python_fmus: dict[str, Path], references: dict) -> None:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    step_ns = 10_000_000  # 10 ms
    execution = CosimExecution.from_step_size(step_size=step_ns)
    jumpers = {}
    for preset in STOP_TIME:
        index = execution.add_local_slave(
            local_slave=CosimLocalSlave(fmu_path=str(python_fmus["TMPJumper"]), instance_name=f"jumper_{preset}"))
        jumpers[preset] = index
    spring = execution.add_local_slave(
        local_slave=CosimLocalSlave(fmu_path=str(python_fmus["TMPSpringDamper"]), instance_name="spring"))
    refs = {name: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
            for name, i in [*jumpers.items(), ("spring", spring)]}
    for name, value in preset_start_values("linear").items():
        setter = execution.integer_initial_value if name in ("N", "crease_law") else execution.real_initial_value
        assert setter(jumpers["linear"], refs["linear"][name], value)
    assert execution.real_initial_value(spring, refs["spring"]["u"], 0.05)
    assert execution.real_initial_value(spring, refs["spring"]["u_dot"], 0.2)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    for preset in ("nonlinear", "linear"):  # stop between the first landing and the next lift-off
        assert execution.simulate_until(target_time=int(round(STOP_TIME[preset] * 1e9 / step_ns)) * step_ns)
        index = jumpers[preset]
        airtime, clearance = observer.last_real_values(index, [refs[preset]["airtime"], refs[preset]["clearance"]])
        (jumps,) = observer.last_integer_values(index, [refs[preset]["jumps"]])
        assert jumps == 1
        assert relative_error(airtime, references[preset]["airtime"]) < 1e-5
        assert relative_error(clearance, references[preset]["clearance"]) < 1e-5
    F, = observer.last_real_values(spring, [refs["spring"]["F"]])
    design = preset_jumper("nonlinear")
    assert F == pytest.approx(float(force_module.force(design.design, 0.05)) + design.C * 0.2, rel=1e-12)
