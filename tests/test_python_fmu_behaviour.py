"""The pythonfmu FMUs as components a master relies on: FMU state, several instances, bad input.

FMU state: simulate, save, step, restore, step again must give bit-identical outputs (in the same
instance, and in another instance through the serialized bytes). Bad input must give a logged
Error message naming the cause, delivered whatever ``loggingOn`` says, and a refused
initialization or step (invalid parameters make exitInitializationMode return Error, bad inputs
refuse the step with Discard), and never take the
importing process down, not even when the refused instance is used, reset and freed afterwards.
"""

from __future__ import annotations

import math
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

import tmpjump.model.bellow_force as force_module
from tmpjump.model.presets import preset_jumper

from test_python_fmus import (JUMPER_OUTPUTS, SD_OUTPUTS, Slave, preset_start_values, slave,  # noqa: F401
                              unzipped)

REAL_OUTPUTS = tuple(o for o in JUMPER_OUTPUTS if o not in ("airborne", "jumps"))


def snapshot(s: Slave, names: tuple[str, ...] = JUMPER_OUTPUTS) -> bytes:
    """The outputs as raw bytes: equality means bit-identical."""
    return b"".join(struct.pack("<d", float(v)) for v in s.get(*names))


def run(s: Slave, t0: float, steps: int, h: float, forces: list[float] | None = None) -> list[bytes]:
    """``steps`` communication steps from t0, optionally with a new F_ext before each; the outputs after each."""
    out = []
    for k in range(steps):
        if forces is not None:
            s.set(F_ext=forces[k])
        assert s.step(t0 + k * h, h) == 0, s.errors()
        out.append(snapshot(s))
    return out


# -- FMU state -----------------------------------------------------------------------------------
@pytest.mark.parametrize("t_save", [0.02, 0.2])  # on the ground before lift-off (0.0317 s); in flight
def test_get_and_set_state_replays_bit_identically(slave: Any, t_save: float) -> None:
    h = 0.005
    j = slave("TMPJumper")
    n_save = round(t_save / h)
    run(j, 0.0, n_save, h)
    state = j.fmu.getFMUstate()
    forces = [0.0] * 20 + [1.5] * 30 + [0.0] * 40  # a push on m2 after the save, then release
    first = run(j, t_save, len(forces), h, forces)
    j.set(F_ext=0.0)
    j.fmu.setFMUstate(state)
    second = run(j, t_save, len(forces), h, forces)
    j.fmu.freeFMUstate(state)
    assert first == second
    assert j.errors() == []


def test_serialized_state_restores_in_another_instance(slave: Any) -> None:
    h = 0.01
    a = slave("TMPJumper", instance_name="a")
    run(a, 0.0, 15, h)  # in flight at 0.15 s
    state = a.fmu.getFMUstate()
    data = a.fmu.serializeFMUstate(state)
    a.fmu.freeFMUstate(state)
    expected = run(a, 0.15, 30, h)
    # another instance, configured differently, takes the saved state over completely
    b = slave("TMPJumper", instance_name="b", parameters=preset_start_values("linear"))
    restored = b.fmu.deSerializeFMUstate(data)
    b.fmu.setFMUstate(restored)
    b.fmu.freeFMUstate(restored)
    assert b.get("alpha", "eta") == a.get("alpha", "eta")
    assert run(b, 0.15, 30, h) == expected
    assert a.errors() == b.errors() == []


def test_spring_damper_state_holds_its_inputs(slave: Any) -> None:
    sd = slave("TMPSpringDamper")
    sd.set(u=0.05, u_dot=0.1)
    before = snapshot(sd, SD_OUTPUTS)
    state = sd.fmu.getFMUstate()
    sd.set(u=0.09, u_dot=-0.3)
    assert snapshot(sd, SD_OUTPUTS) != before
    sd.fmu.setFMUstate(state)
    sd.fmu.freeFMUstate(state)
    assert snapshot(sd, SD_OUTPUTS) == before and sd.get("u", "u_dot") == [0.05, 0.1]


def test_corrupt_serialized_state_is_refused_and_the_instance_goes_on(slave: Any) -> None:
    j = slave("TMPJumper")
    run(j, 0.0, 5, 0.01)
    before = snapshot(j)
    bad = j.fmu.deSerializeFMUstate(b"this is not a state")
    j.fmu.setFMUstate(bad)
    j.fmu.freeFMUstate(bad)
    assert any("corrupt serialized state" in m for m in j.errors())
    assert snapshot(j) == before
    assert j.step(0.05, 0.01) == 0


