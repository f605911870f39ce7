"""System-level co-simulation: TMPSpringDamper between two TMPMass FMUs, with ground contact.

The reason the force element exists: a user drops TMPSpringDamper into a system. Here the system
is the jumper itself, assembled from three FMUs and run by two masters:

* **libcosimpy** (libcosim's fixed-step master, an independent importer), and
* **fmpy**: a small fixed-step master loop below (:func:`run_fmpy`), Gauss-Seidel ordered.

Connections (one body's output to another's input, no algebra in between)::

    lower (TMPMass, ground contact, m = m1) --y, v--> upper.y_ref, upper.v_ref
    upper (TMPMass, free, m = m2, offset = H0) --u, u_dot--> bellow.u, bellow.u_dot
    bellow (TMPSpringDamper) --F--> lower.F_down, upper.F_up
    actuator F_ext (demo) --> upper.F_down

The upper mass's relative outputs ``u = H0 - (y2 - y1)`` and ``u_dot = v1 - v2`` are its link to
the lower mass (a relative position sensor), which is what lets the bellow be connected with plain
variable connections. TMPMass moves exactly under a held force (parabolas, exact landing), so the
difference from the monolithic reference (:func:`tmpjump.simulation.solver.release_jump`) is the coupling
error of the co-simulation: it shrinks like the communication step h to the power of the
coupling's order (1 for these explicit, zero-order-hold masters), which the convergence study shows.

libcosim runs in a child process: a C++ exception inside libcosim (e.g. an FMU's input rejected
with Discard) aborts its whole process, and the harness must report that as a failed row.
"""

from __future__ import annotations

import dataclasses
import math
import os
import pickle
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable

import numpy as np
from fmpy import extract, instantiate_fmu, read_model_description

from tmpjump.simulation.history import StepSequence, compress_release_cycles
from tmpjump.model.presets import preset_jumper
from tmpjump.simulation.solver import release_jump, simulate
from tmpjump.model.dynamics import JumperSystem
from tmpjump.simulation.linearize import ground_equilibrium_compression

from tmpjump.fmi.archive_safety import check_fmu_archive, check_ssp_archive
from tmpjump.harness.checks import Check, at_least, at_most, not_measured
from tmpjump.harness.fmus import FMUInfo, HarnessError

GROUP = "cosim"

STEPS: tuple[float, ...] = (6.25e-5, 3.125e-5, 1.5625e-5, 7.8125e-6)
QUICK_STEPS: tuple[float, ...] = (6.25e-5, 3.125e-5, 1.5625e-5)
"""Communication steps, s. Why so small: a force held over a step feeds the spring-mass energy at
a rate ~ w^2 h / 2, and in flight the bellow stretches to -32 mm of its -36.7 mm limit, where it is
stiff (w ~ 1e3 rad/s); above ~1e-4 s the libcosim run leaves the reachable range."""
MIN_ORDER = 0.8
"""The fitted order of the coupling error must be at least this (first-order coupling)."""
FINEST_AIRTIME_TOLERANCE = 2e-3  # s, at the finest step (first-order coupling: ~1 ms at 16 us)
FINEST_CLEARANCE_TOLERANCE = 5e-3  # m
LANDING_MARGIN = 0.02  # s after the reference landing: the release runs stop there
DEMO_STEP = 3.125e-5  # s, the three-FMU demo
DEMO_CYCLES = 3
DEMO_AIRTIME_TOLERANCE = 3e-3
"""s, the first release jump of the three-FMU demo: twice its coupling error at DEMO_STEP (measured
1.50 ms at 31.25 us and 0.73 ms at 15.6 us: first order). A bellow 3 % stiffer moves the airtime
by 6.9 ms (the oracle), so the check notices it; the later release jumps start from the ringing
that the previous landing leaves (30-47 ms off at this step) and are reported, not checked."""
JUMPER_DEMO_AIRTIME_TOLERANCE = 1e-5  # s per jump: TMPJumper locates its events inside doStep
RELEASE_WINDOW = 0.1  # s: the release jump lifts off within this time after the release


