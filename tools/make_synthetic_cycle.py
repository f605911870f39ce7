"""Write the SYNTHETIC example load-unload test examples/cycle_synthetic.csv (not a measurement).

The data come from the model, not from a tester: five compress-and-release cycles of the
``nonlinear`` preset to u_max = 110 mm, with

* hysteresis: loading ``(1 + b) F(u)``, release ``(1 - b) F(u)`` with ``b = (1 - eta)/(1 + eta)``,
  so that the exact energy ratio of each cycle is the preset's eta = 0.89;
* cycle-to-cycle softening: cycle k's forces scaled by ``1 - 0.005 (k - 1)``;
* a load-cell preload of 0.03 N on every force, Gaussian force noise of 0.01 N (seed 16), and a
  tester's resolution (0.001 mm, 0.0001 N).

Run ``python tools/make_synthetic_cycle.py [--out FILE]``; tests/test_cycle.py checks that the
committed file is exactly this script's output and that ``tmpjump cycle`` recovers eta from it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from tmpjump.model.bellow_force import force
from tmpjump.model.presets import preset_jumper

ETA = 0.89
U_MAX_MM = 110.0
STEP_MM = 1.0
CYCLES = 5
SOFTENING = 0.005
PRELOAD_N = 0.03
NOISE_N = 0.01
SEED = 16


def synthetic_rows() -> list[tuple[int, float, float]]:
    """(cycle, u mm, F N) rows of the synthetic test, in time order."""
    design = preset_jumper("nonlinear").design
    b = (1.0 - ETA) / (1.0 + ETA)
    up = np.arange(0.0, U_MAX_MM + STEP_MM / 2, STEP_MM)
    down = up[::-1][1:]
    rng = np.random.default_rng(SEED)
    rows = []
    for k in range(1, CYCLES + 1):
        scale = 1.0 - SOFTENING * (k - 1)
        load = (1.0 + b) * scale * force(design, up * 1e-3)
        release = (1.0 - b) * scale * force(design, down * 1e-3)
        u = np.concatenate([up, down])
        F = np.concatenate([load, release]) + PRELOAD_N + rng.normal(0.0, NOISE_N, u.size)
        rows += [(k, round(float(x), 3), round(float(f), 4)) for x, f in zip(u, F)]
    return rows


def synthetic_text() -> str:
    lines = ["# SYNTHETIC DATA, not a measurement: made by tools/make_synthetic_cycle.py from the model",
             f"# (preset nonlinear, u_max {U_MAX_MM:g} mm, hysteresis for eta = {ETA:g}, preload {PRELOAD_N:g} N,",
             f"# force noise sd {NOISE_N:g} N, cycle-to-cycle softening {SOFTENING:g} per cycle).",
             "cycle,u_mm,F_N"]
    lines += [f"{k},{u:.3f},{F:.4f}" for k, u, F in synthetic_rows()]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "examples" / "cycle_synthetic.csv")
    out = parser.parse_args().out
    out.write_text(synthetic_text(), encoding="utf-8")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
