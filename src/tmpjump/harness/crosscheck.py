"""The FMI cross-check kit: our native FMUs as test cases that other importers validate against.

The layout is the FMI Cross-Check's (modelica/fmi-cross-check, the rules that ``fmpy.cross_check``
validates): one folder per test case,
``fmus/<fmi version>/<me|cs>/<platform>/tmpjump/<version>/<Case>/`` holding ``<Case>.fmu``,
``<Case>_ref.csv`` (reference results from the reference solver, not from the FMU), ``<Case>_in.csv``
where the case has inputs, ``<Case>_ref.opt`` (start, stop, step, tolerance) and ``ReadMe.md``.
An importer's results go to ``results/<fmi>/<me|cs>/<platform>/<tool>/<tool version>/tmpjump/
<version>/<Case>/`` as ``<Case>_out.csv`` with a ``passed`` or ``failed`` file and a ``ReadMe.md``.

Within one export, each case's files exist once (under the first ME folder of the first platform);
every other folder of the layout links to them (relative symbolic links), so the tree stays small.

Physics: none here. The references come from :mod:`tmpjump.simulation.solver` and
:mod:`tmpjump.model`; this module only lays out, compares and runs.
"""

from __future__ import annotations

import os
import tempfile
import zipfile
from dataclasses import dataclass, field
from importlib.metadata import version as _distribution_version
from pathlib import Path
from typing import Any, Callable

import numpy as np

from tmpjump.errors import TMPJumpError
from tmpjump.fmi.archive_safety import check_fmu_archive
from tmpjump.fmi.fmu_archive import write_fmu_archive
from tmpjump.input_files import InputFileError, read_input_text
from tmpjump.model import kinematics
from tmpjump.model.bellow_force import force
from tmpjump.model.jumper import Jumper
from tmpjump.model.presets import preset_jumper
from tmpjump.simulation.history import ForceHistory, StepSequence
from tmpjump.simulation.solver import SolverOptions, simulate

EXPORTER = "tmpjump"
__version__ = _distribution_version("tmpjump")
"""The exporting tool's version in the layout (the installed distribution's)."""
JUMPER_OUTPUTS = ("y1", "v1", "y2", "v2", "u")
SPRING_OUTPUTS = ("F", "F_spring", "F_damper", "theta_M")
REFERENCE_OPTIONS = SolverOptions(rtol=1e-12, atol=1e-14)
"""The reference solver at a tolerance far below the band (its own error is about 1e-9 in time)."""

BAND_DX = 3
"""Width of the band in output samples (the band is built on the case's output grid): a sample's
neighbours on either side are inside, so events may shift by one output interval (1 ms). On a coarser
band grid the reference's linear interpolation alone leaves the band where the bellow yanks the lower
mass off the ground (v1 turns within 5 ms)."""
BAND_DY = 2e-3
"""Half-height of the band as a fraction of the signal's range (the cross-check itself uses 0.1)."""
CROSS_CHECK_DX, CROSS_CHECK_DY = 21, 0.1
"""The band of the FMI cross-check's own validation (fmpy.cross_check.validate_signal)."""


class CrossCheckError(TMPJumpError):
    """A cross-check tree, case or result that cannot be used (the message says which and why)."""


@dataclass(frozen=True)
class Case:
    """One test case: which FMU, with which start values, driven by which inputs, compared on what.

    Attributes
    ----------
    name : str
        The folder and file name (``<name>.fmu``).
    model : str
        ``TMPJumper`` or ``TMPSpringDamper``.
    preset : str
        The preset whose values are the FMU's start values (a variant FMU is built for another
        preset than the shipped FMUs' ``nonlinear``).
    stop, step : float
        Stop time and output interval, s (start is 0).
    tolerance : float
        Relative tolerance an ME importer's solver should use.
    outputs : tuple of str
        The compared outputs (the columns of the reference file).
    exercises : str
        What the case tests, for its ReadMe.
    """

    name: str
    model: str
    preset: str
    stop: float
    step: float
    tolerance: float
    outputs: tuple[str, ...]
    exercises: str
    F_ext: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    """For a TMPJumper case with an input: F_ext (N) holding values[i] from times[i] on."""
    u_corners: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    """For the TMPSpringDamper: the compression u(t), m, linear between (times, values)."""

    @property
    def has_inputs(self) -> bool:
        return self.F_ext is not None or self.u_corners is not None


def _spring_corners() -> tuple[tuple[float, ...], tuple[float, ...]]:
    """A compression history of the nonlinear design that crosses both crease-law kinks.

    theta_M = theta_1 = 38 deg lies at u = 68.5 mm (compression), theta_M = theta_2 = 70 deg at
    u = -20.2 mm (extension); the history goes past both, staying 10 % inside the fold limits.
    """
    design = preset_jumper("nonlinear").design
    past_theta_1 = float(kinematics.compression_at(design, design.theta_1)) + 0.02
    past_theta_2 = float(kinematics.compression_at(design, design.theta_2)) - 0.01
    assert design.full_stretch_compression < past_theta_2 and past_theta_1 < design.full_fold_compression
    return (0.0, 0.4, 1.2, 1.6), (0.0, past_theta_1, past_theta_2, 0.0)