@dataclass(frozen=True)
class SystemSetup:
    """The three FMUs and the parameters of the co-simulated jumper (SI)."""

    spring_path: str
    mass_path: str
    m1: float
    m2: float
    g: float
    H0: float
    u0: float

    @classmethod
    def release(cls, spring_path: Path, mass_path: Path, preset: str = "nonlinear") -> "SystemSetup":
        j = preset_jumper(preset)
        return cls(str(spring_path), str(mass_path), j.m1, j.m2, j.g, j.H0, j.u_max)


@dataclass
class CosimRun:
    """What one co-simulation measured (the lower mass's flight records and time series)."""

    master: str
    step: float
    t_liftoff: float = math.nan
    t_landing: float = math.nan
    clearance: float = math.nan
    liftoffs: float = math.nan
    t: np.ndarray = field(default_factory=lambda: np.empty(0))
    y1: np.ndarray = field(default_factory=lambda: np.empty(0))
    y2: np.ndarray = field(default_factory=lambda: np.empty(0))
    flights: list[tuple[float, float, float]] = field(default_factory=list)  # (t_liftoff, t_landing, y_max)
    error: str | None = None

    @property
    def airtime(self) -> float:
        return self.t_landing - self.t_liftoff


# -- the flight log, the same for both masters --------------------------------------------------
class FlightLog:
    """Collects completed flights from a body's flight records, read after each step or poll.

    The FMUs report the latest landing time and the airtime and clearance of the last completed
    flight, set at its landing; a new landing time closes a flight. (The latest lift-off time is
    not used: a landing and an immediate new lift-off can fall into one step.)
    """

    def __init__(self) -> None:
        self.flights: list[tuple[float, float, float]] = []  # (t_liftoff, t_landing, clearance)
        self._landed_at = 0.0

    def update(self, t_landing: float, airtime: float, clearance: float) -> None:
        if t_landing > self._landed_at:
            self.flights.append((t_landing - airtime, t_landing, clearance))
            self._landed_at = t_landing


# -- fmpy master ---------------------------------------------------------------------------------
class _Slave:
    """An FMI 2 CS instance through fmpy, addressed by variable names."""

    def __init__(self, path: str, name: str, start: dict[str, Any]) -> None:
        check_fmu_archive(path)
        self.md = read_model_description(path)
        self.unzipdir = extract(path)
        self.fmu = instantiate_fmu(self.unzipdir, self.md, fmi_type="CoSimulation")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.fmu.setupExperiment(startTime=0.0)
        for k, v in start.items():
            if self.types[k] == "Boolean":
                self.fmu.setBoolean([self.vr[k]], [bool(v)])
            else:
                self.fmu.setReal([self.vr[k]], [float(v)])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.name = name

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def get_bool(self, name: str) -> bool:
        return bool(self.fmu.getBoolean([self.vr[name]])[0])

    def set(self, **values: float) -> None:
        self.fmu.setReal([self.vr[n] for n in values], [float(v) for v in values.values()])

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self) -> None:
        import shutil

        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()
            shutil.rmtree(self.unzipdir, ignore_errors=True)


def _mass_starts(s: SystemSetup) -> tuple[dict[str, Any], dict[str, Any]]:
    lower = {"m": s.m1, "g": s.g, "y0": 0.0, "v0": 0.0, "ground": True}
    upper = {"m": s.m2, "g": s.g, "y0": s.H0 - s.u0, "v0": 0.0, "offset": s.H0, "ground": False}
    return lower, upper


