"""The FMUs against the reference solver (:mod:`tmpjump.simulation.solver`).

TMPJumper: the release jump of both presets in every interface the FMU has (ME with fmpy's
CVode; CS at communication steps of 1, 10 and 50 ms): the errors of airtime, clearance and
lift-off time, and the trajectories y1, y2 against the reference's dense output (the maximum
absolute error and fmpy's band check, :func:`fmpy.util.validate_signal`).

TMPSpringDamper: a grid over (u, u_dot) inside the reachable range: F, F_spring, F_damper,
theta_M, folding_ratio and energy against :mod:`tmpjump.model.bellow_force` / :mod:`tmpjump.model.kinematics`.

The ``nonlinear`` preset runs with the start values of the FMU's modelDescription.xml (as an
importer uses the FMU out of the box); the ``linear`` preset sets every parameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
from fmpy import simulate_fmu
from fmpy.util import validate_signal

from tmpjump.model import bellow_force as tmp_force
from tmpjump.model import kinematics
from tmpjump.model.jumper import Jumper
from tmpjump.model.presets import preset_jumper
from tmpjump.simulation.solver import JumpResult, Simulation, release_jump, simulate

from tmpjump.harness.checks import Check, at_most, not_measured
from tmpjump.harness.fmus import PRESETS, FMUInfo, parameter_values, xml_start_values
from tmpjump.harness.instance import open_instance

GROUP = "reference"

CS_STEPS: tuple[float, ...] = (1e-3, 1e-2, 5e-2)
"""Communication step sizes of the CS runs, s (docs/ARCHITECTURE.md: accuracy must not depend on them)."""

ME_RELATIVE_TOLERANCE = 1e-10
"""fmpy's CVode tolerance for the ME runs (its absolute tolerance is this times the state nominals)."""
ME_OUTPUT_INTERVAL = 1e-3

# Thresholds. The reference itself is accurate to ~5e-9 relative (solver.SolverOptions); the FMUs'
# integrators are adaptive with their own tolerances. The relative limits on the jump metrics are
# the ones the FMUs promise (the README: native 1e-6 at any communication step; pythonfmu
# 1e-5), still ~1000x below what a 1 % error in a stiffness does to a jump.
NATIVE_METRIC_TOLERANCE = 1e-6  # relative error of airtime, clearance and t_liftoff
PYTHONFMU_METRIC_TOLERANCE = 1e-5
TRAJECTORY_TOLERANCE = 2e-5  # m, max |y_FMU - y_ref| over the samples
BAND_RELATIVE_WIDTH = 1e-4  # fmpy band half-width, fraction of the signal's range
BAND_WIDTH_SAMPLES = 3  # fmpy band horizontal width, samples of the band grid
BAND_SAMPLES = 20000  # band grid over the run

FORCE_GRID_U = 41
FORCE_GRID_U_DOT: tuple[float, ...] = (-1.0, -0.1, 0.0, 0.1, 1.0)  # m/s
FORCE_GRID_MARGIN = 0.02  # fraction of the reachable range kept away from each fold limit
FORCE_RELATIVE_TOLERANCE = 1e-9
# Floors of the relative errors of the grid, in each quantity's unit (a quantity crossing zero).
FORCE_FLOORS = {"F": 1e-6, "F_spring": 1e-6, "F_damper": 1e-6, "theta_M": 1e-9, "folding_ratio": 1e-9,
                "energy": 1e-9}

JUMP_OUTPUTS = ("y1", "y2", "launch_airtime", "launch_clearance", "launch_t_liftoff", "launch_t_landing",
                "airtime", "jumps", "airborne")


