"""What co-simulation masters rely on, for the native FMUs (FMI 2 and FMI 3, ME and CS).

Driven through fmpy's low-level FMU classes (FMU2Model/FMU2Slave/FMU3Model/FMU3Slave) with the
log captured: the force element against the Python physics, the Model Exchange event update and
the analytic directional derivatives (against finite differences of the FMU's own derivatives),
FMU state get/set/serialize with bit-identical replay, reset, many instances, two threads,
logging categories, illegal call sequences and bad input. Expected values come from the Python
reference (tmpjump) or from the FMU run a second way, never from the FMU's own claims.
"""

from __future__ import annotations

import ctypes
import math
import threading
from typing import Any

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import FMU3Model, FMU3Slave

import oracle_model as oracle
from tmpjump.model import bellow_force as py_force
from tmpjump.errors import FoldLimitError
from tmpjump.model.kinematics import folding_ratio, theta_M
from tmpjump.model.presets import preset_design, preset_jumper
from tmpjump.simulation.solver import release_jump

ERROR, DISCARD = 3, 2
NUDGE = 1e-12  # tmp_physics.h TMP_LIFTOFF_NUDGE
STATES = ("y1", "v1", "y2", "v2")


@pytest.fixture(scope="module")
def unzipped(native_fmus, tmp_path_factory) -> dict[str, str]:
    """Every native FMU extracted once: key -> directory."""
    root = tmp_path_factory.mktemp("native-unzipped")
    return {key: extract(str(path), str(root / key.replace("/", "-"))) for key, path in native_fmus.items()}


class Instance:
    """One instance of a native FMU through fmpy's classes; log messages land in ``messages``.

    Parameters
    ----------
    directory : str
        The extracted FMU.
    kind : {"ME", "CS"}
        Interface to instantiate.
    """

    def __init__(self, directory: str, kind: str, name: str = "instance", logging_on: bool = False,
                 guid: str | None = None) -> None:
        md = read_model_description(directory)
        self.md = md
        self.fmi = 2 if md.fmiVersion == "2.0" else 3
        self.kind = kind
        self.vars = {v.name: v for v in md.modelVariables}
        self.messages: list[tuple[int, str, str]] = []
        cls = {(2, "ME"): FMU2Model, (2, "CS"): FMU2Slave, (3, "ME"): FMU3Model, (3, "CS"): FMU3Slave}[
            (self.fmi, kind)]
        identifier = (md.modelExchange if kind == "ME" else md.coSimulation).modelIdentifier
        self.fmu = cls(guid=guid or md.guid, unzipDirectory=directory, modelIdentifier=identifier,
                       instanceName=name)
        if self.fmi == 2:
            from fmpy import calloc, free

            self._callbacks = fmi2CallbackFunctions()
            self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log2)
            self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        elif kind == "CS":
            self.fmu.instantiate(loggingOn=logging_on, logMessage=self._log3)
        else:
            self.fmu.instantiate(loggingOn=logging_on, logMessage=self._log3)

    def _log2(self, env, name, status, category, message) -> None:
        self.messages.append((status, category.decode(), message.decode().replace("%%", "%")))

    def _log3(self, env, status, category, message) -> None:
        self.messages.append((status, category.decode(), message.decode()))

    def texts(self, category: str | None = None) -> list[str]:
        return [m for _, c, m in self.messages if category is None or c == category]

    # -- values by name --------------------------------------------------------------------------
    def set(self, **values: Any) -> None:
        for name, value in values.items():
            v = self.vars[name]
            vr = [v.valueReference]
            if v.type in ("Real", "Float64"):
                (self.fmu.setReal if self.fmi == 2 else self.fmu.setFloat64)(vr, [float(value)])
            elif v.type == "Boolean":
                self.fmu.setBoolean(vr, [bool(value)])
            elif self.fmi == 2:
                self.fmu.setInteger(vr, [int(value)])
            else:
                (self.fmu.setInt64 if v.type == "Enumeration" else self.fmu.setInt32)(vr, [int(value)])

    def get(self, *names: str) -> list[Any]:
        out = []
        for name in names:
            v = self.vars[name]
            vr = [v.valueReference]
            if v.type in ("Real", "Float64"):
                out += (self.fmu.getReal if self.fmi == 2 else self.fmu.getFloat64)(vr)
            elif v.type == "Boolean":
                out += [bool(b) for b in self.fmu.getBoolean(vr)]
            elif self.fmi == 2:
                out += self.fmu.getInteger(vr)
            else:
                out += (self.fmu.getInt64 if v.type == "Enumeration" else self.fmu.getInt32)(vr)
        return out

    def vr(self, *names: str) -> list[int]:
        return [self.vars[n].valueReference for n in names]

    # -- life cycle ------------------------------------------------------------------------------
    def enter_initialization(self) -> None:
        """Into Initialization Mode at t = 0 (FMI 2: setupExperiment first)."""
        if self.fmi == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)

    def initialize(self, **parameters: Any) -> None:
        self.enter_initialization()
        self.set(**parameters)
        self.fmu.exitInitializationMode()
        if self.kind == "ME":
            self.event_update()
            self.fmu.enterContinuousTimeMode()

    def event_update(self) -> tuple:
        return self.fmu.newDiscreteStates() if self.fmi == 2 else self.fmu.updateDiscreteStates()

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(t, h)

    def run(self, t_end: float, h: float, t0: float = 0.0) -> float:
        t = t0
        for _ in range(int(round((t_end - t0) / h))):
            self.fmu.doStep(t, h)
            t += h
        return t

    # -- Model Exchange helpers ------------------------------------------------------------------
    def set_states(self, x) -> None:
        self.fmu.setContinuousStates((ctypes.c_double * 4)(*x), 4)

    def derivatives(self) -> np.ndarray:
        dx = (ctypes.c_double * 4)()
        if self.fmi == 2:
            self.fmu.getDerivatives(dx, 4)
        else:
            self.fmu.getContinuousStateDerivatives(dx, 4)
        return np.array(dx)

    def states(self) -> np.ndarray:
        x = (ctypes.c_double * 4)()
        self.fmu.getContinuousStates(x, 4)
        return np.array(x)

    def directional(self, unknowns: list[str], knowns: list[str], seed: list[float]) -> np.ndarray:
        return np.array(self.fmu.getDirectionalDerivative(self.vr(*unknowns), self.vr(*knowns), seed))

    def free(self) -> None:
        self.fmu.freeInstance()