def run_fmpy(setup: SystemSetup, h: float, t_end: float, F_ext: Callable[[float], float] | None = None,
             stop_after_landing: bool = True) -> CosimRun:
    """A fixed-step Gauss-Seidel master over fmpy's FMI 2 CS calls.

    Per step: the bellow reads the upper mass's link outputs (u, u_dot) and gives F; both masses
    step under the held forces; the upper mass's link inputs take the lower mass's new state.
    """
    run = CosimRun("fmpy", h)
    lo_start, up_start = _mass_starts(setup)
    slaves: list[_Slave] = []
    try:
        lower = _Slave(setup.mass_path, "lower", lo_start)
        slaves.append(lower)
        upper = _Slave(setup.mass_path, "upper", up_start)
        slaves.append(upper)
        bellow = _Slave(setup.spring_path, "bellow", {})
        slaves.append(bellow)
        log = FlightLog()
        n = int(round(t_end / h))
        ts, y1s, y2s = [0.0], [lower.get("y")[0]], [upper.get("y")[0]]
        for k in range(n):
            t = k * h
            u, u_dot = upper.get("u", "u_dot")
            bellow.set(u=u, u_dot=u_dot)
            bellow.step(t, h)
            F = bellow.get("F")[0]
            lower.set(F_down=F)
            upper.set(F_up=F, F_down=F_ext(t) if F_ext else 0.0)
            lower.step(t, h)
            upper.step(t, h)
            y1, v1 = lower.get("y", "v")
            upper.set(y_ref=y1, v_ref=v1)
            ts.append(t + h)
            y1s.append(y1)
            y2s.append(upper.get("y")[0])
            tland, air, clear, nl = lower.get("t_landing", "airtime", "clearance", "liftoffs")
            log.update(tland, air, clear)
            if stop_after_landing and log.flights:
                break
        _finish(run, log, nl, np.array(ts), np.array(y1s), np.array(y2s))
    except Exception as exc:  # noqa: BLE001 - an FMU failing is a finding
        run.error = f"{type(exc).__name__}: {exc}"
    finally:
        for s in slaves:
            try:
                s.close()
            except Exception:  # noqa: BLE001
                pass
    return run


def _finish(run: CosimRun, log: FlightLog, liftoffs: float, t: np.ndarray, y1: np.ndarray, y2: np.ndarray) -> None:
    run.flights = list(log.flights)
    run.liftoffs = liftoffs
    run.t, run.y1, run.y2 = t, y1, y2
    if log.flights:
        run.t_liftoff, run.t_landing, run.clearance = log.flights[0]


# -- libcosim master -----------------------------------------------------------------------------
@dataclass(frozen=True)
class LibcosimSpec:
    """A libcosim system as plain data (picklable, for the child process).

    Attributes
    ----------
    slaves : tuple of (instance name, FMU path, {variable: initial value})
    connections : tuple of (from instance, output, to instance, input), Real variables
    actuator : (instance, input, values) or None
        An input overridden from Python before step k with ``values[k]`` (held over the step).
    polled : tuple of (instance, variable)
        Real outputs read every ``poll_every`` steps and at the end.
    """

    slaves: tuple[tuple[str, str, tuple[tuple[str, Any], ...]], ...]
    connections: tuple[tuple[str, str, str, str], ...]
    polled: tuple[tuple[str, str], ...]
    step: float
    t_end: float
    poll_every: int
    actuator: tuple[str, str, tuple[float, ...]] | None = None
    ssp: str | None = None
    """An SSP archive to load instead (``CosimExecution.from_ssp_file``): its components, connections
    and first parameter sets replace ``slaves`` and ``connections``."""


