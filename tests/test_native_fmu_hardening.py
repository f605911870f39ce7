"""The native FMUs under hostile use: crafted FMU states, deterministic state bytes,
non-finite results, the work bound of doStep, the state machine after a discarded step, logging.

Driven through fmpy's FMU classes (the ``Instance`` wrapper of test_native_fmu_behaviour). The
crafted states edit fields at the offsets that ``tests/c_host/state_layout.c`` prints from the
FMU's own sources, as an attacker with the sources would.
"""

from __future__ import annotations

import ctypes
import math
import os
import struct
import subprocess
import time
from pathlib import Path

import pytest
from fmpy import extract

from test_native_fmu_behaviour import DISCARD, ERROR, Instance, call_status, finite_outputs

LAYOUT_SOURCE = Path(__file__).parent / "c_host" / "state_layout.c"
JUMPERS = ["fmi2/TMPJumper", "fmi3/TMPJumper"]
ALL_FMUS = ["fmi2/TMPSpringDamper", "fmi2/TMPJumper", "fmi3/TMPSpringDamper", "fmi3/TMPJumper"]


@pytest.fixture(scope="module")
def unzipped(native_fmus, tmp_path_factory) -> dict[str, str]:
    root = tmp_path_factory.mktemp("hardening-unzipped")
    return {key: extract(str(path), str(root / key.replace("/", "-"))) for key, path in native_fmus.items()}


@pytest.fixture(scope="module")
def layout(unzipped, tmp_path_factory) -> dict[str, dict[str, int]]:
    """Byte offsets of fields in a serialized TMPJumper state, per FMI version."""
    out = {}
    for key in JUMPERS:
        sources = Path(unzipped[key]) / "sources"
        program = tmp_path_factory.mktemp("layout") / "state_layout"
        subprocess.run([os.environ.get("CC", "gcc"), "-std=c99", f"-I{sources}", "-o", str(program),
                        str(LAYOUT_SOURCE), *(str(sources / f) for f in ("tmp_physics.c", "tmp_ode.c",
                                                                          "tmp_simulate.c")), "-lm"],
                       check=True, capture_output=True, text=True)
        text = subprocess.run([str(program)], check=True, capture_output=True, text=True).stdout
        out[key] = {name: int(value) for name, value in (line.split() for line in text.splitlines())}
    return out


def running(directory: str, kind: str = "CS", t_end: float = 0.1, **parameters) -> Instance:
    """An initialised instance, in Co-Simulation advanced to t_end (in flight for the jumper)."""
    inst = Instance(directory, kind)
    inst.initialize(**parameters)
    if kind == "CS":
        inst.run(t_end, 0.01)
    return inst


# ---- serialized states ---------------------------------------------------------------------------

@pytest.mark.parametrize("key", ALL_FMUS)
@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_serialized_states_are_deterministic_bytes(unzipped, key, kind) -> None:
    """The same state serializes to the same bytes: twice from one instance, and from a second
    instance that did the same (no padding or stack bytes in the snapshot)."""
    blobs = []
    for name in ("first", "second"):
        inst = Instance(unzipped[key], kind, name=name)
        inst.initialize()
        if kind == "CS":
            inst.run(0.05, 0.01)
        state = inst.fmu.getFMUState()
        blobs += [bytes(inst.fmu.serializeFMUState(state)), bytes(inst.fmu.serializeFMUState(state))]
        inst.fmu.freeFMUState(state)
        inst.free()
    assert blobs[0] == blobs[1] == blobs[2] == blobs[3]


def _edit(blob: bytes, offset: int, fmt: str, value) -> bytes:
    data = bytearray(blob)
    struct.pack_into(fmt, data, offset, value)
    return bytes(data)


