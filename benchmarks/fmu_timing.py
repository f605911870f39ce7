"""Timing helpers shared by the FMU benchmarks (bench_native_fmu.py, bench_python_fmu.py)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable

STOP = 0.63  # s: the nonlinear preset's release jump lands at 0.6085 s and hops again at 0.6576 s


def best_of(repeat: int, run: Callable[[], Any]) -> tuple[float, Any]:
    """Smallest wall time of ``repeat`` runs (s), and the last result."""
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - t0)
    return min(times), result


def fmpy_jump(fmu: Path, step: float, fmi_type: str = "CoSimulation") -> tuple[float, float]:
    """The standard release jump through fmpy.simulate_fmu: the FMU's airtime (s) and clearance (m)."""
    from fmpy import simulate_fmu

    r = simulate_fmu(str(fmu), fmi_type=fmi_type, stop_time=STOP, output_interval=step,
                     step_size=step if fmi_type == "CoSimulation" else None)
    return float(r["airtime"][-1]), float(r["clearance"][-1])


def bare_do_steps(fmu: Path, step: float) -> tuple[int, float]:
    """doStep from 0 to STOP through fmpy's FMU2Slave: the number of steps and the airtime at the end."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu))
    unzipped = extract(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="TMPJumper", instanceName="bench")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    n = int(round(STOP / step))
    for k in range(n):
        slave.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
    vr = next(v.valueReference for v in md.modelVariables if v.name == "airtime")
    (airtime,) = slave.getReal([vr])
    slave.terminate()
    slave.freeInstance()
    return n, airtime