def _libcosim_worker(spec: LibcosimSpec) -> np.ndarray:
    """Run in a child process; returns the polled outputs, shape (1 + len(polled), n), time first."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    ns = int(round(spec.step * 1e9))  # libcosim counts time in integer nanoseconds
    index: dict[str, int] = {}
    vr: dict[str, dict[str, int]] = {}
    if spec.ssp is not None:
        ex = CosimExecution.from_ssp_file(spec.ssp, ns)
        for info in ex.slave_infos():
            index[info.name.decode()] = info.index
            vr[info.name.decode()] = {v.name.decode(): v.reference for v in ex.slave_variables(info.index)}
    else:
        ex = CosimExecution.from_step_size(ns)
    for name, path, initial in spec.slaves if spec.ssp is None else ():
        index[name] = ex.add_local_slave(CosimLocalSlave(path, name))
        vr[name] = {v.name.decode(): v.reference for v in ex.slave_variables(index[name])}
        for var, value in initial:
            ok = ex.boolean_initial_value(index[name], vr[name][var], value) if isinstance(value, bool) else \
                ex.real_initial_value(index[name], vr[name][var], float(value))
            if not ok:
                raise HarnessError(f"libcosim refused the initial value {name}.{var} = {value}")
    for src, out, dst, inp in spec.connections if spec.ssp is None else ():
        ex.connect_real_variables(index[src], vr[src][out], index[dst], vr[dst][inp])
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    manipulator = CosimManipulator.create_override()
    ex.add_manipulator(manipulator)
    n = int(round(spec.t_end / spec.step))
    rows = []

    def poll(k: int) -> None:
        rows.append([k * spec.step] + [observer.last_real_values(index[i], [vr[i][v]])[0] for i, v in spec.polled])

    act = spec.actuator
    for k in range(n):
        if act is not None:
            manipulator.slave_real_values(index[act[0]], [vr[act[0]][act[1]]], [act[2][k]])
        if not ex.step():
            raise HarnessError(f"libcosim could not complete the step at t = {k * spec.step:.6g} s "
                               "(an FMU refused it: e.g. the bellow's input u outside its reachable range)")
        if (k + 1) % spec.poll_every == 0 or k + 1 == n:
            poll(k + 1)
    return np.array(rows).T


LIBCOSIM_TIMEOUT = 900.0  # s


def run_libcosim(spec: LibcosimSpec) -> np.ndarray:
    """Run ``spec`` in libcosimpy in a fresh Python process (a libcosim abort cannot take the harness
    down, and the child imports nothing that an FMU loaded into this process put on sys.path).

    Raises
    ------
    HarnessError
        With libcosim's reason, or the child's, if the co-simulation did not complete.
    """
    for _name, path, _initial in spec.slaves:  # libcosim's unpacker follows '../' entries
        check_fmu_archive(path)
    if spec.ssp is not None:
        check_ssp_archive(spec.ssp)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    with tempfile.TemporaryDirectory(prefix="harness_libcosim_") as tmp:
        spec_file, result_file = Path(tmp) / "spec.pickle", Path(tmp) / "result.pickle"
        spec_file.write_bytes(pickle.dumps(spec))
        code = "import sys; from tmpjump.harness.cosim import _worker_main; _worker_main(sys.argv[1], sys.argv[2])"
        try:
            done = subprocess.run([sys.executable, "-c", code, str(spec_file), str(result_file)],
                                  capture_output=True, timeout=LIBCOSIM_TIMEOUT, env=env)
        except subprocess.TimeoutExpired as exc:
            raise HarnessError(f"libcosim did not finish within {LIBCOSIM_TIMEOUT:.0f} s") from exc
        if done.returncode != 0 or not result_file.is_file():
            tail = " | ".join(done.stderr.decode(errors="replace").strip().splitlines()[-3:])
            raise HarnessError(f"libcosim's process ended with status {done.returncode}: {tail}")
        status, payload = pickle.loads(result_file.read_bytes())
    if status != "ok":
        raise HarnessError(payload)
    return payload


def _worker_main(spec_file: str, result_file: str) -> None:
    """Entry point of the child process: a pickled LibcosimSpec in, (status, result) out."""
    spec = pickle.loads(Path(spec_file).read_bytes())
    try:
        result: tuple[str, Any] = ("ok", _libcosim_worker(spec))
    except Exception as exc:  # noqa: BLE001 - reported to the parent, which makes it a failed row
        result = ("error", f"{type(exc).__name__}: {exc}")
    Path(result_file).write_bytes(pickle.dumps(result))


LOWER_RECORDS = ("y", "t_landing", "airtime", "clearance", "liftoffs")
SYSTEM_CONNECTIONS: tuple[tuple[str, str, str, str], ...] = (
    ("upper", "u", "bellow", "u"), ("upper", "u_dot", "bellow", "u_dot"),
    ("bellow", "F", "lower", "F_down"), ("bellow", "F", "upper", "F_up"),
    ("lower", "y", "upper", "y_ref"), ("lower", "v", "upper", "v_ref"))
"""The system of the module docstring: (from instance, output, to instance, input)."""
SYSTEM_POLLED: tuple[tuple[str, str], ...] = tuple(("lower", v) for v in LOWER_RECORDS) + (("upper", "y"),)


def system_spec(setup: SystemSetup, h: float, t_end: float, poll_every: int,
                actuator: tuple[float, ...] | None = None) -> LibcosimSpec:
    """The bellow between two masses (module docstring) as a libcosim system."""
    lo, up = _mass_starts(setup)
    return LibcosimSpec(
        slaves=(("lower", setup.mass_path, tuple(lo.items())), ("upper", setup.mass_path, tuple(up.items())),
                ("bellow", setup.spring_path, ())),
        connections=SYSTEM_CONNECTIONS,
        polled=SYSTEM_POLLED,
        step=h, t_end=t_end, poll_every=poll_every,
        actuator=("upper", "F_down", actuator) if actuator else None)


def run_system_libcosim(setup: SystemSetup, h: float, t_end: float, poll_every: int,
                        actuator: tuple[float, ...] | None = None) -> CosimRun:
    """The three-FMU jumper in libcosim: the lower mass's flights and y1, y2 at the polled times."""
    return _system_run(system_spec(setup, h, t_end, poll_every, actuator), "libcosim")