# (field, struct format, value, a word of the expected message): each field a crafted state can lie about
CRAFTED = [
    ("sim.ode.n", "i", 8, "sim.ode.n = 8"),
    ("sim.ode.n", "i", -5, "sim.ode.n = -5"),
    ("sim.ode.h", "d", float("nan"), "sim.ode"),
    ("sim.ode.have_f", "i", 7, "have_f = 7"),
    ("sim.ode.x1", "d", float("inf"), "sim.ode.x[1]"),
    ("sim.ode.n_steps", "q", -3, "counters"),
    ("core.state", "i", 0, "core.state = 0"),
    ("core.state", "i", 1 << 3, "not a state of a Co-Simulation"),  # Continuous-Time Mode: Model Exchange only
    ("core.time", "d", float("nan"), "core.time = nan"),
    ("sim.disc.mode", "i", 12345, "sim.disc.mode = 12345"),
    ("sim.disc.jumps", "i", -1, "jumps"),
    ("v.y1", "d", -0.5, "state outputs differ"),
    ("v.crease_law", "i", 3, "parameters"),
    ("v.C", "d", 1.0, "derived constants"),
    ("jumper.C", "d", 1e-300, "derived constants"),
    ("ode.max_steps", "q", 10**15, "integrator options"),
    ("sim.max_steps", "q", -1, "sim.max_steps"),
    ("sim.ahead_valid", "i", 2, "ahead_valid = 2"),
    ("sim.ahead.n", "i", 8, "sim.ode.n = 8"),  # the step kept past the communication point
    ("jacobian_valid", "i", 2, "jacobian_valid = 2"),
    ("jacobian_valid", "i", 1, "cached Jacobian"),  # claims a Jacobian that was never computed here
    ("header.version", "I", 1, "header"),
    ("header.identifier", "8s", b"TMPSprin", "header"),
]


@pytest.mark.parametrize("key", JUMPERS)
@pytest.mark.parametrize("field, fmt, value, words", CRAFTED)
def test_crafted_states_are_refused_and_the_instance_stays_usable(unzipped, layout, key, field, fmt, value,
                                                                   words) -> None:
    inst = running(unzipped[key])
    state = inst.fmu.getFMUState()
    blob = bytes(inst.fmu.serializeFMUState(state))
    assert len(blob) == layout[key]["size"]
    assert call_status(inst.fmu.deserializeFMUState, _edit(blob, layout[key][field], fmt, value)) == ERROR
    status, category, message = inst.messages[-1]
    assert category == "logStatusError" and words in message, message
    # nothing changed: the instance goes on from where it was, and the unedited bytes restore
    before = inst.get("y1", "y2", "v2")
    inst.step(0.1, 0.01)
    assert finite_outputs(inst)
    restored = inst.fmu.deserializeFMUState(blob)
    inst.fmu.setFMUState(restored)
    assert inst.get("y1", "y2", "v2") == before
    inst.fmu.freeFMUState(restored)
    inst.fmu.freeFMUState(state)
    inst.free()


@pytest.mark.parametrize("key", JUMPERS)
@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_a_state_with_a_cached_jacobian_is_taken_back(unzipped, key, kind) -> None:
    """The Jacobian is computed at the first directional derivative and kept until the next change;
    a state taken then holds it, and its bytes are accepted (the check recomputes it) and restore it."""
    inst = running(unzipped[key], kind)
    states, knowns = ["der(y1)", "der(v1)", "der(y2)", "der(v2)"], ["y1", "v1", "y2", "v2", "F_ext"]
    seed = [0.3, -1.0, 2.0, 0.5, -0.25]
    before = list(inst.fmu.getDirectionalDerivative(inst.vr(*states), inst.vr(*knowns), seed))
    state = inst.fmu.getFMUState()
    restored = inst.fmu.deserializeFMUState(bytes(inst.fmu.serializeFMUState(state)))
    if kind == "CS":
        inst.step(0.1, 0.01)
    else:
        inst.set_states([0.0, 0.0, inst.get("y2")[0] + 1e-3, 0.1])
    assert list(inst.fmu.getDirectionalDerivative(inst.vr(*states), inst.vr(*knowns), seed)) != before
    inst.fmu.setFMUState(restored)
    assert list(inst.fmu.getDirectionalDerivative(inst.vr(*states), inst.vr(*knowns), seed)) == before
    inst.fmu.freeFMUState(restored)
    inst.fmu.freeFMUState(state)
    inst.free()