def call_status(function, *args, **kwargs) -> int:
    """The status an FMI call returned (fmpy raises above Warning)."""
    try:
        function(*args, **kwargs)
    except FMICallException as exc:
        return exc.status
    return 0


def finite_outputs(inst: Instance) -> bool:
    names = [n for n, v in inst.vars.items() if v.causality == "output" and v.type in ("Real", "Float64")]
    return all(math.isfinite(x) for x in inst.get(*names))


# ---- the force element ---------------------------------------------------------------------------

@pytest.mark.parametrize("key", ["fmi2/TMPSpringDamper", "fmi3/TMPSpringDamper"])
@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_force_element_outputs_equal_the_python_physics(unzipped, key, kind) -> None:
    jumper = preset_jumper("nonlinear")
    design = jumper.design
    inst = Instance(unzipped[key], kind)
    inst.initialize()
    assert inst.get("H0", "k_eq", "C") == pytest.approx([jumper.H0, jumper.k_eq, jumper.C], rel=1e-14)
    lo, hi = design.full_stretch_compression, design.full_fold_compression
    rng = np.random.default_rng(1)
    t = 0.0
    for u in np.concatenate([rng.uniform(lo + 1e-6, hi - 1e-6, 40), [0.0, 0.110]]):
        u_dot = rng.normal(0.0, 2.0)
        inst.set(u=u, u_dot=u_dot)
        if kind == "CS":
            inst.step(t, 1e-3)
            t += 1e-3
        F, Fs, Fd, th, rf, U = inst.get("F", "F_spring", "F_damper", "theta_M", "folding_ratio", "energy")
        assert Fs == pytest.approx(float(py_force.force(design, u)), rel=1e-12, abs=1e-15)
        assert Fd == pytest.approx(jumper.C * u_dot, rel=1e-15)
        assert F == pytest.approx(Fs + Fd, rel=1e-15)
        assert th == pytest.approx(float(theta_M(design, u)), rel=1e-14)
        assert rf == pytest.approx(float(folding_ratio(theta_M(design, u))), rel=1e-13, abs=1e-15)
        assert U == pytest.approx(float(py_force.stored_energy(design, u)), rel=1e-12, abs=1e-18)
    inst.free()