def run_ssp_libcosim(ssp: Path, h: float, t_end: float, poll_every: int) -> CosimRun:
    """The same system loaded by libcosim from an SSP archive (:mod:`tmpjump.harness.ssp`), with its
    default parameter sets (the first binding of each component)."""
    spec = LibcosimSpec(slaves=(), connections=(), polled=SYSTEM_POLLED, step=h, t_end=t_end, poll_every=poll_every,
                        ssp=str(Path(ssp).resolve()))
    return _system_run(spec, "libcosim (SSP)")


def _system_run(spec: LibcosimSpec, master: str) -> CosimRun:
    run = CosimRun(master, spec.step)
    try:
        rows = run_libcosim(spec)
    except HarnessError as exc:
        run.error = str(exc)
        return run
    t, y1, tland, air, clear, nl, y2 = rows
    log = FlightLog()
    for k in range(t.size):
        log.update(tland[k], air[k], clear[k])
    _finish(run, log, float(nl[-1]), t, y1, y2)
    return run


# -- studies ---------------------------------------------------------------------------------------
def fitted_order(steps: np.ndarray, errors: np.ndarray) -> float:
    """Slope of log|error| against log h (least squares): the order of the coupling error."""
    e = np.abs(errors)
    ok = np.isfinite(e) & (e > 0)
    if np.count_nonzero(ok) < 2:
        return math.nan
    return float(np.polyfit(np.log(steps[ok]), np.log(e[ok]), 1)[0])


@dataclass
class Convergence:
    """The release jump at several communication steps in one master, against the reference."""

    master: str
    runs: list[CosimRun]
    reference_airtime: float
    reference_clearance: float

    @property
    def steps(self) -> np.ndarray:
        return np.array([r.step for r in self.runs])

    @property
    def airtime_errors(self) -> np.ndarray:
        return np.array([r.airtime - self.reference_airtime for r in self.runs])

    @property
    def clearance_errors(self) -> np.ndarray:
        return np.array([r.clearance - self.reference_clearance for r in self.runs])


def convergence_study(spring: FMUInfo, mass_fmu: Path, steps: tuple[float, ...]) -> list[Convergence]:
    """The release jump at each step size in libcosim and in the fmpy master loop."""
    ref = release_jump(preset_jumper("nonlinear"))
    setup = SystemSetup.release(spring.path, mass_fmu)
    # Stop shortly after the landing, before the hop that follows it ~50 ms later.
    t_end = ref.t_landing + LANDING_MARGIN
    libcosim = [run_system_libcosim(setup, h, t_end, poll_every=int(round(t_end / h))) for h in steps]
    fmpy_runs = [run_fmpy(setup, h, t_end) for h in steps]
    return [Convergence("libcosim", libcosim, ref.airtime, ref.clearance),
            Convergence("fmpy", fmpy_runs, ref.airtime, ref.clearance)]