CASES: dict[str, Case] = {c.name: c for c in (
    Case("TMPJumper", "TMPJumper", "nonlinear", 0.63, 1e-3, 1e-6, JUMPER_OUTPUTS,
         "the paper's release jump of the nonlinear prototype: release from rest at u = 110 mm, lift-off "
         "(a state event on the ground reaction) at 0.0317 s, flight, landing at 0.6085 s"),
    Case("TMPJumperLinear", "TMPJumper", "linear", 0.98, 1e-3, 1e-6, JUMPER_OUTPUTS,
         "the release jump of the paper's linear prototype (a variant FMU whose start values are the "
         "linear preset): lift-off at 0.0180 s, landing at 0.9594 s"),
    Case("TMPJumperRepeated", "TMPJumper", "nonlinear", 1.9, 1e-3, 1e-6, JUMPER_OUTPUTS,
         "repeated jumps with the input F_ext: the release jump and its rebound hops, then a 3 N push "
         "down on the upper mass from 0.8 s (the jumper hops under it) and its release at 1.3 s, which "
         "launches a second jump (landing at 1.8613 s); inelastic landings, immediate re-lift-offs",
         F_ext=((0.0, 0.8, 1.3), (0.0, 3.0, 0.0))),
    Case("TMPSpringDamper", "TMPSpringDamper", "nonlinear", 1.6, 1e-3, 1e-6, SPRING_OUTPUTS,
         "the force element alone, driven through its inputs u and u_dot: compression past the lower "
         "crease-law kink (theta_M < theta_1 = 38 deg) and extension past the upper one "
         "(theta_M > theta_2 = 70 deg), where the stiffness law switches branches",
         u_corners=_spring_corners()),
)}


# -- references ---------------------------------------------------------------------------------
def output_times(case: Case) -> np.ndarray:
    """The output grid 0, step, ..., stop (s)."""
    return np.linspace(0.0, case.stop, int(round(case.stop / case.step)) + 1)


def _history(case: Case) -> ForceHistory | None:
    return StepSequence(*case.F_ext) if case.F_ext is not None else None


def jumper_reference(case: Case) -> dict[str, np.ndarray]:
    """The case's TMPJumper outputs on the output grid, from the reference solver."""
    jumper = preset_jumper(case.preset)
    run = simulate(jumper, _history(case), t_end=case.stop, options=REFERENCE_OPTIONS)
    t = output_times(case)
    x, _ = run.sample(t)
    return {"time": t, "y1": x[0], "v1": x[1], "y2": x[2], "v2": x[3], "u": jumper.H0 - (x[2] - x[0])}


