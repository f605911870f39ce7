"""Speed of the pythonfmu FMUs: the standard release jump through fmpy, and the cost per doStep.

Run from a checkout (builds the FMUs into a temporary directory unless --fmu-dir is given)::

    python benchmarks/bench_python_fmu.py [--repeat 3] [--fmu-dir build/fmus] [--json]

Measured, each as the best of ``--repeat`` runs (wall clock, ``time.perf_counter``):

* the reference solver's release jump in one run (``tmpjump.simulation.solver.release_jump``), for scale;
* the release jump of TMPJumper through ``fmpy.simulate_fmu`` at communication steps of 1, 10 and
  50 ms (stop at 0.63 s, all outputs recorded), and its cost per doStep (wall time / steps);
* a bare fmpy FMU2Slave loop of doStep calls at 1 ms (no outputs read): the cost of doStep alone;
* the same slave class stepped in-process without FMI (the pythonfmu C layer left out);
* TMPSpringDamper: one set u / doStep / get outputs cycle.

The figures are ratios to the reference jump as well as absolute times: absolute times depend on
the machine, the ratios much less.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from fmu_timing import STOP, bare_do_steps, best_of, fmpy_jump



def in_process_do_steps(step: float) -> int:
    """The TMPJumper slave class stepped directly in Python (no FMI, no pythonfmu C layer)."""
    from tmpjump.paths import fmu_src_dir

    sys.path.insert(0, str(fmu_src_dir() / "pythonfmu"))
    try:
        from TMPJumper import TMPJumper
    finally:
        sys.path.pop(0)
    slave = TMPJumper(instance_name="bench")
    slave.exit_initialization_mode()
    n = int(round(STOP / step))
    for k in range(n):
        assert slave.do_step(k * step, step)
    return n


def spring_damper_cycles(fmu: Path, count: int) -> int:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [vr[n] for n in ("F", "F_spring", "F_damper", "theta_M", "folding_ratio", "energy")]
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu)), modelIdentifier="TMPSpringDamper",
                      instanceName="bench")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    for k in range(count):
        slave.setReal([vr["u"], vr["u_dot"]], [0.1 * k / count, 0.1])
        slave.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
        slave.getReal(outputs)
    slave.terminate()
    slave.freeInstance()
    return count


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per figure (best is reported)")
    parser.add_argument("--fmu-dir", type=Path, default=None,
                        help="directory with python/TMPJumper.fmu (default: build into a temporary directory)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args(argv)

    from tmpjump.model.presets import preset_jumper
    from tmpjump.simulation.solver import release_jump

    with tempfile.TemporaryDirectory() as tmp:
        if args.fmu_dir is None:
            from tmpjump.fmi.python_fmus import build

            t0 = time.perf_counter()
            build(Path(tmp))
            build_time = time.perf_counter() - t0
            fmu_dir = Path(tmp)
        else:
            build_time, fmu_dir = float("nan"), args.fmu_dir
        jumper_fmu = fmu_dir / "python" / "TMPJumper.fmu"
        sd_fmu = fmu_dir / "python" / "TMPSpringDamper.fmu"

        figures: dict[str, Any] = {"build_s": build_time}
        t_ref, ref = best_of(args.repeat, lambda: release_jump(preset_jumper("nonlinear")))
        figures["reference_jump_s"] = t_ref
        for step in (1e-3, 1e-2, 5e-2):
            t, (airtime, clearance) = best_of(args.repeat, lambda: fmpy_jump(jumper_fmu, step))
            n = int(round(STOP / step))
            key = f"fmpy_{step * 1e3:g}ms"
            figures[key] = {"wall_s": t, "steps": n, "per_doStep_ms": 1e3 * t / n, "ratio_to_reference": t / t_ref,
                            "airtime_rel_error": abs(airtime - ref.airtime) / ref.airtime,
                            "clearance_rel_error": abs(clearance - ref.clearance) / ref.clearance}
        t, (n, _) = best_of(args.repeat, lambda: bare_do_steps(jumper_fmu, 1e-3))
        figures["bare_doStep_1ms"] = {"wall_s": t, "steps": n, "per_doStep_ms": 1e3 * t / n}
        t, n = best_of(args.repeat, lambda: in_process_do_steps(1e-3))
        figures["in_process_do_step_1ms"] = {"wall_s": t, "steps": n, "per_do_step_ms": 1e3 * t / n}
        count = 2000
        t, _ = best_of(args.repeat, lambda: spring_damper_cycles(sd_fmu, count))
        figures["spring_damper_cycle_us"] = 1e6 * t / count

    if args.json:
        print(json.dumps(figures, indent=2))
        return 0
    print(f"FMU build (both FMUs):                       {figures['build_s']:8.2f} s")
    print(f"reference release jump (one solver run):     {t_ref:8.3f} s")
    for step in ("1", "10", "50"):
        f = figures[f"fmpy_{step}ms"]
        print(f"fmpy simulate_fmu, {step:>2} ms steps: {f['wall_s']:7.3f} s = {f['ratio_to_reference']:5.2f} x reference, "
              f"{f['steps']:4d} steps, {f['per_doStep_ms']:6.2f} ms per doStep "
              f"(airtime error {f['airtime_rel_error']:.1e}, clearance {f['clearance_rel_error']:.1e})")
    bare, inproc = figures["bare_doStep_1ms"], figures["in_process_do_step_1ms"]
    print(f"bare doStep loop at 1 ms (no outputs read):  {bare['per_doStep_ms']:8.3f} ms per doStep")
    print(f"same slave in-process, no FMI layer:         {inproc['per_do_step_ms']:8.3f} ms per do_step "
          f"(FMI + recording overhead {figures['fmpy_1ms']['per_doStep_ms'] / inproc['per_do_step_ms']:.2f} x)")
    print(f"TMPSpringDamper set/doStep/get cycle:        {figures['spring_damper_cycle_us']:8.1f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