@dataclass(frozen=True)
class ReferenceJump:
    """The reference release jump of a preset, and where to stop the FMU runs.

    The release jump is read from the FMU's launch outputs (``launch_airtime``,
    ``launch_clearance``, ``launch_t_liftoff``), which keep the first flight however long the run.
    ``stop_time`` lies between the first landing and the next lift-off (the jumper hops again
    after landing), so that the run ends on the ground with ``jumps`` = 1 and the per-flight
    ``airtime`` equal to the launch's. ``after_landing`` continues the reference from the
    landing to just past ``stop_time``.
    """

    preset: str
    jumper: Jumper
    result: JumpResult
    after_landing: Simulation
    stop_time: float

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Reference states [y1, v1, y2, v2] (shape (4, n)) at times t; after an event at an event time."""
        t = np.asarray(t, dtype=float)
        x, _ = self.result.simulation.sample(np.minimum(t, self.result.t_landing))
        later = t > self.result.t_landing
        if np.any(later):
            x[:, later] = self.after_landing.sample(t[later])[0]
        return x


@lru_cache(maxsize=None)
def reference_jump(preset: str) -> ReferenceJump:
    """The reference release jump of ``preset`` (computed once per process, ~1 s)."""
    jumper = preset_jumper(preset)
    result = release_jump(jumper)
    sim = result.simulation
    horizon = 0.4  # s: a hop after landing comes within ~50 ms for the presets
    after = simulate(sim.system, None, t_start=result.t_landing, t_end=result.t_landing + horizon,
                     initial_state=sim.final_state, initial_mode=sim.final_mode, stop_after_landings=1)
    gap = (after.flights[0].t_liftoff - result.t_landing) if after.flights else horizon
    return ReferenceJump(preset, jumper, result, after, stop_time=result.t_landing + 0.5 * min(gap, 0.2))


@dataclass
class JumpRun:
    """One FMU run of the release jump."""

    preset: str
    interface: str  # "ME" or "CS"
    step: float | None  # communication step (CS), s
    result: np.ndarray | None = None  # fmpy's structured array
    error: str | None = None

    @property
    def label(self) -> str:
        return "ME (CVode)" if self.interface == "ME" else f"CS {(self.step or 0.0) * 1e3:g} ms"


@dataclass
class JumpComparison:
    """A run against its reference: the numbers behind the checks and the figures."""

    run: JumpRun
    reference: ReferenceJump
    t: np.ndarray = field(default_factory=lambda: np.empty(0))
    y_fmu: np.ndarray = field(default_factory=lambda: np.empty((2, 0)))
    y_ref: np.ndarray = field(default_factory=lambda: np.empty((2, 0)))
    metrics: dict[str, float] = field(default_factory=dict)
    band_outliers: dict[str, float] = field(default_factory=dict)

    @property
    def error(self) -> np.ndarray:
        return np.abs(self.y_fmu - self.y_ref)


def run_jump(info: FMUInfo, preset: str, interface: str, step: float | None) -> JumpRun:
    """Simulate the release jump of ``preset`` with the FMU through :func:`fmpy.simulate_fmu`."""
    ref = reference_jump(preset)
    run = JumpRun(preset, interface, step)
    # nonlinear: the FMU as shipped (its start values); linear: every parameter set
    start = xml_start_values(info) if preset == "nonlinear" else parameter_values(info, ref.jumper)
    try:
        run.result = simulate_fmu(
            str(info.unzipdir), model_description=info.description, start_time=0.0, stop_time=ref.stop_time,
            fmi_type="ModelExchange" if interface == "ME" else "CoSimulation",
            output_interval=ME_OUTPUT_INTERVAL if interface == "ME" else step,
            relative_tolerance=ME_RELATIVE_TOLERANCE if interface == "ME" else None,
            start_values=start, output=list(JUMP_OUTPUTS),
            record_events=True)
    except Exception as exc:  # noqa: BLE001 - an FMU failing is a finding for the report
        run.error = f"{type(exc).__name__}: {exc}"
    return run


def compare_jump(run: JumpRun) -> JumpComparison:
    ref = reference_jump(run.preset)
    cmp = JumpComparison(run, ref)
    if run.result is None:
        return cmp
    r = run.result
    t = np.asarray(r["time"], dtype=float)
    x = ref.sample(t)
    cmp.t = t
    cmp.y_fmu = np.vstack([r["y1"], r["y2"]]).astype(float)
    cmp.y_ref = np.vstack([x[0], x[2]])
    last = r[-1]
    cmp.metrics = {
        "airtime": float(last["launch_airtime"]) - ref.result.airtime,
        "clearance": float(last["launch_clearance"]) - ref.result.clearance,
        "t_liftoff": float(last["launch_t_liftoff"]) - ref.result.t_liftoff,
        "jumps": float(last["jumps"]) - 1.0,
    }
    # fmpy's band check against the reference resampled densely (events included).
    t_band = np.union1d(np.linspace(0.0, ref.stop_time, BAND_SAMPLES), [ref.result.t_liftoff, ref.result.t_landing])
    xb = ref.sample(t_band)
    for i, name in ((0, "y1"), (2, "y2")):
        _, _, _, outliers = validate_signal(t=t, y=np.asarray(r[name], dtype=float), t_ref=t_band.copy(),
                                            y_ref=xb[i], num=BAND_SAMPLES, dx=BAND_WIDTH_SAMPLES,
                                            dy=BAND_RELATIVE_WIDTH)
        cmp.band_outliers[name] = float(np.sum(outliers))
    return cmp


def metric_tolerance(info: FMUInfo) -> float:
    """The relative tolerance on the jump metrics that this kind of FMU promises."""
    tool = (info.description.generationTool or "").lower()
    return PYTHONFMU_METRIC_TOLERANCE if "pythonfmu" in tool else NATIVE_METRIC_TOLERANCE


def jump_checks(info: FMUInfo, cmp: JumpComparison) -> list[Check]:
    run = cmp.run
    prefix = f"{run.preset} {run.label}"
    names = [f"{prefix}: airtime rel. error", f"{prefix}: clearance rel. error", f"{prefix}: t_liftoff rel. error",
             f"{prefix}: jumps - 1", f"{prefix}: y1 max abs error", f"{prefix}: y2 max abs error",
             f"{prefix}: y1, y2 samples outside fmpy band"]
    metric = metric_tolerance(info)
    limits = [metric, metric, metric, 0, TRAJECTORY_TOLERANCE, TRAJECTORY_TOLERANCE, 0]
    if run.result is None:
        return not_measured(info.label, GROUP, names, limits, f"the run failed: {run.error}")
    ref = cmp.reference.result
    err = cmp.error
    band = (f"band: +-{BAND_RELATIVE_WIDTH:g} x range, {BAND_WIDTH_SAMPLES} of {BAND_SAMPLES} samples wide; "
            f"y1 {cmp.band_outliers['y1']:g}, y2 {cmp.band_outliers['y2']:g} outliers of {cmp.t.size}")
    return [
        at_most(info.label, GROUP, names[0], abs(cmp.metrics["airtime"]) / ref.airtime, limits[0], "",
                f"reference {ref.airtime:.9f} s, error {cmp.metrics['airtime']:+.3g} s"),
        at_most(info.label, GROUP, names[1], abs(cmp.metrics["clearance"]) / ref.clearance, limits[1], "",
                f"reference {ref.clearance:.9f} m, error {cmp.metrics['clearance']:+.3g} m"),
        at_most(info.label, GROUP, names[2], abs(cmp.metrics["t_liftoff"]) / ref.t_liftoff, limits[2], "",
                f"reference {ref.t_liftoff:.9f} s, error {cmp.metrics['t_liftoff']:+.3g} s"),
        at_most(info.label, GROUP, names[3], abs(cmp.metrics["jumps"]), 0, "",
                f"one lift-off by t = {cmp.reference.stop_time:.4f} s"),
        at_most(info.label, GROUP, names[4], float(np.max(err[0])), limits[4], "m", f"{cmp.t.size} samples"),
        at_most(info.label, GROUP, names[5], float(np.max(err[1])), limits[5], "m", f"{cmp.t.size} samples"),
        at_most(info.label, GROUP, names[6], cmp.band_outliers["y1"] + cmp.band_outliers["y2"], 0, "", band),
    ]


def jump_interfaces(info: FMUInfo, cs_steps: tuple[float, ...] = CS_STEPS) -> list[tuple[str, float | None]]:
    """(interface, step) of every run the FMU gets: ME once, CS at each step size."""
    out: list[tuple[str, float | None]] = []
    if "ME" in info.interfaces:
        out.append(("ME", None))
    if "CS" in info.interfaces:
        out += [("CS", h) for h in cs_steps]
    return out


def validate_jumper(info: FMUInfo, presets: tuple[str, ...] = PRESETS,
                    cs_steps: tuple[float, ...] = CS_STEPS) -> tuple[list[Check], list[JumpComparison]]:
    """Every release-jump check of a TMPJumper FMU, and the comparisons (for the figures)."""
    checks: list[Check] = []
    comparisons: list[JumpComparison] = []
    for preset in presets:
        for interface, step in jump_interfaces(info, cs_steps):
            cmp = compare_jump(run_jump(info, preset, interface, step))
            comparisons.append(cmp)
            checks += jump_checks(info, cmp)
    return checks, comparisons


# -- TMPSpringDamper ---------------------------------------------------------------------------
FORCE_OUTPUTS = ("F", "F_spring", "F_damper", "theta_M", "folding_ratio", "energy")


@dataclass
class ForceGrid:
    """The (u, u_dot) grid, the FMU's outputs and the reference values (shape (points,) each)."""

    preset: str
    interface: str
    u: np.ndarray
    u_dot: np.ndarray
    fmu: dict[str, np.ndarray] = field(default_factory=dict)
    reference: dict[str, np.ndarray] = field(default_factory=dict)
    error: str | None = None

    def relative_errors(self) -> dict[str, float]:
        out = {}
        for name in FORCE_OUTPUTS:
            ref = self.reference[name]
            scale = np.maximum(np.abs(ref), FORCE_FLOORS[name])
            out[name] = float(np.max(np.abs(self.fmu[name] - ref) / scale))
        return out