# -- several instances in one process --------------------------------------------------------------
def test_instances_are_independent(slave: Any) -> None:
    h = 0.01
    alone = {}
    for preset in ("nonlinear", "linear"):
        s = slave("TMPJumper", instance_name=f"alone_{preset}", parameters=preset_start_values(preset))
        alone[preset] = run(s, 0.0, 40, h)
    together = {p: slave("TMPJumper", instance_name=f"together_{p}", parameters=preset_start_values(p))
                for p in alone}
    sd = slave("TMPSpringDamper", instance_name="spring", parameters=preset_start_values("linear"))
    interleaved: dict[str, list[bytes]] = {p: [] for p in alone}
    for k in range(40):
        for preset, s in together.items():
            interleaved[preset] += run(s, k * h, 1, h)
        sd.set(u=0.001 * k)
    assert interleaved == alone
    assert alone["nonlinear"] != alone["linear"]
    design = preset_jumper("linear").design
    assert sd.get("F_spring")[0] == pytest.approx(float(force_module.force(design, 0.039)), rel=1e-12)


# -- bad input -----------------------------------------------------------------------------------
BAD_PARAMETERS = [
    ("alpha", 2.0, "alpha"),
    ("eta", 1.5, "eta"),
    ("N", 0, "N"),
    ("m1", -0.01, "m1"),
    ("d", math.nan, "d"),
    ("theta_2", 0.5, "theta_2"),  # below theta_1 = 38 deg
    ("u_max", 0.3, "u_max"),  # beyond the fully folded 236.9 mm
    ("crease_law", 2, "crease_law"),
]


@pytest.mark.parametrize("name", ["TMPSpringDamper", "TMPJumper"])
@pytest.mark.parametrize("parameter, value, named", BAD_PARAMETERS)
def test_parameter_out_of_bounds_gives_a_logged_error_and_no_step(slave: Any, name: str, parameter: str,
                                                                  value: Any, named: str) -> None:
    s = slave(name, parameters={parameter: value})
    assert s.init_status == 3  # fmi2Error (our build of pythonfmu's binary: a slave's exception is an Error)
    errors = s.errors()
    assert errors and errors[0].startswith(f"invalid parameters: invalid {named} = ")
    assert "allowed" in errors[0]
    assert all(math.isnan(x) for x in s.get("H0", "k_eq", "C"))  # not silent: logged above
    assert s.step(0.0, 0.01) == 2
    assert "not completed (Discard)" in s.errors()[-1] and f"invalid {named}" in s.errors()[-1]
    # the process is fine: a new instance next to the broken one works
    ok = slave(name, instance_name="fresh")
    assert ok.step(0.0, 0.01) == 0 and ok.errors() == []


@pytest.mark.parametrize("logging_on", [False, True])
def test_errors_reach_the_logger_once_whatever_logging_on_says(slave: Any, logging_on: bool) -> None:
    s = slave("TMPJumper", parameters={"alpha": 52.0}, logging_on=logging_on)
    assert s.init_status == 3
    refused = [m for m in s.errors() if m.startswith("invalid parameters: invalid alpha = 52")]
    assert len(refused) == 1, s.messages
    assert "(2979.38 deg): allowed " in refused[0] and " deg <= alpha <= " in refused[0]  # display unit too


def test_a_refused_instance_can_be_reset_and_used(slave: Any) -> None:
    s = slave("TMPJumper", parameters={"alpha": 52.0})
    assert s.init_status == 3
    s.fmu.reset()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    assert s.step(0.0, 0.01) == 0


def refused_simulation(fmu: Path, start_values: dict[str, Any]) -> subprocess.CompletedProcess:
    """``fmpy.simulate_fmu(fmu, start_values=...)`` with every other default, in a process of its own.

    A simulate_fmu call that raises leaves its instance allocated (fmpy frees it only after a
    finished run) with a pointer to logger callbacks that fmpy has already released; a test session
    that goes on must not carry such an instance, so the call runs in a fresh process, as in a
    user's script. Prints fmpy's log lines, then ``RAISED <exception>`` or ``RETURNED <rows>``."""
    code = (
        "import os, sys\n"
        "from fmpy import simulate_fmu\n"
        "try:\n"
        f"    rows = simulate_fmu({str(fmu)!r}, start_values={start_values!r})\n"
        "    print('RETURNED', len(rows), flush=True)\n"
        "except Exception as exc:\n"
        "    print('RAISED', type(exc).__name__, exc, flush=True)\n"
        "os._exit(0)\n")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)


def test_default_simulate_fmu_raises_and_logs_for_a_bad_parameter(python_fmus: dict[str, Path]) -> None:
    """A user's first call, with every default of fmpy (debug_logging=False, fmpy's own logger that
    prints): alpha given in degrees by mistake must raise, with the reason printed."""
    done = refused_simulation(python_fmus["TMPJumper"], {"alpha": 52})
    assert done.returncode == 0, done.stderr
    assert "RAISED FMICallException fmi2ExitInitializationMode failed with status 3 (error)" in done.stdout, done.stdout
    # once, with the value in the display unit too (the allowed range is the model's: MODEL.md "Limits")
    assert done.stdout.count("invalid alpha = 52 rad (2979.38 deg): allowed ") == 1, done.stdout