def spring_inputs(case: Case, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """u (m) and u_dot (m/s) of the TMPSpringDamper case at times ``t`` (right limits at corners)."""
    assert case.u_corners is not None
    times, values = (np.asarray(a, dtype=float) for a in case.u_corners)
    u = np.interp(t, times, values)
    slopes = np.diff(values) / np.diff(times)
    segment = np.clip(np.searchsorted(times, t, side="right") - 1, 0, slopes.size - 1)
    return u, slopes[segment]


def spring_reference(case: Case) -> dict[str, np.ndarray]:
    """The TMPSpringDamper outputs on the output grid, from the model's force law."""
    jumper = preset_jumper(case.preset)
    t = output_times(case)
    u, u_dot = spring_inputs(case, t)
    F_spring = np.asarray(force(jumper.design, u), dtype=float)
    F_damper = jumper.C * u_dot
    return {"time": t, "F": F_spring + F_damper, "F_spring": F_spring, "F_damper": F_damper,
            "theta_M": np.asarray(kinematics.theta_M(jumper.design, u), dtype=float)}


def reference(case: Case) -> dict[str, np.ndarray]:
    """The case's reference results: the time column first, then its outputs."""
    return jumper_reference(case) if case.model == "TMPJumper" else spring_reference(case)


def input_table(case: Case) -> tuple[list[str], np.ndarray] | None:
    """The case's ``_in.csv`` as (column names, rows): a step is a repeated time (the cross-check rule)."""
    if case.F_ext is not None:
        times, values = case.F_ext
        rows: list[tuple[float, ...]] = [(0.0, values[0])]
        for k in range(1, len(times)):
            rows += [(times[k], values[k - 1]), (times[k], values[k])]
        rows.append((case.stop, values[-1]))
        return ["time", "F_ext"], np.array(rows)
    if case.u_corners is not None:
        times, values = case.u_corners
        slopes = np.diff(values) / np.diff(times)
        rows = [(times[0], values[0], float(slopes[0]))]
        for k in range(1, len(times)):
            rows.append((times[k], values[k], slopes[k - 1]))
            if k < len(slopes):
                rows.append((times[k], values[k], slopes[k]))
        return ["time", "u", "u_dot"], np.array(rows)
    return None


# -- files --------------------------------------------------------------------------------------
def csv_text(columns: list[str], rows: np.ndarray) -> str:
    """A cross-check CSV: a header of quoted names, then rows of numbers that read back exactly."""
    lines = [",".join(f'"{c}"' for c in columns)]
    lines += [",".join(repr(float(x)) for x in row) for row in rows]
    return "\n".join(lines) + "\n"


def reference_csv(case: Case) -> str:
    ref = reference(case)
    columns = ["time", *case.outputs]
    return csv_text(columns, np.column_stack([ref[c] for c in columns]))


def opt_text(case: Case) -> str:
    """``<Case>_ref.opt``: the experiment (fmpy.util.read_ref_opt_file reads it)."""
    return (f"StartTime,    0.0\nStopTime,     {case.stop!r}\nStepSize,     {case.step!r}\n"
            f"RelTol,       {case.tolerance!r}\n")


MAX_RESULT_BYTES = 64 * 1024 ** 2
"""The largest result or reference CSV read, bytes (64 MiB: a 1.9 s case at 1 us is 23 MB)."""


def read_csv(path: Path) -> np.ndarray:
    """A cross-check CSV as a structured array (time first), from a regular file of at most
    :data:`MAX_RESULT_BYTES` (:mod:`tmpjump.input_files`: a FIFO or a device is refused unread).

    Raises
    ------
    CrossCheckError
        If the file cannot be read, or is not a CSV of a header and at least two rows of numbers.
    """
    try:
        text = read_input_text(path, "the CSV", MAX_RESULT_BYTES)
    except InputFileError as exc:
        raise CrossCheckError(str(exc)) from None
    return parse_csv(text, str(path))


def parse_csv(text: str, label: str) -> np.ndarray:
    """A cross-check CSV's text as a structured array: a header of (quoted) names, then rows of as
    many numbers (``nan`` and ``inf`` are numbers here: the verdict fails them, it does not skip them).

    Raises
    ------
    CrossCheckError
        Naming the first line that is not such a row, or a header without names or with a name twice.
    """
    lines = [line for line in text.splitlines() if line.strip()]
    if not lines:
        raise CrossCheckError(f"{label} is empty: a cross-check CSV has a header and at least two rows")
    names = [n.strip().strip('"').strip() for n in lines[0].split(",")]
    if any(not n for n in names) or len(set(names)) != len(names):
        raise CrossCheckError(f"{label}: the header {lines[0][:80]!r} needs distinct, non-empty column names")
    if len(lines) < 3:
        raise CrossCheckError(f"{label} has {len(lines) - 1} data rows: a cross-check CSV has at least two")
    rows = np.empty((len(lines) - 1, len(names)))
    for k, line in enumerate(lines[1:]):
        cells = line.split(",")
        if len(cells) != len(names):
            raise CrossCheckError(f"{label}, line {k + 2}: {len(cells)} values, the header has {len(names)} columns")
        try:
            rows[k] = [float(c) for c in cells]
        except ValueError:
            raise CrossCheckError(f"{label}, line {k + 2}: {line[:80]!r} is not a row of numbers") from None
    out = np.zeros(rows.shape[0], dtype=[(n, float) for n in names])
    for j, n in enumerate(names):
        out[n] = rows[:, j]
    return out


# -- comparison ---------------------------------------------------------------------------------
@dataclass
class SignalCheck:
    """One output against the reference band."""

    name: str
    passed: bool
    outside: int
    detail: str
    band: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None


@dataclass
class Verdict:
    """A result against its case's reference: every compared output, and why a file did not fit."""

    case: str
    signals: list[SignalCheck] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.problems and bool(self.signals) and all(s.passed for s in self.signals)


def reference_band(t_ref: np.ndarray, y_ref: np.ndarray, *, num: int, dx: int, dy: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The band around a reference signal, as the FMI cross-check defines it (fmpy.util.validate_signal).

    The reference is resampled linearly on ``num`` uniform times from its first to its last time;
    each band sample spans the reference's minimum and maximum over ``dx`` band samples around it
    (``dx = 3``: itself and one neighbour each side), widened by ``dy`` times the reference's range
    (by ``dy`` times its value, or 0.5, if it is constant). Between band samples the limits are
    linear. Past its ends the reference is continued along its first and last interval for the
    ``dx // 2`` samples a window reaches there, so the first and last samples have the same
    tolerance in time as every other. fmpy holds the end values instead (a result a fraction of an
    interval early at the stop would leave its band there) and does not judge the first and last
    samples at all.

    Parameters
    ----------
    t_ref, y_ref : numpy.ndarray
        The reference's times (s, strictly increasing) and values.
    num, dx : int
        Samples of the band; its width in band samples.
    dy : float
        Its half-height as a fraction of the reference's range.

    Returns
    -------
    t_band, y_min, y_max : numpy.ndarray
        The band's times (s) and limits.
    """
    from scipy.ndimage import maximum_filter1d, minimum_filter1d

    t_band = np.linspace(t_ref[0], t_ref[-1], num)
    y_band = np.interp(t_band, t_ref, y_ref)
    low, high = float(np.min(y_band)), float(np.max(y_band))
    w = (high - low) * dy if high > low else (0.5 if low == 0 else abs(low) * dy)
    reach = np.arange(dx // 2, 0, -1)
    continued = np.concatenate([y_band[0] + (y_band[0] - y_band[1]) * reach, y_band,
                                y_band[-1] + (y_band[-1] - y_band[-2]) * reach[::-1]])
    inner = slice(dx // 2, dx // 2 + num)
    return (t_band, minimum_filter1d(continued, size=dx)[inner] - w,
            maximum_filter1d(continued, size=dx)[inner] + w)


def time_axis_problems(t: np.ndarray, t_ref: np.ndarray, step: float) -> list[str]:
    """Why a result's time axis cannot be judged against a reference on ``t_ref`` (empty: it can).

    The result must start at the reference's start and stop at its stop (within 1e-9 of the
    range), be finite and non-decreasing (a repeated time is an event's two sides), and sample at
    least every output interval ``step`` (s): then every result sample lies in the reference's
    range and the band judges all of them.
    """
    span = float(t_ref[-1] - t_ref[0])
    slack = 1e-9 * span
    bad = int(np.count_nonzero(~np.isfinite(t)))
    if bad:
        return [f"{bad} time values are not finite (first at row {int(np.flatnonzero(~np.isfinite(t))[0]) + 1})"]
    problems = []
    if abs(t[0] - t_ref[0]) > slack or abs(t[-1] - t_ref[-1]) > slack:
        problems.append(f"the result covers {t[0]:.9g} .. {t[-1]:.9g} s, the case {t_ref[0]:g} .. {t_ref[-1]:g} s")
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        problems.append(f"the time column decreases {back.size} times (first after t = {t[back[0]]:.9g} s)")
    elif t.size > 1 and float(np.max(np.diff(t))) > step * (1 + 1e-6):
        gap = int(np.argmax(np.diff(t)))
        problems.append(f"the result skips {t[gap]:.9g} .. {t[gap + 1]:.9g} s: it must sample at least every "
                        f"{step:g} s (the output interval)")
    return problems


def verify_result(result: np.ndarray, ref: np.ndarray, case: Case, *, dx: int = BAND_DX,
                  dy: float = BAND_DY, num: int | None = None) -> Verdict:
    """Compare a result with the reference the way the cross-check does, judging every sample.

    The band (:func:`reference_band`) is ``dx`` samples wide and ``dy`` of the signal's range high,
    on ``num`` samples (default: the reference's, i.e. the output grid; the cross-check itself uses
    1000). Unlike fmpy's validate_signal, the first and last samples are judged too, and a result
    whose time axis leaves the reference's range (:func:`time_axis_problems`) fails unjudged.
    """
    verdict = Verdict(case.name)
    names = result.dtype.names or ()
    t_ref = ref[(ref.dtype.names or ("time",))[0]]
    if not names or names[0].lower() != "time":
        verdict.problems.append(f"the first column is {names[0] if names else None!r}, not time")
        return verdict
    t = result[names[0]]
    verdict.problems += time_axis_problems(t, t_ref, case.step)
    if verdict.problems:
        return verdict
    for name in case.outputs:
        if name not in names:
            verdict.signals.append(SignalCheck(name, False, -1, "missing from the result"))
            continue
        y = result[name]
        if not np.all(np.isfinite(y)):
            verdict.signals.append(SignalCheck(name, False, int(np.sum(~np.isfinite(y))), "non-finite values"))
            continue
        t_band, y_min, y_max = reference_band(t_ref, ref[name], num=num or t_ref.size, dx=int(dx), dy=dy)
        i_out = (y < np.interp(t, t_band, y_min)) | (y > np.interp(t, t_band, y_max))
        outside = int(np.count_nonzero(i_out))
        detail = f"all {t.size} samples inside the band" if not outside else \
            f"{outside} of {t.size} samples outside, first at t = {float(t[np.flatnonzero(i_out)[0]]):.6g} s"
        verdict.signals.append(SignalCheck(name, outside == 0, outside, detail, (t_band, y_min, y_max)))
    return verdict


def _axis_label(name: str) -> str:
    """``"y1 [m]"``: an output's name with its SI unit from the interface table."""
    from tmpjump.fmi.interface import VARIABLES

    unit = next((v.unit for v in VARIABLES if v.name == name and v.unit), None)
    return f"{name} [{unit}]" if unit else name


def band_figure(result: np.ndarray, ref: np.ndarray, verdict: Verdict, path: Path) -> Path:
    """Reference, band and result of every compared output (one panel each)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    signals = [s for s in verdict.signals if s.band is not None]
    fig, axes = plt.subplots(max(1, len(signals)), 1, figsize=(8, 1.9 * max(1, len(signals))), sharex=True,
                             squeeze=False)
    t, t_ref = result[(result.dtype.names or ("time",))[0]], ref[(ref.dtype.names or ("time",))[0]]
    for ax, s in zip(axes[:, 0], signals):
        assert s.band is not None
        t_band, y_min, y_max = s.band
        ax.fill_between(t_band, y_min, y_max, color="0.85", label="band")
        ax.plot(t_ref, ref[s.name], "k-", lw=0.8, label="reference")
        ax.plot(t, result[s.name], "C1--", lw=0.8, label="result")
        ax.set_ylabel(_axis_label(s.name))
        ax.set_title(f"{s.name}: {'passed' if s.passed else 'FAILED'} ({s.detail})", fontsize=8, loc="left")
    axes[0, 0].legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"{verdict.case}: {'passed' if verdict.passed else 'FAILED'}", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# -- the FMUs of an export ----------------------------------------------------------------------
def fmu_platforms(fmu: Path) -> list[str]:
    """The platform folders under ``binaries/`` of an FMU, sorted."""
    check_fmu_archive(fmu)
    with zipfile.ZipFile(fmu) as archive:
        return sorted({n.split("/")[1] for n in archive.namelist()
                       if n.startswith("binaries/") and n.count("/") >= 2 and n.split("/")[2]})


def _fmi_folder(fmi: int) -> str:
    return f"{fmi}.0"


def case_fmus(fmu_dir: Path, work: Path, platforms: str | None) -> dict[tuple[int, str], Path]:
    """``(fmi, case) -> FMU``: the shipped FMUs of ``fmu_dir`` and, for a case of another preset,
    a variant built into ``work`` for the platforms the shipped FMU carries (or ``platforms``)."""
    from tmpjump.fmi import native_fmus
    from tmpjump.native import platforms as native_platforms

    out: dict[tuple[int, str], Path] = {}
    for fmi in (2, 3):
        for case in CASES.values():
            shipped = fmu_dir / f"fmi{fmi}" / f"{case.model}.fmu"
            if not shipped.is_file():
                raise CrossCheckError(f"{shipped} is missing: run 'tmpjump build' first (or give --fmu-dir)")
            check_fmu_archive(shipped)  # before fmpy runs it or its entries are copied into the kit
            if case.preset == "nonlinear":
                out[(fmi, case.name)] = shipped
                continue
            names = platforms or ",".join(_fmi3_platform_names(fmu_dir))
            targets = native_platforms.select(names)
            variant_dir = work / case.name
            out[(fmi, case.name)] = native_fmus.build_fmu(case.model, fmi, variant_dir, work / "build",
                                                          targets, preset=case.preset)
    return out


def _fmi3_platform_names(fmu_dir: Path) -> list[str]:
    return fmu_platforms(fmu_dir / "fmi3" / "TMPJumper.fmu")


def readme(case: Case, fmi: int, hard: dict[str, str]) -> str:
    """The ReadMe of a case folder: what it exercises, the tolerances, the hard spots."""
    inputs = ""
    if case.F_ext is not None:
        inputs = ("\nInput `F_ext` (N, downward on the upper mass) from `" + case.name + "_in.csv`: piecewise "
                  "constant, a step written as two rows at the same time; hold it (do not ramp it) between rows.\n")
    if case.u_corners is not None:
        inputs = ("\nInputs `u` (m) and `u_dot` (m/s) from `" + case.name + "_in.csv`: u piecewise linear, u_dot "
                  "its slope (piecewise constant, a corner written as two rows at the same time).\n")
    jumper_spots = "" if case.model != "TMPJumper" else f"""
- **Lift-off is a state event on the ground reaction** R = m1 g + F_damper - F_spring (not on a state):
  an importer that only checks events at communication points sees it up to a step late. Landing is
  an event on y1 (inelastic: v1 := 0, and the jumper may lift off again at once).
- **The bellow stiffens sharply near full stretch** (theta_M -> 90 deg, in flight). A fixed-step ME
  importer needs small steps. Explicit Euler in fmpy's Model Exchange loop with the output interval
  equal to the step (that loop takes one Euler step per output interval), measured at export:
  {hard.get('euler', 'not measured for this export')}. A variable-step solver (CVode) at the tolerance
  of the `_ref.opt` file passes. Co-Simulation integrates adaptively inside doStep, so any
  communication step passes.
"""
    return f"""# {case.name} (FMI {fmi}.0, tmpjump {__version__})

{case.exercises[0].upper() + case.exercises[1:]}.
{inputs}
- Model: `{case.model}`; start values: the `{case.preset}` preset of tmpjump's MODEL.md (the FMU's own
  start values: set no parameter).
- Reference: `{case.name}_ref.csv`, from tmpjump's reference solver (scipy solve_ivp with events at
  rtol 1e-12), not from the FMU; outputs {", ".join(f"`{o}`" for o in case.outputs)} every {case.step:g} s.