@pytest.mark.parametrize("key", JUMPERS)
def test_a_state_before_initialisation_with_a_nan_parameter_is_refused(unzipped, layout, key) -> None:
    """Found by the long fuzz run: before initialisation parameters may be out of bounds (checked
    when it ends) but never NaN, which getReal would return under OK."""
    inst = Instance(unzipped[key], "CS")
    state = inst.fmu.getFMUState()  # Instantiated
    blob = bytes(inst.fmu.serializeFMUState(state))
    assert call_status(inst.fmu.deserializeFMUState, _edit(blob, layout[key]["v.alpha"], "d", float("nan"))) == ERROR
    assert "parameter alpha = nan is not finite" in inst.messages[-1][2]
    restored = inst.fmu.deserializeFMUState(_edit(blob, layout[key]["v.alpha"], "d", 2.0))  # out of bounds: later
    inst.fmu.freeFMUState(restored)
    inst.fmu.freeFMUState(state)
    inst.free()


def test_states_of_another_fmu_version_or_interface_are_refused(unzipped) -> None:
    """The header names the model, the FMI version and the interface."""
    blobs = {}
    for key in ("fmi2/TMPJumper", "fmi3/TMPJumper", "fmi2/TMPSpringDamper"):
        for kind in ("ME", "CS"):
            inst = Instance(unzipped[key], kind)
            inst.initialize()
            state = inst.fmu.getFMUState()
            blobs[key, kind] = bytes(inst.fmu.serializeFMUState(state))
            inst.fmu.freeFMUState(state)
            inst.free()
    target = Instance(unzipped["fmi2/TMPJumper"], "CS")
    target.initialize()
    for source in [("fmi3/TMPJumper", "CS"), ("fmi2/TMPJumper", "ME"), ("fmi2/TMPSpringDamper", "CS")]:
        assert call_status(target.fmu.deserializeFMUState, blobs[source]) == ERROR, source
        assert "serialized state" in target.messages[-1][2]
    assert finite_outputs(target)
    target.free()


# ---- non-finite values ---------------------------------------------------------------------------

@pytest.mark.parametrize("key", JUMPERS)
@pytest.mark.parametrize("kind", ["ME", "CS"])
def test_a_huge_external_force_is_refused_at_its_bound(unzipped, key, kind) -> None:
    """F_ext = 1e308 gave der(v2) = -inf under OK; now it is outside the input's bounds (10 kN)."""
    inst = Instance(unzipped[key], kind)
    inst.initialize(F_ext=1.0)
    assert float(inst.vars["F_ext"].max) == 1e4 and float(inst.vars["F_ext"].min) == -1e4  # modelDescription
    assert call_status(inst.set, F_ext=1e308) == (DISCARD if kind == "CS" else ERROR)
    assert "input F_ext = 1e+308 rejected: allowed -10000 <= F_ext <= 10000" in inst.messages[-1][2]
    assert inst.get("F_ext") == [1.0]
    inst.set(F_ext=1e4)  # the largest allowed push: finite, or a fold limit -- never OK with NaN
    if kind == "CS":
        status = call_status(inst.step, 0.0, 0.01)
        assert status in (0, DISCARD)
        assert finite_outputs(inst)
    else:
        assert all(math.isfinite(x) for x in inst.derivatives())
    inst.free()


# (parameter, value): positive and finite, but outside the closed limits of MODEL.md; such a value
# would give NaN or inf, so the FMU refuses it
EXTREMES = [("m1", 5e-324), ("m2", 1e308), ("kM_hat", 1e308), ("kS_hat", 1e308), ("alpha", 1e-310),
            ("c", 1e308), ("d", 1e308), ("main_fold_coefficient", 1e308), ("m1", 1e-310)]


@pytest.mark.parametrize("key", ALL_FMUS)
@pytest.mark.parametrize("name, value", EXTREMES)
def test_extreme_parameters_are_an_error_at_the_end_of_initialisation(unzipped, key, name, value) -> None:
    kind = "ME" if "fmi3" in key else "CS"
    inst = Instance(unzipped[key], kind)
    inst.enter_initialization()
    inst.set(**{name: value})
    assert call_status(inst.fmu.exitInitializationMode) == ERROR
    assert f"invalid parameter {name} = " in inst.messages[-1][2] and "allowed" in inst.messages[-1][2]
    inst.free()


