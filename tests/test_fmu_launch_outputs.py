"""TMPJumper's launch and best-flight outputs: what a user reads at the end of a long simulation.

After the release jump the jumper rebounds into small hops, so the per-flight ``airtime`` at the
end of a run longer than the jump is that of a hop. The launch outputs must keep the first
flight's values and the best-flight outputs the largest ones, in every FMU and interface, however
long the run. Expected values: the independent oracle (tests/oracle_model.py), which integrates
the first flight on its own.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

import oracle_model as oracle
from helpers import oracle_params

LAUNCH = ("launch_airtime", "launch_clearance", "launch_t_liftoff", "launch_t_landing")
OUTPUTS = LAUNCH + ("best_airtime", "best_clearance", "airtime", "clearance", "jumps", "airborne")
STOP = 1.0  # s: past the release jump (landing at ~0.61 s) and into the hops after it

# The oracle and the FMUs integrate independently at rtol ~1e-10; the pythonfmu FMU restarts its
# integrator every step, the harness's tolerance for it is 1e-5 relative, used here for all.
REL = 1e-5

# start values of the FMU, and the same jumper for the oracle in the user's units (the nonlinear
# preset with these overrides, converted by tests/helpers.py, not by the package)
CASES = {
    "printed model": ({}, {}),
    # this design ends a default-length run on a 14.7 ms hop
    "tangent law, theta_M0 = 52 deg": (
        {"crease_law": 1, "theta_M0": math.radians(52.0)}, {"crease_law": "tangent", "theta_M0_deg": 52.0}),
}


def _oracle_first_flight(user: dict) -> dict:
    return oracle.jump(oracle_params("nonlinear", **user))


def _check(result: np.ndarray, ref: dict, where: str) -> None:
    last = result[-1]
    assert last["jumps"] >= 2, f"{where}: the run should go on past the release jump into the hops"
    assert float(last["launch_airtime"]) == pytest.approx(ref["airtime"], rel=REL), where
    assert float(last["launch_clearance"]) == pytest.approx(ref["clearance"], rel=REL), where
    assert float(last["launch_t_liftoff"]) == pytest.approx(ref["t_liftoff"], rel=REL), where
    assert float(last["launch_t_landing"]) == pytest.approx(ref["t_landing"], rel=REL), where
    # the hops after the release jump are smaller: the best flight is the launch
    assert float(last["best_airtime"]) == pytest.approx(ref["airtime"], rel=REL), where
    assert float(last["best_clearance"]) == pytest.approx(ref["clearance"], rel=REL), where
    # ... while the per-flight outputs describe the latest, much smaller hop
    assert 0.0 < float(last["airtime"]) < 0.2 * ref["airtime"], where
    # before the first landing the launch airtime is 0 and the launch clearance follows the flight
    t = result["time"]
    before = (t > ref["t_liftoff"] + 1e-3) & (t < ref["t_landing"] - 1e-3)
    assert np.all(result["launch_airtime"][before] == 0.0), where
    assert np.all(np.diff(result["launch_clearance"][before]) >= 0.0), where
    assert np.all(result["launch_clearance"][before] == result["best_clearance"][before]), where


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("key, fmi_type", [("fmi2/TMPJumper", "CoSimulation"), ("fmi3/TMPJumper", "ModelExchange"),
                                           ("fmi3/TMPJumper", "CoSimulation"), ("fmi2/TMPJumper", "ModelExchange")])
def test_native_launch_outputs_keep_the_release_jump(native_fmus: dict[str, Path], key: str, fmi_type: str,
                                                     case: str) -> None:
    start, jumper = CASES[case]
    result = simulate_fmu(str(native_fmus[key]), fmi_type=fmi_type, start_values=start, output=list(OUTPUTS),
                          stop_time=STOP, output_interval=1e-3)
    _check(result, _oracle_first_flight(jumper), f"{key} {fmi_type}, {case}")


@pytest.mark.parametrize("case", list(CASES))
def test_pythonfmu_launch_outputs_keep_the_release_jump(python_fmus: dict[str, Path], case: str) -> None:
    start, jumper = CASES[case]
    result = simulate_fmu(str(python_fmus["TMPJumper"]), start_values=start, output=list(OUTPUTS),
                          stop_time=STOP, output_interval=1e-2)
    _check(result, _oracle_first_flight(jumper), f"python/TMPJumper, {case}")


@pytest.mark.parametrize("key", ["fmi3/TMPJumper", "python"])
def test_launch_outputs_survive_a_saved_and_restored_state(native_fmus: dict[str, Path],
                                                           python_fmus: dict[str, Path], key: str) -> None:
    """The records are part of the FMU state: a state saved in flight, restored after the landing,
    gives back the in-flight records (launch airtime still 0)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    path = python_fmus["TMPJumper"] if key == "python" else native_fmus[key]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(path))
    if md.fmiVersion.startswith("3"):
        fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier)
        fmu.instantiate()
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        get = lambda: fmu.getFloat64([vr[n] for n in LAUNCH])  # noqa: E731
    else:
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        get = lambda: fmu.getReal([vr[n] for n in LAUNCH])  # noqa: E731
    h, t = 0.01, 0.0

    def run_to(t_end: float) -> float:
        nonlocal t
        while t < t_end - 1e-9:
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t += h
        return t

    run_to(0.3)  # in the first flight
    saved, in_flight = fmu.getFMUState(), get()
    assert in_flight[0] == 0.0 and in_flight[1] > 0.1
    run_to(0.7)  # past its landing
    assert get()[0] > 0.4
    fmu.setFMUState(saved)
    assert get() == in_flight
    fmu.freeFMUState(saved)
    fmu.terminate()
    fmu.freeInstance()