def convergence_checks(subject: str, conv: Convergence) -> list[Check]:
    label = f"{conv.master} release jump"
    h_min = conv.steps.min() * 1e3
    names = [f"{label}: order of the airtime error", f"{label}: order of the clearance error",
             f"{label}: airtime error at h = {h_min:g} ms", f"{label}: clearance error at h = {h_min:g} ms"]
    limits = [MIN_ORDER, MIN_ORDER, FINEST_AIRTIME_TOLERANCE, FINEST_CLEARANCE_TOLERANCE]
    failed = [r for r in conv.runs if r.error or not math.isfinite(r.airtime)]
    if failed:
        reason = failed[0].error or f"no landing by the end of the run at h = {failed[0].step:g} s"
        return not_measured(subject, GROUP, names, limits, f"h = {failed[0].step:g} s: {reason}")
    finest = int(np.argmin(conv.steps))
    da = ", ".join(f"{h * 1e3:g} ms: {e:+.3g}" for h, e in zip(conv.steps, conv.airtime_errors))
    dc = ", ".join(f"{h * 1e3:g} ms: {e:+.3g}" for h, e in zip(conv.steps, conv.clearance_errors))
    return [
        at_least(subject, GROUP, names[0], fitted_order(conv.steps, conv.airtime_errors), limits[0], "",
                 f"airtime errors (s) {da}"),
        at_least(subject, GROUP, names[1], fitted_order(conv.steps, conv.clearance_errors), limits[1], "",
                 f"clearance errors (m) {dc}"),
        at_most(subject, GROUP, names[2], abs(conv.airtime_errors[finest]), limits[2], "s",
                f"reference {conv.reference_airtime:.6f} s"),
        at_most(subject, GROUP, names[3], abs(conv.clearance_errors[finest]), limits[3], "m",
                f"reference {conv.reference_clearance:.6f} m"),
    ]


DROP_IN_TOLERANCE = 1e-6
"""s and m: two spring-damper FMUs of the same physics in the same co-simulation agree to their
own accuracy (the coupling error is the same for both)."""


def drop_in_checks(other: FMUInfo, spring: FMUInfo, mass_fmu: Path, baseline: CosimRun) -> list[Check]:
    """``other`` in place of ``spring`` in libcosim at the baseline's step: the same jump."""
    subject = f"cosim {other.label}"
    label = f"libcosim release jump with {other.label} in place of {spring.label} (h = {baseline.step * 1e3:g} ms)"
    names = [f"{label}: airtime difference", f"{label}: clearance difference"]
    ref = release_jump(preset_jumper("nonlinear"))
    setup = SystemSetup.release(other.path, mass_fmu)
    t_end = ref.t_landing + LANDING_MARGIN
    run = run_system_libcosim(setup, baseline.step, t_end, poll_every=int(round(t_end / baseline.step)))
    if run.error or not math.isfinite(run.airtime) or not math.isfinite(baseline.airtime):
        return not_measured(subject, GROUP, names, DROP_IN_TOLERANCE, run.error or "no landing")
    return [at_most(subject, GROUP, names[0], abs(run.airtime - baseline.airtime), DROP_IN_TOLERANCE, "s",
                    f"{run.airtime:.9f} s vs {baseline.airtime:.9f} s"),
            at_most(subject, GROUP, names[1], abs(run.clearance - baseline.clearance), DROP_IN_TOLERANCE, "m",
                    f"{run.clearance:.9f} m vs {baseline.clearance:.9f} m")]


# -- the repeated-jump demo ----------------------------------------------------------------------
def demo_ramp(preset: str = "nonlinear", cycles: int = DEMO_CYCLES) -> dict[str, Any]:
    """The actuator: ramp to the force that holds the bellow at u_max, hold, release, rest; repeated."""
    j = preset_jumper(preset)
    return dict(force=j.F_max - j.m2 * j.g, ramp=0.3, hold=0.2, rest=1.0, cycles=cycles, start=0.05)