@pytest.mark.parametrize("key", ["fmi2/TMPSpringDamper", "fmi3/TMPSpringDamper"])
def test_force_element_directional_derivatives_match_finite_differences(unzipped, key) -> None:
    inst = Instance(unzipped[key], "ME")
    inst.initialize()
    outputs = ["F", "F_spring", "F_damper", "theta_M", "folding_ratio", "energy"]
    for u in (-0.02, 0.03, 0.09):
        inst.set(u=u, u_dot=0.4)
        J = np.column_stack([inst.directional(outputs, ["u"], [1.0]), inst.directional(outputs, ["u_dot"], [1.0])])
        h = 1e-7
        inst.set(u=u + h)
        plus = np.array(inst.get(*outputs))
        inst.set(u=u - h)
        minus = np.array(inst.get(*outputs))
        np.testing.assert_allclose(J[:, 0], (plus - minus) / (2 * h), rtol=1e-6, atol=1e-9)
        inst.set(u=u, u_dot=0.4 + 1e-3)
        plus = np.array(inst.get(*outputs))
        inst.set(u_dot=0.4 - 1e-3)
        minus = np.array(inst.get(*outputs))
        np.testing.assert_allclose(J[:, 1], (plus - minus) / 2e-3, rtol=1e-9, atol=1e-12)
    inst.free()


@pytest.mark.parametrize("key", ["fmi2/TMPSpringDamper", "fmi3/TMPSpringDamper"])
@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_force_element_rejects_compressions_outside_the_reachable_range(unzipped, key, kind) -> None:
    inst = Instance(unzipped[key], kind)
    inst.initialize()
    inst.set(u=0.05)
    good = inst.get("F")
    too_far = preset_design("nonlinear").full_fold_compression + 1e-3
    for bad in (too_far, float("nan"), float("inf")):
        status = call_status(inst.set, **{"u": bad})
        assert status == (DISCARD if kind == "CS" else ERROR)
        assert inst.get("u") == [0.05] and inst.get("F") == good
    assert any("outside the reachable range" in m for m in inst.texts())
    assert any("must be finite" in m for m in inst.texts())
    assert finite_outputs(inst)
    inst.free()


# ---- Model Exchange: event update and directional derivatives ---------------------------------------

def me_jumper(unzipped, key: str, **parameters) -> Instance:
    inst = Instance(unzipped[key], "ME")
    inst.initialize(**parameters)
    return inst


@pytest.mark.parametrize("key", ["fmi2/TMPJumper", "fmi3/TMPJumper"])
def test_event_update_switches_mode_and_nudges_the_state(unzipped, key) -> None:
    jumper = preset_jumper("nonlinear")
    inst = me_jumper(unzipped, key)
    x0 = inst.states()
    assert list(x0) == [0.0, 0.0, jumper.H0 - jumper.u_max, 0.0]
    assert inst.get("airborne", "jumps") == [False, 0]
    # a stretched bellow pulls m1 off the ground: lift-off at the next event
    t = 0.0317
    inst.fmu.setTime(t)
    inst.set_states([0.0, 0.0, jumper.H0 + 0.01, 2.5])
    assert inst.get("R_ground")[0] < 0
    inst.fmu.enterEventMode()
    info = inst.event_update()
    assert info[3]  # valuesOfContinuousStatesChanged
    x = inst.states()
    assert x[0] == NUDGE and x[1] == 0.0  # just past the landing surface, at rest
    assert inst.get("airborne", "jumps", "t_liftoff") == [True, 1, t]
    z = (ctypes.c_double * 5)()
    inst.fmu.getEventIndicators(z, 5)
    assert list(z)[:3] == [1.0, NUDGE, 1e-9]  # lift-off inactive; landing and apex strictly positive
    inst.fmu.enterContinuousTimeMode()
    # landing: y1 falls through zero with v1 < 0
    inst.fmu.setTime(0.6)
    inst.set_states([-1e-14, -2.8, 0.1, -2.0])
    inst.fmu.enterEventMode()
    info = inst.event_update()
    assert info[3]
    x = inst.states()
    assert x[0] == 0.0 and x[1] == 0.0
    assert inst.get("airborne", "airtime", "t_landing", "jumps") == [False, pytest.approx(0.6 - t), 0.6, 1]
    assert np.all(inst.derivatives()[:2] == 0.0)
    inst.free()