- Experiment: `{case.name}_ref.opt` (start 0, stop {case.stop:g} s, output interval {case.step:g} s,
  relative tolerance {case.tolerance:g} for an ME solver).
- Passing: every output inside a band around the reference {BAND_DX} output samples wide in time
  (events may shift by one output interval, {case.step * 1e3:g} ms) and {BAND_DY:g} of the output's range
  high (`tmpjump crosscheck verify`); the FMI cross-check's own band ({CROSS_CHECK_DX} samples of 1000,
  {CROSS_CHECK_DY:g} of the range) is much wider. fmpy (CVode at the tolerance above, and
  Co-Simulation) passes this band.

## Known hard spots
{jumper_spots}- **Enumerations**: `crease_law` (secant = 0, tangent = 1) and `liftoff` (contact-force = 0, spring-only = 1)
  keep their start values when a tool does not set enumerations; this case needs no change to them.
- Results: `{case.name}_out.csv` with the columns of the reference, time first.
"""


EULER_STEPS = (1e-3, 5e-4, 2e-4, 1e-4, 5e-5)
"""The explicit-Euler steps tried for the ReadMe's advice to fixed-step ME importers, s."""


@dataclass(frozen=True)
class EulerTrial:
    """One explicit-Euler run of a case at one step.

    Attributes
    ----------
    step : float
        The Euler step = fmpy's output interval, s.
    outcome : str
        "passes" (our band), else why not: the bands' failing signals, or the FMU's error message.
    cross_check_passed : bool
        Whether the run is inside the FMI cross-check's own, wider band.
    result : numpy.ndarray or None
        The run on the case's output grid (None if the FMU stopped with an error).
    """

    step: float
    outcome: str
    cross_check_passed: bool = False
    result: np.ndarray | None = field(default=None, compare=False, repr=False)

    @property
    def passed(self) -> bool:
        return self.outcome == "passes"