def test_non_finite_parameters_are_refused_when_set(unzipped) -> None:
    inst = Instance(unzipped["fmi2/TMPJumper"], "CS")
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    assert call_status(inst.set, eta=float("nan")) == ERROR
    assert "parameter eta = nan rejected" in inst.messages[-1][2]
    assert math.isfinite(inst.get("eta")[0])  # never read back as NaN under OK
    inst.free()


def test_the_physics_refuses_non_finite_derived_constants(native_physics_library) -> None:
    """Defence in depth below the bounds: the C physics (no bound table there) checks that C,
    k_eq, F(u_max) ... are finite. m1 = 5e-324 kg: C = 2 (m1 + m2) zeta omega_n with omega_n^2 =
    k_eq (m1 + m2) / (m1 m2) = inf."""
    from tmpjump.model.presets import preset_jumper

    lib = native_physics_library
    names = lib.tmp_param_names().decode().split(",")
    values = dict(preset_jumper("nonlinear").to_dict(), crease_law=0, liftoff=0)
    values["m1"] = 5e-324
    params = (ctypes.c_double * len(names))(*[float(values[n]) for n in names])
    message = ctypes.create_string_buffer(300)
    assert lib.tmp_params_check(params, message, 300) == 4  # TMP_ERR_NOT_FINITE
    assert b"non-finite C = inf" in message.value


# ---- the work bound of doStep ------------------------------------------------------------------------

@pytest.mark.parametrize("key", JUMPERS)
def test_a_long_quiet_interval_costs_little(unzipped, key) -> None:
    """The released jumper comes to rest on the ground (at about 39 s); a step of 1e6 s and one
    of 1e300 s after it end at the static equilibrium, F(u) = m2 g, with v2 = 0."""
    inst = running(unzipped[key], t_end=0.0)
    inst.step(0.0, 1e6)
    y2, v2, airborne = inst.get("y2", "v2", "airborne")
    inst.step(1e6, 1e300)
    # still there (the equilibrium is derived again at the next rest check: round-off only)
    assert v2 == 0.0 and not airborne
    assert inst.get("y2")[0] == pytest.approx(y2, abs=1e-15) and inst.get("v2") == [0.0]
    # the equilibrium: the spring carries m2 (independently: the Python force at that compression)
    from tmpjump.model.bellow_force import force
    from tmpjump.model.presets import preset_jumper

    jumper = preset_jumper("nonlinear")
    u = jumper.H0 - y2
    assert float(force(jumper.design, u)) == pytest.approx(jumper.m2 * jumper.g, rel=1e-9)
    inst.free()


@pytest.mark.parametrize("key", JUMPERS)
def test_the_work_bound_answers_discard_with_the_time_reached(unzipped, key) -> None:
    """Undamped (eta = 1) the jumper never rests: a step of 1e6 s spends the work bound and
    stops at a valid state, reported as lastSuccessfulTime; the call returns within seconds."""
    inst = running(unzipped[key], t_end=0.0, eta=1.0)
    start = time.perf_counter()
    if inst.fmi == 2:
        assert call_status(inst.step, 0.0, 1e6) == DISCARD
        last = inst.fmu.getRealStatus(2)  # fmi2LastSuccessfulTime
        assert not inst.fmu.getBooleanStatus(3)  # fmi2Terminated: the model did not end
    else:
        do_step = inst.fmu.dll.fmi3DoStep
        flags = [ctypes.c_bool() for _ in range(3)]
        last_time = ctypes.c_double(-1.0)
        do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool] + \
            [ctypes.c_void_p] * 4
        status = do_step(ctypes.c_void_p(inst.fmu.component), 0.0, 1e6, False,
                         *(ctypes.byref(f) for f in flags), ctypes.byref(last_time))
        assert status == DISCARD and not flags[1].value  # terminateSimulation false
        last = last_time.value
    assert time.perf_counter() - start < 120  # bounded (about a second here); it ran for minutes before
    message = inst.texts("logStatusDiscard")[-1]
    assert message.startswith("work bound of one doStep reached") and "shorter communication steps" in message
    assert 0.0 < last < 1e6
    assert inst.get("time")[0] == pytest.approx(last) if "time" in inst.vars else True
    assert finite_outputs(inst)
    inst.free()


# ---- after a discarded step ----------------------------------------------------------------------------