ACTUATOR_STEP = 5e-3
"""s: the actuator is a digital controller: its force is sampled every 5 ms and held. The same
held signal drives the FMUs and the reference solver (the bellow's ringing after a ramp depends
on the staircase, and the release jump on that ringing)."""


def held_actuator(ramp: dict[str, Any], t_end: float) -> StepSequence:
    """The actuator force sampled at k * ACTUATOR_STEP and held; only the changes are kept."""
    history = compress_release_cycles(**ramp)
    t = np.arange(int(round(t_end / ACTUATOR_STEP))) * ACTUATOR_STEP
    v = np.array([float(history(x)) for x in t])
    keep = np.concatenate([[True], v[1:] != v[:-1]])
    return StepSequence(tuple(float(x) for x in t[keep]), tuple(float(x) for x in v[keep]))


def per_step(actuator: StepSequence, h: float, t_end: float) -> tuple[float, ...]:
    """The held actuator at each communication point k h."""
    t = np.arange(int(round(t_end / h))) * h
    i = np.searchsorted(np.asarray(actuator.times), t + 1e-12, side="right") - 1
    values = np.asarray(actuator.values)
    return tuple(float(values[j]) if j >= 0 else 0.0 for j in i)


def release_times(actuator: StepSequence) -> list[float]:
    """Times where the held actuator force drops to zero (a release)."""
    v = np.asarray(actuator.values)
    drops = np.flatnonzero((v[:-1] > 0.0) & (v[1:] == 0.0)) + 1
    return [float(actuator.times[i]) for i in drops]


@dataclass
class Demo:
    """Repeated compress-release jumps driven by an actuator, co-simulated, and the reference."""

    label: str
    step: float
    ramp: dict[str, Any]
    releases: list[float]
    t: np.ndarray
    y1: np.ndarray
    y2: np.ndarray
    flights: list[tuple[float, float, float]]
    reference_t: np.ndarray
    reference_y1: np.ndarray
    reference_y2: np.ndarray
    reference_flights: list[tuple[float, float, float]]
    tolerance: float
    error: str | None = None


def release_jumps(flights: list[tuple[float, float, float]], releases: list[float]
                  ) -> list[tuple[float, float, float] | None]:
    """For each release, the first flight that lifts off within RELEASE_WINDOW after it (or None).

    The flights in between are the hops after a landing (their airtimes depend chaotically on
    the landing; the release jumps do not).
    """
    out: list[tuple[float, float, float] | None] = []
    for r in releases:
        after = [f for f in flights if r <= f[0] < r + RELEASE_WINDOW]
        out.append(after[0] if after else None)
    return out


def _reference_demo(actuator: StepSequence, t_end: float, u_rest: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[tuple[float, float, float]]]:
    j = preset_jumper("nonlinear")
    sim = simulate(JumperSystem(j), actuator, t_end=t_end, initial_state=[0.0, 0.0, j.H0 - u_rest, 0.0])
    t = np.linspace(0.0, t_end, 4001)
    x, _ = sim.sample(t)
    flights = [(f.t_liftoff, f.t_landing, f.clearance) for f in sim.flights if f.t_landing is not None]
    return t, x[0], x[2], flights


@lru_cache(maxsize=4)
def _demo_setup(cycles: int) -> tuple[dict[str, Any], float, float, StepSequence,
                                     tuple[np.ndarray, np.ndarray, np.ndarray, list[tuple[float, float, float]]]]:
    ramp = demo_ramp(cycles=cycles)
    t_end = float(compress_release_cycles(**ramp).breakpoints[-1])
    u_rest = ground_equilibrium_compression(preset_jumper("nonlinear"))
    actuator = held_actuator(ramp, t_end)
    return ramp, t_end, u_rest, actuator, _reference_demo(actuator, t_end, u_rest)