def euler_trial(fmu: Path, case: Case, ref: np.ndarray, h: float) -> EulerTrial:
    """Run ``case`` in fmpy's Model Exchange loop with explicit Euler at step ``h`` and verify it.

    fmpy's ME loop takes one Euler step per output interval (its ``step_size`` only checks that
    the interval is a multiple of it), so a vendor's Euler at ``h`` is ``output_interval = h``;
    the result is then sampled on the case's output grid for the band.
    """
    messages: list[str] = []
    try:
        res = _fmpy_run(fmu, case, "ModelExchange", solver="Euler", step_size=h, output_interval=h,
                        logger=lambda *a: messages.append(a[-1].decode(errors="replace")))
    except Exception as exc:  # noqa: BLE001 - an Error status of the FMU at this step: too large
        why = messages[-1] if messages else str(exc)
        return EulerTrial(h, f"stops with the FMU's error ({why.split(':')[0]})")
    verdict = verify_result(res, ref, case)
    wide = verify_result(res, ref, case, dx=CROSS_CHECK_DX, dy=CROSS_CHECK_DY, num=1000).passed
    if verdict.passed:
        return EulerTrial(h, "passes", wide, res)
    failed = [s.name for s in verdict.signals if not s.passed] + verdict.problems
    return EulerTrial(h, f"leaves the band ({', '.join(failed)})", wide, res)