@pytest.mark.parametrize("key", JUMPERS)
def test_after_a_discarded_step_only_getters_states_terminate_and_reset(unzipped, key) -> None:
    inst = running(unzipped[key], t_end=0.0, theta_M0=math.radians(75))  # released into full stretch
    start = inst.fmu.getFMUState()
    t, status = 0.0, 0
    while status == 0:
        status = call_status(inst.step, t, 0.01)
        t += 0.01
    assert status == DISCARD
    assert call_status(inst.set, F_ext=1.0) == ERROR  # no input may be set until the discarded step is dealt with
    assert "Step Discarded" in inst.messages[-1][2]
    assert call_status(inst.step, t, 0.01) == ERROR
    assert finite_outputs(inst)  # getters are allowed
    inst.fmu.setFMUState(start)  # so is restoring a state: the master may retry
    inst.set(F_ext=0.0)
    inst.step(0.0, 0.01)
    inst.fmu.freeFMUState(start)
    inst.fmu.terminate()
    inst.fmu.reset()
    inst.initialize()
    inst.step(0.0, 0.01)
    assert finite_outputs(inst)
    inst.free()


def test_log_calls_names_fmi3_enter_initialization_mode_once(unzipped) -> None:
    inst = Instance(unzipped["fmi3/TMPJumper"], "CS", logging_on=True)
    inst.initialize()
    calls = [m for m in inst.texts("logCalls") if m.startswith("fmi3EnterInitializationMode")]
    assert len(calls) == 1 and "startTime=0" in calls[0]
    inst.free()


# ---- naive importers: explicit Euler at the DefaultExperiment stepSize ----------------------------

@pytest.mark.parametrize("key", JUMPERS)
def test_explicit_euler_at_the_default_experiment_step_runs_the_jump(native_fmus, native_jump_references,
                                                                     key) -> None:
    """fmusim, the FMU Compliance Checker, OMSimulator and PyFMI run Model Exchange with explicit
    Euler at the DefaultExperiment stepSize; fmpy's Euler at that step stands in for them."""
    from fmpy import read_model_description, simulate_fmu

    experiment = read_model_description(str(native_fmus[key])).defaultExperiment
    h, stop = float(experiment.stepSize), float(experiment.stopTime)
    result = simulate_fmu(str(native_fmus[key]), fmi_type="ModelExchange", solver="Euler", step_size=h,
                          output_interval=h, stop_time=stop, output=["airtime", "jumps"])
    ref = native_jump_references["nonlinear"]
    assert result["jumps"][-1] == 1
    # Euler is first order: 0.64 % at 1e-4 s, 0.31 % at 5e-5 s (measured); 1.5 % bounds it
    assert result["airtime"][-1] == pytest.approx(ref.airtime, rel=0.015)


@pytest.mark.parametrize("key", JUMPERS)
def test_a_run_ended_at_a_fold_limit_is_taken_back_also_a_hair_past_it(unzipped, layout, key) -> None:
    """A run ends where the fold limit's indicator was located, which can lie a hair past the
    reachable range (the fuzzer found one 4.9e-14 m beyond the fully folded bellow, whose state
    the FMU then refused to take back). Such a state is accepted; one that claims a limit it is
    not at, or is beyond the range without having ended, is not."""
    inst = Instance(unzipped[key], "CS")
    inst.initialize(F_ext=1e4)  # the largest allowed push folds the bellow completely at once
    assert call_status(inst.step, 0.0, 0.01) == DISCARD
    assert "fully folded" in inst.messages[-1][2]
    y1, H0, u_end = inst.get("y1", "H0", "u")
    state = inst.fmu.getFMUState()
    blob = bytes(inst.fmu.serializeFMUState(state))
    fields = layout[key]
    assert struct.unpack_from("i", blob, fields["sim.ended"])[0] == 1
    assert struct.unpack_from("i", blob, fields["sim.which_limit"])[0] == 2

    def at(u: float, **ints: int) -> bytes:
        y2 = y1 + H0 - u  # u = H0 - (y2 - y1)
        out = _edit(_edit(blob, fields["v.y2"], "d", y2), fields["sim.ode.x2"], "d", y2)
        for name, value in ints.items():
            out = _edit(out, fields[name.replace("_", ".", 1)], "i", value)
        return out

    past = u_end + 1e-9  # beyond the fully folded bellow (the limit lies 1e-12 of the range before it)
    restored = inst.fmu.deserializeFMUState(at(past))
    inst.fmu.setFMUState(restored)
    # the outputs follow from the restored state, not from the bytes
    assert inst.get("y2") == [y1 + H0 - past] and finite_outputs(inst)
    assert inst.get("u")[0] == pytest.approx(past, rel=1e-12)
    inst.fmu.freeFMUState(restored)
    assert call_status(inst.fmu.deserializeFMUState, at(past, sim_which_limit=1)) == ERROR
    assert "not there" in inst.messages[-1][2]
    assert call_status(inst.fmu.deserializeFMUState, at(past, sim_ended=0, sim_which_limit=0)) == ERROR
    assert "outside the reachable range" in inst.messages[-1][2]
    inst.fmu.freeFMUState(state)
    inst.free()