@pytest.mark.parametrize("key", ["fmi2/TMPJumper", "fmi3/TMPJumper"])
@pytest.mark.parametrize("mode", ["ground", "flight"])
def test_directional_derivatives_match_finite_differences(unzipped, key, mode) -> None:
    jumper = preset_jumper("nonlinear")
    inst = me_jumper(unzipped, key, F_ext=0.7)
    derivatives = [f"der({s})" for s in STATES]
    if mode == "flight":
        inst.fmu.setTime(0.05)
        inst.set_states([0.0, 0.0, jumper.H0 + 0.01, 2.5])
        inst.fmu.enterEventMode()
        inst.event_update()
        inst.fmu.enterContinuousTimeMode()
        x = np.array([0.12, 1.3, 0.12 + jumper.H0 - 0.03, 0.4])
    else:
        x = np.array([0.0, 0.0, jumper.H0 - 0.06, -0.8])
    inst.set_states(x)
    assert inst.get("airborne") == [mode == "flight"]
    unknowns = derivatives + ["u", "F_spring", "F_damper", "R_ground"]
    J = np.column_stack([inst.directional(unknowns, [k], [1.0]) for k in (*STATES, "F_ext")])
    # the same Jacobian in one call with a seed vector: J @ seed
    seed = [0.3, -1.0, 2.0, 0.5, -0.25]
    np.testing.assert_allclose(inst.directional(unknowns, [*STATES, "F_ext"], seed), J @ seed, rtol=1e-12,
                               atol=1e-12)
    fd = np.empty_like(J)
    for c in range(4):
        h = 1e-7
        e = np.zeros(4)
        e[c] = h
        values = []
        for sign in (1, -1):
            inst.set_states(x + sign * e)
            values.append(np.concatenate([inst.derivatives(), inst.get("u", "F_spring", "F_damper", "R_ground")]))
        fd[:, c] = (values[0] - values[1]) / (2 * h)
    inst.set_states(x)
    values = []
    for F in (0.7 + 1e-4, 0.7 - 1e-4):
        inst.set(F_ext=F)
        values.append(np.concatenate([inst.derivatives(), inst.get("u", "F_spring", "F_damper", "R_ground")]))
    fd[:, 4] = (values[0] - values[1]) / 2e-4
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-6)
    if inst.fmi == 3:  # the adjoint is the transpose
        w = np.array([1.0, -2.0, 0.5, 3.0, 0.1, 0.2, -0.3, 0.4])
        adj = inst.fmu.getAdjointDerivative(inst.vr(*unknowns), inst.vr(*STATES, "F_ext"), list(w), nSensitivity=5)
        np.testing.assert_allclose(adj, w @ J, rtol=1e-12, atol=1e-12)
    inst.free()