def force_grid_points(jumper: Jumper) -> tuple[np.ndarray, np.ndarray]:
    """u (m) over the reachable range minus a margin at each fold limit, times the u_dot values."""
    lo, hi = jumper.design.full_stretch_compression, jumper.design.full_fold_compression
    margin = FORCE_GRID_MARGIN * (hi - lo)
    u = np.linspace(lo + margin, hi - margin, FORCE_GRID_U)
    uu, vv = np.meshgrid(u, np.array(FORCE_GRID_U_DOT), indexing="ij")
    return uu.ravel(), vv.ravel()


def force_reference(jumper: Jumper, u: np.ndarray, u_dot: np.ndarray) -> dict[str, np.ndarray]:
    """The Python model's values at the grid points (docs/ARCHITECTURE.md: F = F_spring + F_damper, F_damper = C u_dot)."""
    design = jumper.design
    F_spring = np.asarray(tmp_force.force(design, u), dtype=float)
    F_damper = jumper.C * u_dot
    thM = np.asarray(kinematics.theta_M(design, u), dtype=float)
    return {"F": F_spring + F_damper, "F_spring": F_spring, "F_damper": F_damper, "theta_M": thM,
            "folding_ratio": np.asarray(kinematics.folding_ratio(thM), dtype=float),
            "energy": np.asarray(tmp_force.stored_energy(design, u), dtype=float)}


