"""Write the SYNTHETIC lab-format example files examples/lab_files/ (not measurements).

Every file holds the same closed-form load-unload test, written the way a testing machine's
export writes it (a sign convention, a turn with a dwell or a damper step, a decimal comma, a
two-row header, a metadata preamble, non-English headers, Latin-1 text). The test:

* ``CYCLES`` cycles of the ``nonlinear`` preset's model force ``F(u)`` to ``u_max = 110 mm``
  in steps of ``STEP_MM``;
* hysteresis: loading ``(1 + b) F(u)``, release ``(1 - b) F(u)``, ``b = (1 - eta)/(1 + eta)``.

So the truth is known without the reader: ``E_compress = (1 + b) E``, ``E_release = (1 - b) E``
with ``E = U(u_max)`` the model's closed-form energy, ``eta = (1 - b)/(1 + b)``; the force on
arrival at the turn is ``F_max = (1 + b) F(u_max)``, so ``R_n`` on compression is the model's
``R_n = 2 E / (F(u_max) u_max)`` and on release (the paper's) ``eta R_n``. A dwell at ``u_max``
relaxes the force at constant displacement (no work); a damper step puts the first release
sample at ``u_max`` itself. The mean of loading and release is the model force, so a
calibration of kM_hat, kS_hat gives the preset's values back.

Run ``python tools/make_lab_files.py [--out DIR]``; tests/test_cycle.py checks that the committed
files are this script's output and that ``cycle`` and ``jump --eta-from`` read the truth back,
tests/test_calibrate.py that ``calibrate --csv`` does.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tmpjump.model.bellow_force import force, stored_energy
from tmpjump.model.presets import preset_jumper

ETA = 0.85
U_MAX_MM = 110.0
STEP_MM = 0.5
CYCLES = 4
SPEED_MM_S = 2.0
DWELL_SAMPLES = 12
DWELL_RELAXATION = 0.06
"""Fraction of F_max the force relaxes during the dwell."""


@dataclass(frozen=True)
class Test:
    """One synthetic test: what is put into the rows."""

    eta: float = ETA
    cycles: int = CYCLES
    dwell: int = 0                 # samples held at u_max (after the arrival sample)
    damper_step: bool = False      # the first release sample sits at u_max
    noise_F: float = 0.0           # N, Gaussian force noise
    noise_u: float = 0.0           # mm, Gaussian displacement noise
    preload: float = 0.0           # N, load-cell offset on every force
    seed: int = 23


def _b(eta: float) -> float:
    return (1.0 - eta) / (1.0 + eta)


def truth(eta: float = ETA) -> dict[str, float]:
    """The exact metrics of every cycle (closed form, independent of any reader)."""
    design = preset_jumper("nonlinear").design
    b, u_m = _b(eta), U_MAX_MM * 1e-3
    E = float(stored_energy(design, u_m))
    F_m = float(force(design, u_m))
    R_n = 2.0 * E / (F_m * u_m)
    return {"eta": (1 - b) / (1 + b), "R_n_release": eta * R_n, "R_n_compress": R_n,
            "E_compress_J": (1 + b) * E, "E_release_J": (1 - b) * E, "F_max_N": (1 + b) * F_m, "u_max_m": u_m,
            "kM_hat": float(design.kM_hat), "kS_hat": float(design.kS_hat)}


def rows(test: Test = Test()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t s, u mm, F N) of the test in time order, compression positive."""
    design = preset_jumper("nonlinear").design
    b = _b(test.eta)
    up = np.arange(0.0, U_MAX_MM + STEP_MM / 2, STEP_MM)
    down = up[::-1] if test.damper_step else up[::-1][1:]
    F_top = (1 + b) * float(force(design, U_MAX_MM * 1e-3))
    # the dwell relaxes the force exponentially towards (1 - DWELL_RELAXATION) F_top
    k = np.arange(1, test.dwell + 1)
    dwell_F = F_top * (1 - DWELL_RELAXATION * (1 - np.exp(-k / 4.0)))
    u_parts, F_parts = [], []
    for _ in range(test.cycles):
        u_parts += [up, np.full(test.dwell, U_MAX_MM), down]
        F_parts += [(1 + b) * force(design, up * 1e-3), dwell_F, (1 - b) * force(design, down * 1e-3)]
    u, F = np.concatenate(u_parts), np.concatenate(F_parts)
    rng = np.random.default_rng(test.seed)
    if test.noise_u:
        u = u + rng.normal(0.0, test.noise_u, u.size)
    if test.noise_F:
        F = F + rng.normal(0.0, test.noise_F, F.size)
    t = np.arange(u.size) * STEP_MM / SPEED_MM_S
    return t, u, F + test.preload


def _table(t: np.ndarray, u: np.ndarray, F: np.ndarray, sep: str, decimal: str = ".",
           u_digits: int = 4) -> list[str]:
    def cell(x: float, digits: int) -> str:
        return f"{x:.{digits}f}".replace(".", decimal)
    return [sep.join((cell(a, 2), cell(b, u_digits), cell(c, 6))) for a, b, c in zip(t, u, F)]


def files() -> dict[str, tuple[bytes, list[str]]]:
    """File name -> (bytes, the flags a reader needs beyond the defaults)."""
    t, u, F = rows()
    out: dict[str, tuple[bytes, list[str]]] = {}

    def text(lines: list[str]) -> bytes:
        return ("\n".join(lines) + "\n").encode("utf-8")

    out["negative_sign.csv"] = (text(["Time (s),Position (mm),Load (N)"] + _table(t, -u, -F, ",")), [])
    out["dwell_at_turn.csv"] = (text(["time_s,u_mm,F_N"] + _table(*rows(Test(dwell=DWELL_SAMPLES)), ",")), [])
    out["damper_step.csv"] = (text(["time_s,u_mm,F_N"] + _table(*rows(Test(damper_step=True)), ",")), [])
    out["decimal_comma.csv"] = (text(["t [s];u [mm];F [N]"] + _table(t, u, F, ";", ",")), [])
    out["two_row_header.csv"] = (text(['"Time","Extension","Load"', '"(s)","(mm)","(N)"']
                                      + _table(t, u, F, ",")), [])
    out["preamble.csv"] = (text(["Test name,bellow_03", "Date,2026-12-24", "Specimen,TMP nonlinear no. 3",
                                 "Operator,A. Lab", "Rate,2 mm/s", "", "Time (s),Compression (mm),Force (N)"]
                                + _table(t, u, F, ",")), [])
    out["german.csv"] = (text(["Prüfzeit [s];Standardweg [mm];Standardkraft [N]"] + _table(t, u, F, ";", ",")),
                         ["--u-column", "Standardweg", "--F-column", "3"])
    out["latin1_um.csv"] = (("\n".join(["Zeit [s];u [µm];F [N]"] + _table(t, 1e3 * u, F, ";", ",", 1)) + "\n")
                            .encode("latin-1"), [])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).resolve().parents[1] / "examples" / "lab_files")
    out = parser.parse_args().out
    out.mkdir(parents=True, exist_ok=True)
    flags = {}
    for name, (data, needs) in files().items():
        (out / name).write_bytes(data)
        flags[name] = needs
    manifest = {"note": "SYNTHETIC files (not measurements) made by tools/make_lab_files.py",
                "truth_every_cycle": truth(), "flags": flags}
    (out / "truth.json").write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {len(flags)} files and truth.json to {out}")


if __name__ == "__main__":
    main()