def euler_trials(fmu: Path, case: Case, ref: np.ndarray) -> list[EulerTrial]:
    """:func:`euler_trial` at every step of :data:`EULER_STEPS`."""
    return [euler_trial(fmu, case, ref, h) for h in EULER_STEPS]


def _largest_passing(steps: list[float]) -> str:
    return f"{max(steps) * 1e3:g} ms" if steps else "none"


def euler_advice(trials: list[EulerTrial]) -> str:
    """The ReadMe's sentence on explicit Euler from measured trials: the largest step inside our band
    and inside the FMI cross-check's band, and what every step did."""
    each = "; ".join(f"{t.step * 1e3:g} ms {t.outcome}" for t in trials)
    ours = _largest_passing([t.step for t in trials if t.passed])
    wide = _largest_passing([t.step for t in trials if t.cross_check_passed])
    tried = ", ".join(f"{t.step * 1e3:g}" for t in trials)
    return (f"of {tried} ms, the largest step inside this kit's band is {ours}, inside the FMI "
            f"cross-check's band {wide} ({each})")


def export(out: Path, fmu_dir: Path, platforms: str | None = None,
           progress: Callable[[str], None] = lambda _m: None, measure_euler: bool = True) -> list[Path]:
    """Write the cross-check tree of every case, FMI version, interface and platform under ``out``.

    Returns the case folders written. Byte-reproducible: the same FMUs give the same tree.
    ``measure_euler``: find the largest explicit-Euler step that passes each jumper case (fmpy, FMI 2
    ME; about a minute) for the ReadMe, else the ReadMe says it was not measured.
    """
    out = Path(out)
    written: list[Path] = []
    with tempfile.TemporaryDirectory(prefix="tmpjump-crosscheck-") as tmp:
        fmus = case_fmus(Path(fmu_dir), Path(tmp), platforms)
        refs = {name: reference_csv(case) for name, case in CASES.items()}
        euler: dict[str, str] = {}  # measured on the FMI 2 FMU, stated for both (the C is the same)
        for (fmi, name), fmu in sorted(fmus.items()):
            case = CASES[name]
            progress(f"{name} (FMI {fmi}.0)")
            if measure_euler and case.model == "TMPJumper" and name not in euler:
                euler[name] = euler_advice(euler_trials(fmu, case, parse_csv(refs[name], f"the reference of {name}")))
            hard = {"euler": euler[name]} if name in euler else {}
            folders = [out / "fmus" / _fmi_folder(fmi) / kind / platform / EXPORTER / __version__ / name
                       for kind in ("me", "cs") for platform in fmu_platforms(fmu)]
            first = folders[0]
            first.mkdir(parents=True, exist_ok=True)
            write_fmu_archive(first / f"{name}.fmu", _entries(fmu))
            (first / f"{name}_ref.csv").write_text(refs[name])
            (first / f"{name}_ref.opt").write_text(opt_text(case))
            (first / "ReadMe.md").write_text(readme(case, fmi, hard))
            table = input_table(case)
            if table is not None:
                (first / f"{name}_in.csv").write_text(csv_text(*table))
            for folder in folders[1:]:
                folder.mkdir(parents=True, exist_ok=True)
                for f in sorted(first.iterdir()):
                    link = folder / f.name
                    if link.is_symlink() or link.exists():
                        link.unlink()
                    link.symlink_to(os.path.relpath(f, folder))
            written += folders
    return written