def test_initial_compression_outside_the_reachable_range_is_an_error(slave: Any) -> None:
    j = slave("TMPJumper", parameters={"u0": 0.5})
    assert any("invalid u0 = 0.5" in m and "reachable range" in m for m in j.errors())
    assert j.step(0.0, 0.01) == 2


def test_fixed_parameter_cannot_change_after_initialization(slave: Any) -> None:
    j = slave("TMPJumper")
    j.set(alpha=0.7)
    assert any("parameter alpha is fixed after initialization" in m for m in j.errors())
    assert j.get("alpha")[0] == pytest.approx(math.radians(30.0), rel=1e-15)
    assert j.step(0.0, 0.01) == 0


def test_compression_outside_the_reachable_range_is_refused(slave: Any) -> None:
    sd = slave("TMPSpringDamper")
    sd.set(u=0.3)  # the bellow is fully folded at 236.9 mm
    assert any(m.startswith("input u: compression u = 0.3 m") and "reachable range" in m for m in sd.errors())
    assert all(math.isnan(x) for x in sd.get("F", "F_spring", "theta_M", "energy"))
    assert sd.step(0.0, 0.01) == 2
    sd.set(u=0.05)  # an input error lasts only as long as the input is bad
    assert sd.step(0.0, 0.01) == 0
    assert sd.get("F_spring")[0] == pytest.approx(
        float(force_module.force(preset_jumper("nonlinear").design, 0.05)), rel=1e-12)


@pytest.mark.parametrize("name, inputs, affected", [("TMPSpringDamper", {"u": math.nan}, "F_spring"),
                                                    ("TMPSpringDamper", {"u_dot": math.inf}, "F_damper"),
                                                    ("TMPJumper", {"F_ext": math.nan}, None)])
def test_non_finite_input_is_refused(slave: Any, name: str, inputs: dict, affected: str | None) -> None:
    s = slave(name)
    assert s.step(0.0, 0.01) == 0
    before = snapshot(s) if name == "TMPJumper" else None
    s.set(**inputs)
    (input_name,) = inputs
    assert any(f"input {input_name} = " in m and "not a finite number" in m for m in s.errors())
    if affected:  # the force element's outputs follow its inputs: NaN, with the error logged
        assert math.isnan(s.get(affected)[0])
    assert s.step(0.01, 0.01) == 2
    if before is not None:
        assert snapshot(s) == before  # the refused step changed nothing
    s.set(**{input_name: 0.0})
    assert s.step(0.01, 0.01) == 0


@pytest.mark.parametrize("push, limit", [(40.0, "fully folded (theta_M = 0 deg)"),
                                         (-40.0, "full stretch (theta_M = 90 deg)")])
def test_fold_limit_in_flight_discards_the_step(slave: Any, push: float, limit: str) -> None:
    h = 0.01
    j = slave("TMPJumper")
    run(j, 0.0, 10, h)
    assert j.get("airborne")[0]
    saved = j.fmu.getFMUstate()
    j.set(F_ext=push)  # a large force on m2 in flight folds or stretches the bellow to its limit
    t = 0.1
    while True:
        before = snapshot(j)
        if j.step(t, h) == 2:
            break
        t += h
        assert t < 0.2, "the fold limit was not reached"
    assert snapshot(j) == before  # the refused step changed nothing
    message = j.errors()[-1]
    assert "not completed (Discard)" in message and "fold limit reached at t = " in message and limit in message
    # the master rolls back to before the push and carries on without it
    j.fmu.setFMUstate(saved)
    j.fmu.freeFMUstate(saved)
    j.set(F_ext=0.0)
    assert j.step(0.1, h) == 0 and j.get("airborne")[0]


def test_bad_step_size_is_refused(slave: Any) -> None:
    j = slave("TMPJumper")
    assert j.step(0.0, 0.0) == 2
    assert "communication step must be finite and > 0 s" in j.errors()[-1]


def test_libcosim_reports_a_refused_step_without_crashing(python_fmus: dict[str, Path]) -> None:
    """A step refused in flight (40 N pushes the bellow to its fold limit) is an error of the
    execution, not a crash. (libcosim 0.0.6 aborts the whole process when an FMU's
    exitInitializationMode fails, native or pythonfmu alike, so invalid parameters are not tried here.)"""
    from libcosimpy.CosimEnums import CosimErrorCode, CosimExecutionState
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.FATAL)  # the refused step is expected here
    execution = CosimExecution.from_step_size(step_size=10_000_000)
    index = execution.add_local_slave(
        local_slave=CosimLocalSlave(fmu_path=str(python_fmus["TMPJumper"]), instance_name="jumper"))
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    assert execution.real_initial_value(index, refs["F_ext"], 40.0)
    assert not execution.simulate_until(target_time=1_000_000_000)
    status = execution.status()
    assert status.current_time < 1_000_000_000  # stopped at the refused step
    assert (status.state, status.error_code) != (CosimExecutionState.STOPPED.value, CosimErrorCode.SUCCESS.value)
