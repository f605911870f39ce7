"""What a fixed-step importer vendor would run: fmpy's Model Exchange loop with explicit Euler at
step = output interval (1, 0.5, 0.2, 0.1, 0.05 ms) on every jumper case of the cross-check kit.

Prints, per case and step, the band verdict (the export's own :func:`euler_trials`) and the airtime
(first to last sample with y1 > 0 on the output grid) against the reference's. Takes a few minutes.

    python scripts/euler_steps.py [FMU_DIR]     (default: the built FMUs, build/fmus/)
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from tmpjump.harness import crosscheck as xc
from tmpjump.paths import default_fmu_dir


def airtime(t: np.ndarray, y1: np.ndarray) -> float:
    """First to last output sample with the lower mass off the ground, s (0 if it never lifts off)."""
    up = np.flatnonzero(y1 > 0)
    return float(t[up[-1]] - t[up[0]]) if up.size else 0.0


def main() -> None:
    fmu_dir = Path(sys.argv[1]) if len(sys.argv) > 1 else default_fmu_dir()
    with tempfile.TemporaryDirectory() as tmp:
        fmus = xc.case_fmus(fmu_dir, Path(tmp), "x86_64-linux")
        for (fmi, name), fmu in sorted(fmus.items()):
            case = xc.CASES[name]
            if fmi != 2 or case.model != "TMPJumper":
                continue
            ref = xc.reference_table(case)
            t_air = airtime(ref["time"], ref["y1"])
            print(f"{name} (FMI 2 ME), reference airtime {t_air * 1e3:.1f} ms", flush=True)
            trials = xc.euler_trials(fmu, case, ref)
            for trial in trials:
                if trial.result is None:
                    print(f"  h = {trial.step * 1e3:g} ms: {trial.outcome}", flush=True)
                    continue
                air = airtime(trial.result["time"], trial.result["y1"])
                print(f"  h = {trial.step * 1e3:g} ms: {trial.outcome}; FMI cross-check band: "
                      f"{'inside' if trial.cross_check_passed else 'outside'}; airtime {air * 1e3:.1f} ms "
                      f"({(air / t_air - 1) * 100:+.2f} %)", flush=True)
            print(f"  ReadMe: {xc.euler_advice(trials)}", flush=True)


if __name__ == "__main__":
    main()