def _entries(fmu: Path) -> dict[str, bytes]:
    check_fmu_archive(fmu)
    with zipfile.ZipFile(fmu) as archive:
        return {i.filename: archive.read(i) for i in archive.infolist() if not i.is_dir()}


def validate_tree(root: Path) -> list[str]:
    """fmpy's cross-check validation of every case folder under ``root/fmus`` (problems, empty if none)."""
    from fmpy.cross_check.validate_vendor_repo import validate_test_fmu

    problems = []
    cases = sorted(p.parent for p in (Path(root) / "fmus").rglob("*_ref.opt"))
    if not cases:
        return [f"no test case under {root}/fmus"]
    for folder in cases:
        problems += [f"{folder}: {p}" for p in validate_test_fmu(str(folder))]
    return problems


# -- running importers ------------------------------------------------------------------------
def _fmpy_input(case: Case) -> np.ndarray | None:
    table = input_table(case)
    if table is None:
        return None
    names, rows = table
    return np.array([tuple(r) for r in rows], dtype=[(n, float) for n in names])


def _fmpy_run(fmu: Path, case: Case, fmi_type: str, solver: str = "CVode", step_size: float | None = None,
              output_interval: float | None = None, logger: Callable[..., None] | None = None) -> np.ndarray:
    """fmpy's run of ``case``, sampled on the case's output grid (``output_interval``: fmpy's, s;
    default the case's step; ``logger``: fmpy's FMU logger, default silent)."""
    import fmpy

    kwargs: dict[str, Any] = {} if step_size is None else {"step_size": step_size}
    res = fmpy.simulate_fmu(str(fmu), fmi_type=fmi_type, logger=logger or _quiet, start_time=0.0, stop_time=case.stop,
                            output_interval=case.step if output_interval is None else output_interval, relative_tolerance=case.tolerance, solver=solver,
                            input=_fmpy_input(case), output=list(case.outputs), **kwargs)
    return _on_grid(res, case)


def _quiet(*_args: Any) -> None:
    """fmpy's FMU logger: the FMUs' messages are not printed (a failed run raises with its status)."""


def _on_grid(res: np.ndarray, case: Case) -> np.ndarray:
    """A result on the case's output grid (ME runs add rows at events; the band needs none)."""
    t = output_times(case)
    names = res.dtype.names or ()
    time = res[names[0]]
    keep = np.concatenate([[True], np.diff(time) > 0])
    out = np.zeros(t.size, dtype=[("time", float)] + [(n, float) for n in case.outputs])
    out["time"] = t
    for n in case.outputs:
        out[n] = np.interp(t, time[keep], res[n][keep])
    return out


def _libcosim_run(fmu: Path, case: Case) -> np.ndarray:
    from tmpjump.harness.cosim import LibcosimSpec, run_libcosim

    n = int(round(case.stop / case.step))
    actuator = None
    if case.F_ext is not None:
        history = StepSequence(*case.F_ext)
        actuator = ("jumper", "F_ext", tuple(history(k * case.step) for k in range(n)))
    spec = LibcosimSpec(slaves=(("jumper", str(fmu), ()),), connections=(),
                        polled=tuple(("jumper", o) for o in case.outputs), step=case.step, t_end=case.stop,
                        poll_every=1, actuator=actuator)
    rows = run_libcosim(spec)
    t = np.concatenate([[0.0], rows[0]])
    out = np.zeros(t.size, dtype=[("time", float)] + [(o, float) for o in case.outputs])
    out["time"] = t
    start = _initial_outputs(case)
    for k, o in enumerate(case.outputs, start=1):
        out[o] = np.concatenate([[start[o]], rows[k]])
    return out


def _initial_outputs(case: Case) -> dict[str, float]:
    ref = reference(case)
    return {o: float(ref[o][0]) for o in case.outputs}


@dataclass(frozen=True)
class Tool:
    """An importer we run ourselves: its name and version in the results layout, and how it runs."""

    name: str
    version: str
    kind: str  # "me" or "cs"
    how: str
    fmi_versions: tuple[int, ...]
    run: Callable[[Path, Case], np.ndarray]
    needs_no_inputs: bool = False