@pytest.mark.parametrize("key", ["fmi2/TMPJumper", "fmi3/TMPJumper"])
@pytest.mark.parametrize("liftoff, crease_law", [(0, 0), (1, 1)])
def test_model_exchange_values_equal_the_physics_library_bit_for_bit(unzipped, native_physics_library, key, liftoff,
                                                                     crease_law) -> None:
    """The FMU evaluates the spring force once per update and derives the rest from it (model_jumper.c,
    force_balance, through tmp_physics.c's *_from functions) and computes its Jacobian only when asked:
    derivatives, event indicators, ground reaction and Jacobian must be exactly what tmp_jumper_field
    of the physics library gives (through tmp_jumper_derivatives and friends), at random states in
    both modes."""
    lib = native_physics_library
    jumper = preset_jumper("nonlinear")
    inst = me_jumper(unzipped, key, liftoff=liftoff, crease_law=crease_law)
    names = lib.tmp_param_names().decode().split(",")
    p = np.array([float(value) for value in inst.get(*names)])
    contact = p.copy()  # with the contact-force criterion the lift-off indicator is the ground reaction
    contact[names.index("liftoff")] = 0.0
    H0 = inst.get("H0")[0]
    lo, hi = jumper.design.full_stretch_compression, jumper.design.full_fold_compression
    derivatives = [f"der({s})" for s in STATES]
    rng = np.random.default_rng(10)

    def field(params: np.ndarray, mode: int, F_ext: float, x: np.ndarray) -> tuple[np.ndarray, ...]:
        dx, A, B, z = np.empty(4), np.empty(16), np.empty(4), np.empty(5)
        msg = ctypes.create_string_buffer(300)
        pointers = (a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for a in (params, x, dx, A, B, z))
        params_p, x_p, *outputs = pointers
        assert lib.tmp_jumper_field(params_p, mode, F_ext, x_p, *outputs, msg, 300) == 0, msg.value
        return dx, A.reshape(4, 4), B, z

    for mode in (0, 1):
        if mode == 1:
            inst.fmu.setTime(0.05)
            inst.set_states([0.0, 0.0, H0 + 0.01, 2.5])
            inst.fmu.enterEventMode()
            inst.event_update()
            inst.fmu.enterContinuousTimeMode()
        assert inst.get("airborne") == [mode == 1]
        for _ in range(12):
            y1, v1 = (rng.uniform(0.0, 0.2), rng.normal(0.0, 2.0)) if mode == 1 else (0.0, 0.0)
            x = np.array([y1, v1, y1 + H0 - rng.uniform(lo + 1e-6, hi - 1e-6), rng.normal(0.0, 2.0)])
            F_ext = rng.uniform(-1.0, 3.0)
            inst.set(F_ext=F_ext)
            inst.set_states(x)
            dx, A, B, z = field(p, mode, F_ext, x)
            assert list(inst.derivatives()) == list(dx)
            indicators = (ctypes.c_double * 5)()
            inst.fmu.getEventIndicators(indicators, 5)
            assert list(indicators) == list(z)
            assert inst.get("R_ground") == [0.0 if mode == 1 else field(contact, mode, F_ext, x)[3][0]]
            J = np.column_stack([inst.directional(derivatives, [k], [1.0]) for k in (*STATES, "F_ext")])
            assert np.array_equal(J[:, :4], A) and np.array_equal(J[:, 4], B)
    inst.free()


def test_directional_derivative_of_a_parameter_is_an_error(unzipped) -> None:
    inst = me_jumper(unzipped, "fmi2/TMPJumper")
    assert call_status(inst.directional, ["der(v2)"], ["alpha"], [1.0]) == ERROR
    assert any("d(der(v2))/d(alpha) is not available" in m for m in inst.texts("logStatusError"))
    inst.free()


# ---- FMU state, reset, instances, threads -------------------------------------------------------------

OUTPUTS = ("y1", "v1", "y2", "v2", "u", "F_spring", "R_ground", "clearance", "airtime", "t_liftoff")


@pytest.mark.parametrize("key", ["fmi2/TMPJumper", "fmi3/TMPJumper"])
def test_fmu_state_replay_is_bit_identical(unzipped, key) -> None:
    inst = Instance(unzipped[key], "CS")
    inst.initialize()
    t = inst.run(0.3, 0.01)
    state = inst.fmu.getFMUState()
    serialized = inst.fmu.serializeFMUState(state)
    inst.run(0.5, 0.01, t0=t)
    first = inst.get(*OUTPUTS)
    inst.fmu.setFMUState(state)
    assert inst.get("y1") != first[:1]  # really back at 0.3 s
    inst.run(0.5, 0.01, t0=t)
    assert inst.get(*OUTPUTS) == first  # bit-identical
    # a serialized state restores into another instance of the same FMU
    other = Instance(unzipped[key], "CS", name="other")
    other.initialize(eta=0.5)  # different parameters: the state carries them
    restored = other.fmu.deserializeFMUState(serialized)
    other.fmu.setFMUState(restored)
    other.run(0.5, 0.01, t0=t)
    assert other.get(*OUTPUTS) == first
    inst.fmu.freeFMUState(state)
    other.fmu.freeFMUState(restored)
    # bytes that are not a state of this FMU are refused
    assert call_status(other.fmu.deserializeFMUState, b"\0" * len(serialized)) == ERROR
    inst.free()
    other.free()