@pytest.mark.parametrize("key", JUMPERS)
def test_the_fold_limit_error_of_a_too_large_euler_step_says_what_to_change(native_fmus, key) -> None:
    # In a process of its own: a simulate_fmu call that raises leaves its instance allocated with
    # logger callbacks fmpy has released (tests/test_python_fmu_behaviour.py, refused_simulation).
    import sys

    code = ("import os\n"
            "from fmpy import simulate_fmu\n"
            "try:\n"
            f"    simulate_fmu({str(native_fmus[key])!r}, fmi_type='ModelExchange', solver='Euler', step_size=1e-3,\n"
            "                 output_interval=1e-3, stop_time=0.63,\n"
            "                 logger=lambda *args: print('LOG', args[-1].decode(), flush=True))\n"
            "    print('RETURNED', flush=True)\n"
            "except Exception as exc:\n"
            "    print('RAISED', type(exc).__name__, flush=True)\n"
            "os._exit(0)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert "RAISED FMICallException" in done.stdout, done.stdout + done.stderr
    message = [line[4:] for line in done.stdout.splitlines() if line.startswith("LOG fold limit")][-1]
    assert message.startswith("fold limit reached at t = 0.04")
    assert "its last step here: 0.001 s" in message and "variable-step solver" in message
    assert "h <= 2.3e-4 s" in message and "C/k_eq = 0.001 s" in message


def test_the_work_bound_is_an_early_return_when_the_fmi3_master_allows_it(unzipped) -> None:
    """FMI 3 with earlyReturnAllowed: the spent budget returns OK with earlyReturn at the time reached,
    and the master goes on from there."""
    from fmpy import read_model_description
    from fmpy.fmi3 import FMU3Slave

    directory = unzipped["fmi3/TMPJumper"]
    md = read_model_description(directory)
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=directory, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="early")
    fmu.instantiate(earlyReturnAllowed=True)
    eta = next(v.valueReference for v in md.modelVariables if v.name == "eta")
    fmu.enterInitializationMode(startTime=0.0)
    fmu.setFloat64([eta], [1.0])  # undamped: never rests
    fmu.exitInitializationMode()
    _, terminate, early, last = fmu.doStep(0.0, 1e6)
    assert early and not terminate and 0.0 < last < 1e6
    _, terminate, early2, last2 = fmu.doStep(last, 1e6 - last)  # goes on from the time reached
    assert early2 and last2 > last
    fmu.terminate()
    fmu.freeInstance()


def test_a_state_with_an_undefined_nan_tolerance_is_taken_back(unzipped) -> None:
    """Found by the fuzzer's own-state check: a tolerance (or stop time) that the importer passed
    as NaN but marked undefined is ignored, so the state that holds it is a valid one."""
    inst = Instance(unzipped["fmi2/TMPJumper"], "CS")
    setup = inst.fmu.dll.fmi2SetupExperiment
    setup.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_double]
    assert setup(ctypes.c_void_p(inst.fmu.component), 0, float("nan"), 0.0, 0, float("nan")) == 0
    state = inst.fmu.getFMUState()
    restored = inst.fmu.deserializeFMUState(inst.fmu.serializeFMUState(state))
    inst.fmu.setFMUState(restored)
    inst.fmu.freeFMUState(restored)
    inst.fmu.freeFMUState(state)
    inst.free()