def tools() -> list[Tool]:
    """fmpy (ME with CVode, CS) and libcosim (CS; FMI 2 and cases without inputs or with one)."""
    import fmpy

    try:
        from importlib.metadata import version
        cosim_version = version("libcosimpy")
    except Exception:  # noqa: BLE001 - libcosimpy missing: no libcosim rows
        cosim_version = ""
    out = [Tool("fmpy", fmpy.__version__, "me", "fmpy.simulate_fmu, Model Exchange, CVode at the case's "
                "relative tolerance, output interval as the case, inputs from <Case>_in.csv", (2, 3),
                lambda f, c: _fmpy_run(f, c, "ModelExchange")),
           Tool("fmpy", fmpy.__version__, "cs", "fmpy.simulate_fmu, Co-Simulation, communication step = output "
                "interval, inputs from <Case>_in.csv", (2, 3), lambda f, c: _fmpy_run(f, c, "CoSimulation"))]
    if cosim_version:
        out.append(Tool("libcosim", cosim_version, "cs", "libcosimpy (libcosim's fixed-step master), communication "
                        "step = output interval, F_ext overridden per step from <Case>_in.csv; FMI 2 only "
                        "(libcosim loads no FMI 3), not the two-input force element", (2,), _libcosim_run,
                        needs_no_inputs=True))
    return out


HOST_PLATFORMS = {2: "linux64", 3: "x86_64-linux"}


def run_importers(tree: Path, results: Path, progress: Callable[[str], None] = lambda _m: None,
                  cases: tuple[str, ...] | None = None) -> list[Path]:
    """Run every case (or ``cases``) of the exported ``tree`` (host platform) in every tool we run
    ourselves and write the results layout under ``results``; returns the result folders.

    Every FMU of the tree passes the archive gate before any tool sees one (fmpy and libcosim
    extract them; libcosim's unpacker follows ``../`` entries).

    Raises
    ------
    UnsafeArchiveError
        If an FMU of the tree is unsafe to extract (nothing has been run or written then).
    """
    for fmu in sorted((Path(tree) / "fmus").rglob("*.fmu")):
        check_fmu_archive(fmu)
    written = []
    for tool in tools():
        for fmi in tool.fmi_versions:
            for name, case in CASES.items():
                if cases is not None and name not in cases:
                    continue
                if tool.needs_no_inputs and case.u_corners is not None:
                    continue
                src = Path(tree) / "fmus" / _fmi_folder(fmi) / tool.kind / HOST_PLATFORMS[fmi] / EXPORTER / __version__ / name
                fmu = src / f"{name}.fmu"
                if not fmu.exists():
                    continue
                progress(f"{tool.name} {tool.kind} FMI {fmi}.0 {name}")
                folder = (Path(results) / "results" / _fmi_folder(fmi) / tool.kind / HOST_PLATFORMS[fmi] / tool.name
                          / tool.version / EXPORTER / __version__ / name)
                folder.mkdir(parents=True, exist_ok=True)
                for stale in ("passed", "failed"):
                    (folder / stale).unlink(missing_ok=True)
                try:
                    result = tool.run(fmu, case)
                    verdict = verify_result(result, read_csv(src / f"{name}_ref.csv"), case)
                    names = list(result.dtype.names or ())
                    (folder / f"{name}_out.csv").write_text(
                        csv_text(names, np.column_stack([result[n] for n in names])))
                    status = "passed" if verdict.passed else "failed"
                    summary = "; ".join(f"{s.name}: {s.detail}" for s in verdict.signals) + \
                        "".join(f"; {p}" for p in verdict.problems)
                except Exception as exc:  # noqa: BLE001 - the tool failed: a 'failed' row with the reason
                    status, summary = "failed", f"the run failed: {exc}"
                (folder / status).write_text("")
                (folder / "ReadMe.md").write_text(
                    f"# {name} in {tool.name} {tool.version} ({tool.kind.upper()}, FMI {fmi}.0)\n\n"
                    f"How it was run: {tool.how}. Produced by `tmpjump crosscheck run`.\n\n"
                    f"Verdict: **{status}** — {summary}\n")
                written.append(folder)
    return written


def result_folders(root: Path) -> list[Path]:
    """Every result folder (one holding ``<Case>_out.csv``) under ``root``.

    Raises
    ------
    CrossCheckError
        If a result file is a symbolic link to a file outside ``root`` (what would be judged is
        not the tree's).
    """
    top = Path(root).resolve()
    files = sorted(Path(root).rglob("*_out.csv"))
    for f in files:
        if not f.resolve().is_relative_to(top):
            raise CrossCheckError(f"{f} links to {f.resolve()}, outside {root}: a result tree's files must be "
                                  "inside it")
    return [f.parent for f in files]


def case_of_folder(folder: Path) -> Case:
    name = folder.name
    if name not in CASES:
        raise CrossCheckError(f"{folder}: {name!r} is not a case of ours (one of {', '.join(CASES)})")
    return CASES[name]


def reference_table(case: Case) -> np.ndarray:
    """The case's reference as a structured array, computed afresh from the reference solver."""
    ref = reference(case)
    columns = ["time", *case.outputs]
    out = np.zeros(ref["time"].size, dtype=[(c, float) for c in columns])
    for c in columns:
        out[c] = ref[c]
    return out


def check_case_name(name: str) -> Case:
    if name not in CASES:
        raise CrossCheckError(f"unknown case {name!r}: one of {', '.join(CASES)}")
    return CASES[name]


__all__ = ["CASES", "Case", "CrossCheckError", "Verdict", "band_figure", "export", "read_csv", "reference_table",
           "run_importers", "validate_tree", "verify_result"]