def test_model_exchange_state_restores_mode_and_flights(unzipped) -> None:
    jumper = preset_jumper("nonlinear")
    inst = me_jumper(unzipped, "fmi3/TMPJumper")
    ground = inst.fmu.getFMUState()
    inst.fmu.setTime(0.04)
    inst.set_states([0.0, 0.0, jumper.H0 + 0.01, 2.5])
    inst.fmu.enterEventMode()
    inst.event_update()
    inst.fmu.enterContinuousTimeMode()
    flying = (inst.get("airborne", "jumps"), inst.derivatives())
    inst.fmu.setFMUState(ground)
    assert inst.get("airborne", "jumps") == [False, 0]
    assert np.all(inst.derivatives()[:2] == 0.0)
    assert flying[0] == [True, 1]
    inst.fmu.freeFMUState(ground)
    inst.free()


@pytest.mark.parametrize("key", ["fmi2/TMPJumper", "fmi3/TMPJumper"])
def test_reset_restores_start_values_and_repeats_the_run(unzipped, key) -> None:
    inst = Instance(unzipped[key], "CS")
    inst.initialize()
    inst.run(0.65, 0.01)
    first = inst.get(*OUTPUTS)
    inst.fmu.reset()
    inst.set(eta=0.5)
    inst.fmu.reset()  # a second reset brings eta back to its start value
    inst.initialize()
    assert inst.get("eta") == [preset_jumper("nonlinear").eta]
    inst.run(0.65, 0.01)
    assert inst.get(*OUTPUTS) == first
    inst.free()


def test_many_instances_are_independent(unzipped) -> None:
    etas = np.linspace(0.6, 1.0, 8)
    instances = [Instance(unzipped["fmi2/TMPJumper"], "CS", name=f"j{i}") for i in range(len(etas))]
    for inst, eta in zip(instances, etas):
        inst.initialize(eta=eta)
    t = 0.0
    for _ in range(65):  # interleaved steps
        for inst in instances:
            inst.step(t, 0.01)
        t += 0.01
    interleaved = [inst.get(*OUTPUTS) for inst in instances]
    for inst in instances:
        inst.free()
    for eta, values in zip(etas, interleaved):
        alone = Instance(unzipped["fmi2/TMPJumper"], "CS", name="alone")
        alone.initialize(eta=eta)
        alone.run(0.65, 0.01)
        assert alone.get(*OUTPUTS) == values
        alone.free()
    assert len({tuple(v) for v in interleaved}) == len(etas)


