"""Co-Simulation of the native TMPJumper when the input changes between communication points.

The CS engine may step past a communication point and present the state there from its dense output
(tmp_simulate.h, step_past_end); a new input value must restart it from that point instead of
going on with the step taken under the old input. Here F_ext presses the upper mass down for 70 ms and
is then released (and pressed again); at 1 ms and at 7 ms communication steps the FMU's states must
follow the reference solver under the same step sequence of F_ext. Going on with the old input for
the rest of a step would be off by about 1e-4 m.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from tmpjump import preset_jumper
from tmpjump.model.dynamics import JumperSystem
from tmpjump.simulation.history import StepSequence
from tmpjump.simulation.solver import simulate

# input changes and samples on the grid of both communication steps (multiples of 7 ms)
PRESS = StepSequence(times=(0.0, 0.07, 0.091), values=(0.3, 0.0, 0.2))
SAMPLES = (0.049, 0.07, 0.084, 0.098, 0.14)


@lru_cache(maxsize=1)  # the same reference for both communication steps
def reference_states() -> dict[float, np.ndarray]:
    system = JumperSystem(preset_jumper("nonlinear"))
    return {t: simulate(system, PRESS, t_end=t).final_state for t in SAMPLES}


@pytest.mark.parametrize("step", [1e-3, 7e-3])
def test_cs_follows_a_changing_input(native_fmus, tmp_path, step) -> None:
    fmu = native_fmus["fmi2/TMPJumper"]
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu), str(tmp_path)), modelIdentifier="TMPJumper",
                      instanceName="steps")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    got, t, k = {}, 0.0, 0
    while t < max(SAMPLES) - 1e-12:
        slave.setReal([vr["F_ext"]], [PRESS(t + 0.5 * step)])  # the value over [t, t + step)
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=step)
        k += 1
        t = k * step
        for sample in SAMPLES:
            if abs(t - sample) < 1e-12:
                got[sample] = np.array(slave.getReal([vr[n] for n in ("y1", "v1", "y2", "v2")]))
    slave.terminate()
    slave.freeInstance()
    ref = reference_states()
    for sample in SAMPLES:
        np.testing.assert_allclose(got[sample], ref[sample], rtol=1e-6, atol=1e-8, err_msg=f"t = {sample}")
    assert len(got) == len(SAMPLES)