def demo_system(spring: FMUInfo, mass_fmu: Path, cycles: int = DEMO_CYCLES) -> Demo:
    """The demo with the three-FMU system in libcosim (the actuator pushes the upper mass down)."""
    ramp, t_end, u_rest, actuator, ref = _demo_setup(cycles)
    setup = dataclasses.replace(SystemSetup.release(spring.path, mass_fmu), u0=u_rest)
    run = run_system_libcosim(setup, DEMO_STEP, t_end, poll_every=int(round(ACTUATOR_STEP / DEMO_STEP)),
                              actuator=per_step(actuator, DEMO_STEP, t_end))
    return Demo(f"{spring.label} between two TMPMass", DEMO_STEP, ramp, release_times(actuator), run.t, run.y1,
                run.y2, run.flights, *ref, tolerance=DEMO_AIRTIME_TOLERANCE, error=run.error)


def demo_jumper(jumper: FMUInfo, cycles: int = DEMO_CYCLES) -> Demo:
    """The demo with the TMPJumper FMU itself in libcosim, its F_ext driven by the override manipulator."""
    ramp, t_end, u_rest, actuator, ref = _demo_setup(cycles)
    names = ("y1", "y2", "t_landing", "airtime")
    spec = LibcosimSpec(slaves=(("jumper", str(jumper.path), (("u0", u_rest),)),), connections=(),
                        polled=tuple(("jumper", n) for n in names), step=ACTUATOR_STEP, t_end=t_end,
                        poll_every=1, actuator=("jumper", "F_ext", per_step(actuator, ACTUATOR_STEP, t_end)))
    releases = release_times(actuator)
    try:
        t, y1, y2, tland, air = run_libcosim(spec)
    except HarnessError as exc:
        empty = np.empty(0)
        return Demo(jumper.label, ACTUATOR_STEP, ramp, releases, empty, empty, empty, [], *ref,
                    tolerance=JUMPER_DEMO_AIRTIME_TOLERANCE, error=str(exc))
    log = FlightLog()  # TMPJumper's airtime output is the last completed flight's, like TMPMass's
    for k in range(t.size):
        log.update(tland[k], air[k], math.nan)
    flights = log.flights
    return Demo(jumper.label, ACTUATOR_STEP, ramp, releases, t, y1, y2, flights, *ref,
                tolerance=JUMPER_DEMO_AIRTIME_TOLERANCE)


def demo_checks(subject: str, demo: Demo, first_only: bool = False) -> list[Check]:
    """A release jump after every release; the release jumps' airtimes against the reference.

    ``first_only``: compare only the first release jump's airtime. The later ones start from the
    ringing that the previous landing and hops leave in the lightly damped bellow, which a
    co-simulation reproduces only to its coupling error; they are reported, not checked.
    """
    label = f"libcosim demo ({demo.label}, h = {demo.step * 1e3:g} ms)"
    which = "the first release jump" if first_only else "the release jumps"
    names = [f"{label}: releases without a jump", f"{label}: airtime error of {which}"]
    if demo.error:
        return not_measured(subject, GROUP, names, [0, demo.tolerance], demo.error)
    got = release_jumps(demo.flights, demo.releases)
    ref = release_jumps(demo.reference_flights, demo.releases)
    missing = sum(1 for g in got if g is None)
    pairs = list(zip(got, ref))[:1] if first_only else list(zip(got, ref))
    errors = [abs((a[1] - a[0]) - (b[1] - b[0])) for a, b in pairs if a is not None and b is not None]

    def show(js: list) -> str:
        return ", ".join("-" if f is None else f"{f[1] - f[0]:.5f}" for f in js)

    return [
        at_most(subject, GROUP, names[0], missing, 0, "",
                f"{len(demo.releases)} releases at " + ", ".join(f"{r:.3f}" for r in demo.releases) + " s"),
        at_most(subject, GROUP, names[1], max(errors) if errors else math.nan, demo.tolerance, "s",
                f"airtimes {show(got)} s; reference {show(ref)} s"),
    ]