@pytest.mark.parametrize("key", ["fmi2/TMPJumper", "fmi3/TMPJumper"])
def test_two_threads_give_the_sequential_results(unzipped, key) -> None:
    def run(eta: float, out: dict) -> None:
        inst = Instance(unzipped[key], "CS", name=f"thread-{eta}")
        inst.initialize(eta=eta)
        inst.run(1.0, 1e-3)
        out[eta] = inst.get(*OUTPUTS)
        inst.free()

    sequential: dict = {}
    for eta in (0.89, 0.7):
        run(eta, sequential)
    parallel: dict = {}
    threads = [threading.Thread(target=run, args=(eta, parallel)) for eta in (0.89, 0.7)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert parallel == sequential


# ---- logging and illegal calls -----------------------------------------------------------------------

@pytest.mark.parametrize("key", ["fmi2/TMPJumper", "fmi3/TMPJumper"])
def test_logging_through_the_callback_with_categories(unzipped, key) -> None:
    quiet = Instance(unzipped[key], "CS", logging_on=False)
    quiet.initialize()
    quiet.run(0.65, 0.01)
    assert quiet.texts("logEvents") == []
    assert call_status(quiet.fmu.doStep, 0.0, 0.01) == ERROR  # wrong time: errors always reach the logger
    assert quiet.messages[-1][1] == "logStatusError" and "does not match" in quiet.messages[-1][2]
    quiet.free()

    loud = Instance(unzipped[key], "CS", logging_on=False)
    loud.fmu.setDebugLogging(True, ["logEvents"])
    loud.initialize()
    loud.run(0.65, 0.01)
    events = loud.texts("logEvents")
    # the logged event times (12 digits) are the oracle's (tests/oracle_model.py) of the release jump
    expected = oracle.jump(oracle.PRESETS["nonlinear"])
    liftoffs = [float(m.split()[4]) for m in events if m.startswith("lift-off at t = ")]
    landings = [(float(m.split()[4]), float(m.split("airtime ")[1].split()[0]))
                for m in events if m.startswith("landing at t = ")]
    assert liftoffs[0] == pytest.approx(expected["t_liftoff"], rel=1e-8)
    assert landings[0][0] == pytest.approx(expected["t_landing"], rel=1e-8)
    assert landings[0][1] == pytest.approx(expected["airtime"], rel=1e-8)
    assert loud.texts("logCalls") == []
    loud.fmu.setDebugLogging(True, ["logCalls"])
    loud.step(0.65, 0.01)
    assert any("DoStep(currentCommunicationPoint=0.65" in m for m in loud.texts("logCalls"))
    assert call_status(loud.fmu.setDebugLogging, True, ["logNothing"]) == ERROR
    assert "unknown log category \"logNothing\"" in loud.messages[-1][2]
    loud.free()


@pytest.mark.parametrize("key", ["fmi2/TMPJumper", "fmi3/TMPJumper"])
def test_illegal_call_sequences_are_errors_with_a_message(unzipped, key) -> None:
    cs = Instance(unzipped[key], "CS")
    assert call_status(cs.fmu.doStep, 0.0, 0.01) == ERROR  # before initialisation
    assert "illegal call sequence" in cs.messages[-1][2] and "Instantiated" in cs.messages[-1][2]
    assert call_status(cs.fmu.exitInitializationMode) == ERROR
    cs.initialize()
    assert call_status(cs.set, eta=0.5) == ERROR  # a fixed parameter after initialisation
    assert "fixed parameter" in cs.messages[-1][2]
    assert call_status(cs.set, y1=1.0) == ERROR  # an output
    assert "is an output: it cannot be set" in cs.messages[-1][2]
    get = cs.fmu.getReal if cs.fmi == 2 else cs.fmu.getFloat64
    assert call_status(get, [10_000]) == ERROR
    assert "unknown value reference 10000" in cs.messages[-1][2]
    assert call_status(get, cs.vr("jumps")) == ERROR  # wrong type
    raw = cs.fmu.dll  # fmpy's slave class has no Model Exchange methods: call the C function
    assert raw[f"fmi{cs.fmi}EnterEventMode"](ctypes.c_void_p(cs.fmu.component)) == ERROR  # ME, FMI 3 CS event mode
    assert ("a Model Exchange function, not available" if cs.fmi == 2 else "eventModeUsed = false") in cs.messages[-1][2]
    assert call_status(cs.fmu.doStep, 0.0, -0.01) == ERROR
    cs.step(0.0, 0.01)  # still usable after all these
    assert finite_outputs(cs)
    cs.free()
    me = Instance(unzipped[key], "ME")
    assert call_status(me.fmu.enterContinuousTimeMode) == ERROR
    me.initialize()
    do_step = me.fmu.dll[f"fmi{me.fmi}DoStep"]
    do_step.argtypes = ([ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int] if me.fmi == 2 else
                        [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool] + [ctypes.c_void_p] * 4)
    args = (0.0, 0.01, 1) if me.fmi == 2 else (0.0, 0.01, True, None, None, None, None)
    assert do_step(ctypes.c_void_p(me.fmu.component), *args) == ERROR
    assert "a Co-Simulation function, not available" in me.messages[-1][2]
    me.free()


@pytest.mark.parametrize("key", ["fmi2/TMPJumper", "fmi3/TMPJumper"])
def test_wrong_token_is_refused_at_instantiation(unzipped, key) -> None:
    with pytest.raises(Exception, match="nstantiate"):
        Instance(unzipped[key], "CS", guid="{00000000-0000-0000-0000-000000000000}")


# ---- bad input -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("name, value, kind, key", [
    ("alpha", 2.0, "CS", "fmi2/TMPJumper"),
    ("alpha", 0.0, "ME", "fmi3/TMPJumper"),
    ("N", 0, "CS", "fmi3/TMPJumper"),
    ("theta_2", 0.5, "ME", "fmi2/TMPJumper"),
    ("u_max", 0.3, "CS", "fmi3/TMPJumper"),
    ("u0", -0.1, "ME", "fmi2/TMPJumper"),
    ("eta", 1.5, "CS", "fmi2/TMPSpringDamper"),
    ("m2", -1.0, "ME", "fmi3/TMPSpringDamper"),
    ("crease_law", 5, "CS", "fmi2/TMPJumper"),
])
def test_out_of_bounds_parameters_are_rejected_at_the_end_of_initialisation(unzipped, name, value, kind,
                                                                             key) -> None:
    inst = Instance(unzipped[key], kind)
    inst.enter_initialization()
    inst.set(**{name: value})
    assert call_status(inst.fmu.exitInitializationMode) == ERROR
    status, category, message = inst.messages[-1]
    assert status == ERROR and category == "logStatusError"
    assert f"invalid parameter {name} = " in message or f"invalid {name} = " in message, message
    # the instance is in its error state: only reset brings it back
    step = inst.fmu.doStep if kind == "CS" else inst.fmu.enterContinuousTimeMode
    assert call_status(step, *((0.0, 0.01) if kind == "CS" else ())) == ERROR
    inst.fmu.reset()
    inst.initialize()
    assert finite_outputs(inst)
    inst.free()