def probe_force_grid(info: FMUInfo, preset: str, interface: str) -> ForceGrid:
    """Set (u, u_dot) point by point through fmpy and read the outputs (CS: one 1 ms doStep per point)."""
    jumper = preset_jumper(preset)
    u, u_dot = force_grid_points(jumper)
    grid = ForceGrid(preset, interface, u, u_dot, reference=force_reference(jumper, u, u_dot))
    defaults = preset == "nonlinear"
    start = {} if defaults else parameter_values(info, jumper)
    values = np.full((len(FORCE_OUTPUTS), u.size), math.nan)
    try:
        with open_instance(info, interface, start, apply_defaults=defaults) as inst:
            t, h = 0.0, 1e-3
            for k in range(u.size):
                inst.set(("u", "u_dot"), (u[k], u_dot[k]))
                if interface == "CS":
                    inst.do_step(t, h)
                    t += h
                values[:, k] = inst.get(FORCE_OUTPUTS)
    except Exception as exc:  # noqa: BLE001 - an FMU failing is a finding for the report
        grid.error = f"{type(exc).__name__}: {exc}"
    grid.fmu = {name: values[i] for i, name in enumerate(FORCE_OUTPUTS)}
    return grid


def force_grid_checks(info: FMUInfo, grid: ForceGrid) -> list[Check]:
    prefix = f"{grid.preset} {grid.interface} (u, u_dot) grid"
    names = [f"{prefix}: {name} max rel. error" for name in FORCE_OUTPUTS]
    if grid.error is not None:
        return not_measured(info.label, GROUP, names, FORCE_RELATIVE_TOLERANCE, f"the probe failed: {grid.error}")
    errors = grid.relative_errors()
    detail = (f"{grid.u.size} points, u in [{grid.u.min() * 1e3:.4g}, {grid.u.max() * 1e3:.4g}] mm, "
              f"u_dot in {list(FORCE_GRID_U_DOT)} m/s")
    return [at_most(info.label, GROUP, n, errors[name], FORCE_RELATIVE_TOLERANCE, "", detail)
            for n, name in zip(names, FORCE_OUTPUTS)]


def validate_spring_damper(info: FMUInfo, presets: tuple[str, ...] = PRESETS) -> tuple[list[Check], list[ForceGrid]]:
    """Every grid check of a TMPSpringDamper FMU, in each of its interfaces."""
    checks: list[Check] = []
    grids: list[ForceGrid] = []
    for preset in presets:
        for interface in info.interfaces:
            grid = probe_force_grid(info, preset, interface)
            grids.append(grid)
            checks += force_grid_checks(info, grid)
    return checks, grids


def validate_reference(info: FMUInfo, cs_steps: tuple[float, ...] = CS_STEPS) -> tuple[list[Check], list[Any]]:
    """The reference checks of any FMU of ours."""
    if info.model == "TMPJumper":
        return validate_jumper(info, cs_steps=cs_steps)
    return validate_spring_damper(info)