@pytest.mark.parametrize("key", ["fmi2/TMPJumper", "fmi3/TMPJumper"])
@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_nan_and_inf_inputs_are_rejected(unzipped, key, kind) -> None:
    inst = Instance(unzipped[key], kind)
    inst.initialize(F_ext=0.25)
    for bad in (float("nan"), float("inf"), -float("inf")):
        assert call_status(inst.set, F_ext=bad) == (DISCARD if kind == "CS" else ERROR)
        assert inst.get("F_ext") == [0.25]
    assert "input F_ext = nan rejected" in inst.texts()[0]
    if kind == "CS":
        inst.run(0.1, 0.01)
    else:
        assert call_status(inst.set_states, [0.0, float("nan"), 0.2, 0.0]) == ERROR
        assert np.all(np.isfinite(inst.derivatives()))
    assert finite_outputs(inst)
    inst.free()


@pytest.fixture(scope="module")
def fold_limit_reference() -> float:
    """theta_M0 = 75 deg: the released bellow overshoots to full stretch; the reference's time."""
    with pytest.raises(FoldLimitError) as info:
        release_jump(preset_jumper("nonlinear", design=preset_design("nonlinear", theta_M0_deg=75)))
    return info.value.time


@pytest.mark.parametrize("key", ["fmi2/TMPJumper", "fmi3/TMPJumper"])
def test_fold_limit_is_a_discard_in_co_simulation(unzipped, key, fold_limit_reference) -> None:
    inst = Instance(unzipped[key], "CS")
    inst.initialize(theta_M0=math.radians(75))
    t, status = 0.0, 0
    while status == 0 and t < 0.1:
        status = call_status(inst.step, t, 0.01)
        t += 0.01
    assert status == DISCARD
    message = inst.texts("logStatusDiscard")[-1]
    assert message.startswith("fold limit reached at t = ") and "full stretch (theta_M = 90 deg)" in message
    t_limit = float(message.split("t = ")[1].split(" s")[0])
    assert t_limit == pytest.approx(fold_limit_reference, rel=1e-6)
    if inst.fmi == 2:
        assert inst.fmu.getRealStatus(2) == pytest.approx(t_limit, rel=1e-9)  # fmi2LastSuccessfulTime
        assert inst.fmu.getBooleanStatus(3)  # fmi2Terminated
    assert finite_outputs(inst)  # the state at the limit, never NaN
    # after a discarded step only getters, FMU states, terminate and reset (FMI 2 "stepFailed")
    assert call_status(inst.step, t_limit, 0.01) == ERROR
    assert "not allowed in state Step Discarded" in inst.messages[-1][2]
    inst.free()


@pytest.mark.parametrize("key", ["fmi2/TMPJumper", "fmi3/TMPJumper"])
def test_fold_limit_is_an_error_in_model_exchange(native_fmus, key, fold_limit_reference) -> None:
    from fmpy import simulate_fmu

    messages: list[tuple[int, str]] = []

    def logger(*args) -> None:  # FMI 2: (env, name, status, category, message); FMI 3: (env, status, category, message)
        messages.append((args[-3], args[-1].decode()))

    with pytest.raises(FMICallException) as info:
        simulate_fmu(str(native_fmus[key]), fmi_type="ModelExchange", stop_time=0.1,
                     start_values={"theta_M0": math.radians(75)}, logger=logger)
    assert info.value.status == ERROR
    status, message = messages[-1]
    assert status == ERROR and message.startswith("fold limit reached at t = ")
    assert float(message.split("t = ")[1].split(" s")[0]) == pytest.approx(fold_limit_reference, rel=1e-6)
