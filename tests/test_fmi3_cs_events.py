"""FMI 3 Co-Simulation of TMPJumper with event mode, early return and intermediate updates.

A master driven call by call through fmpy's low-level FMI 3 API at 50 ms communication steps:

- with ``eventModeUsed`` and ``earlyReturnAllowed`` doStep returns at lift-off, at every apex of
  the lower mass and at landing with ``eventHandlingNeeded``; the times are those of the
  independent oracle (tests/oracle_model.py, DOP853 at rtol 1e-12) within 1e-9 s, the outputs at
  the early return are the oracle's state just before the event, and after
  fmi3UpdateDiscreteStates the state just after it (landing: v1 := 0);
- a master that reacts to lift-off by setting F_ext gets the trajectory of Model Exchange with
  the same reaction (the harness's ME master, an independent integrator of the ME equations);
- with only an intermediate-update callback the master is called at the same events and can
  ask for an early return; without either, doStep behaves as without event mode (bit for bit the
  FMI 2 Co-Simulation results);
- misuse (event mode calls without eventModeUsed, a doStep past a pending event, eventModeUsed
  for the spring-damper, which has no events) is refused with a message.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

import oracle_model as oracle

H = 0.05          # s: the communication step of the issue
T_END = 0.7       # s: past the first landing (0.608 s) and the next lift-off
EVENT_TIME_TOL = 1e-9  # s, the bound the FMUs promise on the event times

STATE = ("y1", "v1", "y2", "v2")


@dataclass
class Event:
    """One early return of doStep and what the master saw before and after the event update."""

    t: float
    pre: dict[str, float]
    post: dict[str, float]
    jumps: int
    airborne: bool


@dataclass
class Run:
    events: list[Event] = field(default_factory=list)
    times: list[float] = field(default_factory=list)       # every communication point reached
    samples: dict[float, dict[str, float]] = field(default_factory=dict)  # at the regular points
    callbacks: list[tuple[float, dict[str, float]]] = field(default_factory=list)


class Master:
    """An FMI 3 CS instance of TMPJumper through fmpy's FMU3Slave."""

    def __init__(self, fmu: Path, unzipped: str, required: tuple[str, ...] = (), **instantiate: object) -> None:
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        if required:
            instantiate["requiredIntermediateVariables"] = [self.vr[n] for n in required]
        self.slave = FMU3Slave(guid=self.md.guid, unzipDirectory=unzipped,
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="jumper")
        self.messages: list[str] = []

        def log(env, status, category, message):  # noqa: ANN001 - ctypes callback
            self.messages.append(message.decode())

        self.slave.instantiate(logMessage=log, **instantiate)

    def values(self, names=STATE) -> dict[str, float]:
        return dict(zip(names, self.slave.getFloat64([self.vr[n] for n in names])))

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


def run_cs(fmu: Path, unzipped: str, *, event_mode: bool, early_return: bool, react_F_ext: float | None = None,
           intermediate: bool = False, request_early_return_at_liftoff: bool = False,
           h: float = H, t_end: float = T_END, tolerance: float | None = None) -> Run:
    """Run the release jump at communication step h; optionally set F_ext at the first lift-off."""
    run = Run()
    box: dict[str, Master] = {}

    def callback(env, t, set_requested, get_allowed, finished, can_return_early, requested, return_time):  # noqa: ANN001
        assert get_allowed and finished and not set_requested
        run.callbacks.append((t, box["m"].values(STATE + ("t_liftoff",))))
        if request_early_return_at_liftoff and can_return_early and len(run.callbacks) == 1:
            requested[0] = True
            return_time[0] = t

    m = Master(fmu, unzipped, required=STATE + ("t_liftoff",) if intermediate else (), eventModeUsed=event_mode,
               earlyReturnAllowed=early_return, intermediateUpdate=callback if intermediate else None)
    box["m"] = m
    s = m.slave
    s.enterInitializationMode(startTime=0.0, tolerance=tolerance)
    s.exitInitializationMode()
    if event_mode:
        s.updateDiscreteStates()
        s.enterStepMode()
    t, k = 0.0, 0
    reacted = False
    while t < t_end - 1e-12:
        target = min((k + 1) * h, t_end)
        event, terminate, early, last = s.doStep(t, target - t)
        assert not terminate
        t = last
        run.times.append(t)
        if event:
            assert early and t < target
            pre = m.values()
            s.enterEventMode()
            more = s.updateDiscreteStates()[0]
            assert not more
            post = m.values()
            jumps = s.getInt32([m.vr["jumps"]])[0]
            airborne = s.getBoolean([m.vr["airborne"]])[0]
            if react_F_ext is not None and jumps == 1 and airborne and not reacted:
                s.setFloat64([m.vr["F_ext"]], [react_F_ext])
                reacted = True
            run.events.append(Event(t, pre, post, jumps, airborne))
            s.enterStepMode()
        elif early:
            pass  # the master's own early-return request
        else:
            assert t == target, "a completed step ends exactly at the communication point"
            k += 1
            run.samples[round(t, 9)] = m.values()
    m.close()
    return run


@pytest.fixture(scope="module")
def jumper3(native_fmus, tmp_path_factory) -> tuple[Path, str]:
    fmu = native_fmus["fmi3/TMPJumper"]
    return fmu, extract(str(fmu), str(tmp_path_factory.mktemp("fmi3-jumper")))


@pytest.fixture(scope="module")
def reference() -> dict:
    """The oracle's release jump of the nonlinear prototype, with its event states."""
    r = oracle.jump(oracle.PRESETS["nonlinear"], return_solution=True)
    ground, flight = r["solution"]
    return {"t_liftoff": r["t_liftoff"], "t_landing": r["t_landing"], "liftoff_state": ground.y_events[0][0],
            "landing_state": flight.y_events[0][0], "apex_times": list(flight.t_events[1]),
            "apex_states": list(flight.y_events[1]), "clearance": r["clearance"]}


@pytest.fixture(scope="module")
def event_run(jumper3) -> Run:
    return run_cs(*jumper3, event_mode=True, early_return=True)


def test_model_description_declares_the_capabilities(jumper3) -> None:
    md = read_model_description(str(jumper3[0]))
    cs = md.coSimulation
    assert cs.hasEventMode and cs.mightReturnEarlyFromDoStep and cs.providesIntermediateUpdate
    assert cs.canReturnEarlyAfterIntermediateUpdate
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    with zipfile.ZipFile(jumper3[0]) as archive:   # fmpy does not read intermediateUpdate
        root = ET.fromstring(archive.read("modelDescription.xml"))
    marked = {e.get("name") for e in root.find("ModelVariables") if e.get("intermediateUpdate") == "true"}
    assert marked == outputs


def test_event_mode_returns_at_liftoff_apexes_and_landing(event_run, reference) -> None:
    times = [e.t for e in event_run.events]
    lift, land = reference["t_liftoff"], reference["t_landing"]
    expected = [lift] + reference["apex_times"] + [land]
    # the next lift-off after the landing (the jumper bounces) comes after these
    assert len(times) >= len(expected)
    assert np.max(np.abs(np.array(times[:len(expected)]) - expected)) < EVENT_TIME_TOL
    # lift-off: at rest on the ground before, flying after; then the first jump is counted
    first = event_run.events[0]
    assert first.jumps == 1 and first.airborne
    # every other step ended on the 50 ms grid
    event_times = set(times)
    assert all(abs(t / H - round(t / H)) < 1e-9 for t in event_run.times if t not in event_times)


def test_outputs_at_the_early_return_are_the_reference_state(event_run, reference) -> None:
    lift = event_run.events[0]
    y2_ref, v2_ref = reference["liftoff_state"]
    assert lift.pre["y1"] == 0.0 and lift.pre["v1"] == 0.0
    assert lift.pre["y2"] == pytest.approx(y2_ref, abs=1e-9)
    assert lift.pre["v2"] == pytest.approx(v2_ref, abs=1e-8)
    n_apex = len(reference["apex_times"])
    for event, ref in zip(event_run.events[1:1 + n_apex], reference["apex_states"]):
        for name, value in zip(STATE, ref):
            # tolerances: 1e-9 m / 1e-8 m/s, the accuracy of the FMU's rtol 1e-10 engine on O(1) states
            assert event.pre[name] == pytest.approx(value, abs=1e-9 if name[0] == "y" else 1e-8), name
    landing = event_run.events[1 + n_apex]
    y1, v1, y2, v2 = reference["landing_state"]
    assert abs(landing.pre["y1"]) < 1e-12
    assert landing.pre["v1"] == pytest.approx(v1, abs=1e-8)   # the impact velocity, seen before the update
    assert landing.pre["y2"] == pytest.approx(y2, abs=1e-9)
    assert landing.pre["v2"] == pytest.approx(v2, abs=1e-8)
    # the event update (fmi3UpdateDiscreteStates): perfectly inelastic landing
    assert landing.post["v1"] == 0.0 and landing.post["y1"] == 0.0 and landing.post["v2"] == landing.pre["v2"]


def test_without_event_mode_the_steps_are_unchanged(jumper3, native_fmus, tmp_path) -> None:
    """eventModeUsed = false (with or without earlyReturnAllowed): no early return, and the same
    numbers as FMI 2 Co-Simulation (the same engine), bit for bit."""
    from fmpy.fmi2 import FMU2Slave

    plain = run_cs(*jumper3, event_mode=False, early_return=False)
    allowed = run_cs(*jumper3, event_mode=False, early_return=True)
    grid = [round((k + 1) * H, 9) for k in range(int(round(T_END / H)))]
    assert not plain.events and not allowed.events
    assert list(plain.samples) == grid and plain.samples == allowed.samples

    fmu2 = native_fmus["fmi2/TMPJumper"]
    md = read_model_description(str(fmu2))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu2), str(tmp_path)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="fmi2")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    t = 0.0
    for k, point in enumerate(grid):
        target = min((k + 1) * H, T_END)   # the same arithmetic as run_cs
        s.doStep(t, target - t)
        t = target
        assert dict(zip(STATE, s.getReal([vr[n] for n in STATE]))) == plain.samples[point]
    s.terminate()
    s.freeInstance()


def test_intermediate_update_at_the_events(jumper3, event_run) -> None:
    run = run_cs(*jumper3, event_mode=False, early_return=True, intermediate=True)
    assert [t for t, _ in run.callbacks] == [e.t for e in event_run.events]
    # the FMU handled the events itself: the callback sees the state after the update
    (t_lift, seen), = run.callbacks[:1]
    assert seen["t_liftoff"] == t_lift and seen["y1"] == 1e-12
    # and the steps still end on the grid, with the event-mode run's values there
    for t, values in run.samples.items():
        if t in event_run.samples:
            for name in STATE:
                assert values[name] == pytest.approx(event_run.samples[t][name], abs=1e-9)


def test_early_return_requested_in_the_intermediate_update(jumper3, reference) -> None:
    run = run_cs(*jumper3, event_mode=False, early_return=True, intermediate=True,
                 request_early_return_at_liftoff=True, t_end=0.1)
    assert abs(run.times[0] - reference["t_liftoff"]) < EVENT_TIME_TOL
    assert run.times[1:3] == [0.05, 0.1]


def test_a_master_reacting_to_liftoff_gets_the_model_exchange_trajectory(jumper3, event_run, native_fmus) -> None:
    """At lift-off the master pushes the upper mass down with 0.2 N (F_ext); Model Exchange with
    the same reaction at the same instant (the harness's ME master: DOP853 at rtol 1e-11 on the
    FMU's ME equations and event indicators) gives the same states on the 50 ms grid."""
    from tmpjump.harness.fmus import inspect_fmu
    from tmpjump.harness.me_driver import simulate_me

    F = 0.2
    # the master's tolerance 1e-12 (the engine's default is 1e-10): the comparison below is at 1e-9
    reacting = run_cs(*jumper3, event_mode=True, early_return=True, react_F_ext=F, tolerance=1e-12)
    t_lift = reacting.events[0].t
    info = inspect_fmu(native_fmus["fmi3/TMPJumper"])
    try:
        # t_end on the ME master's grid (k H): its last sample then falls on t_end
        me = simulate_me(info, {}, lambda t: F if t >= t_lift else 0.0, round(T_END / H) * H, H, STATE,
                         breakpoints=[t_lift])
    finally:
        info.cleanup()
    landing_cs = next(e.t for e in reacting.events if e.pre["v1"] < 0 and not e.airborne)
    landing_free = next(e.t for e in event_run.events if e.pre["v1"] < 0 and not e.airborne)
    assert landing_free - landing_cs > 1e-3, "the reaction must change the jump for this test to mean anything"
    for k, t in enumerate(me[0][1:], start=1):
        cs = reacting.samples[round(t, 9)]
        for i, name in enumerate(STATE, start=1):
            # Two integrators (rtol 1e-12 here, 1e-11 in the ME master) that locate the events
            # independently: their event times differ by ~1e-11 s, which accelerations of up to
            # ~300 m/s^2 at lift-off and v1 := 0 at landing turn into ~1e-8 m/s (measured: 1.3e-9 m,
            # 4.5e-8 m/s at worst). The reaction itself moves the states by millimetres.
            assert cs[name] == pytest.approx(me[i][k], abs=5e-9 if name[0] == "y" else 1e-7), (t, name)


def test_event_mode_misuse_is_refused(jumper3, native_fmus, tmp_path) -> None:
    fmu, unzipped = jumper3
    plain = Master(fmu, unzipped)
    plain.slave.enterInitializationMode(startTime=0.0)
    plain.slave.exitInitializationMode()
    with pytest.raises(Exception):
        plain.slave.enterEventMode()
    assert any("eventModeUsed = false" in m for m in plain.messages)
    plain.close()

    m = Master(fmu, unzipped, eventModeUsed=True, earlyReturnAllowed=True)
    m.slave.enterInitializationMode(startTime=0.0)
    m.slave.exitInitializationMode()
    m.slave.enterStepMode()
    event, _, early, t = m.slave.doStep(0.0, H)
    assert event and early
    with pytest.raises(Exception):
        m.slave.doStep(t, H)
    assert any("needs handling first" in msg for msg in m.messages)
    m.slave.enterEventMode()
    with pytest.raises(Exception):
        m.slave.enterStepMode()          # the update is still due
    m.slave.updateDiscreteStates()
    m.slave.enterStepMode()
    assert m.slave.doStep(t, H)[3] > t
    m.close()

    spring = native_fmus["fmi3/TMPSpringDamper"]
    with pytest.raises(Exception, match="Failed to instantiate"):
        Master(spring, extract(str(spring), str(tmp_path)), eventModeUsed=True)


# ---- the same from a C master (no Python in the loop) ---------------------------------------------

HOST_SOURCE = Path(__file__).parent / "c_host" / "cs_events_host.c"


@pytest.fixture(scope="module")
def c_host(tmp_path_factory) -> Path:
    import os
    import shutil
    import subprocess

    import fmpy

    compiler = os.environ.get("CC", "gcc")
    if shutil.which(compiler) is None:
        pytest.fail("the C host test needs gcc")
    program = tmp_path_factory.mktemp("cs-events-host") / "cs_events_host"
    subprocess.run([compiler, "-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror",
                    f"-I{Path(fmpy.__file__).parent / 'c-code'}", "-o", str(program), str(HOST_SOURCE), "-ldl", "-lm"],
                   check=True)
    return program


def _host(program: Path, unzipped: str, *args: str) -> dict[str, float]:
    import subprocess

    result = subprocess.run([str(program), unzipped, *args], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    return {key: float(value) for key, value in (item.split("=") for item in result.stdout.split())}


def test_c_master_sees_the_events_at_their_times(c_host, jumper3, reference, event_run) -> None:
    out = _host(c_host, jumper3[1], "0.05")
    assert abs(out["t_liftoff"] - reference["t_liftoff"]) < EVENT_TIME_TOL
    assert abs(out["t_landing"] - reference["t_landing"]) < EVENT_TIME_TOL
    assert out["v1_impact"] == pytest.approx(reference["landing_state"][1], abs=1e-8)
    assert out["events"] == len(event_run.events) == out["callbacks"]
    final = event_run.samples[round(T_END, 9)]
    assert [out[n] for n in STATE] == [final[n] for n in STATE]  # the same calls as fmpy's: the same bits


def test_c_master_reacting_to_liftoff(c_host, jumper3) -> None:
    """The C master's reaction (F_ext = 0.2 N at lift-off) lands where the fmpy master's does."""
    reacting = run_cs(*jumper3, event_mode=True, early_return=True, react_F_ext=0.2)
    out = _host(c_host, jumper3[1], "0.05", "0.2")
    landing = next(e.t for e in reacting.events if e.pre["v1"] < 0 and not e.airborne)
    assert out["t_landing"] == landing
    final = reacting.samples[round(T_END, 9)]
    assert [out[n] for n in STATE] == [final[n] for n in STATE]


def test_fmpy_simulate_fmu_in_event_mode(jumper3, reference) -> None:
    """fmpy's own CS master with use_event_mode records a row before and after each event."""
    from fmpy import simulate_fmu

    result = simulate_fmu(str(jumper3[0]), fmi_type="CoSimulation", stop_time=T_END, output_interval=H,
                          use_event_mode=True, early_return_allowed=True, output=["y1", "airborne"])
    lift = result[(result["airborne"]) & (result["y1"] > 0)][0]
    assert abs(lift["time"] - reference["t_liftoff"]) < EVENT_TIME_TOL
    before = result[result["time"] == lift["time"]]
    assert list(before["airborne"]) == [False, True]


# ---- every (eventModeUsed, earlyReturnAllowed) combination against the plain run ---------------------

@dataclass
class FlagRun:
    """What a master saw of the FMI 3 CS flags, call by call."""

    steps: list[tuple[bool, bool, bool, float, float]] = field(default_factory=list)  # event, terminate, early, last, target
    samples: dict[float, dict[str, float]] = field(default_factory=dict)  # at the 50 ms points reached
    can_return_early: list[bool] = field(default_factory=list)  # the callback's canReturnEarly, call by call
    event_times: list[float] = field(default_factory=list)


def run_flags(fmu: Path, unzipped: str, *, event_mode: bool, early_return: bool, intermediate: bool = False,
              ask_early_return: bool = False) -> FlagRun:
    """The release jump at 50 ms steps, recording every doStep's flags; events handled as they come.

    ``ask_early_return``: the intermediate-update callback asks for an early return at every call
    (at its own time), which the FMU must ignore unless the master allowed early returns."""
    run = FlagRun()

    def callback(env, t, set_requested, get_allowed, finished, can_return_early, requested, return_time):  # noqa: ANN001
        run.can_return_early.append(bool(can_return_early))
        if ask_early_return:
            requested[0] = True
            return_time[0] = t

    m = Master(fmu, unzipped, required=STATE if intermediate else (), eventModeUsed=event_mode,
               earlyReturnAllowed=early_return, intermediateUpdate=callback if intermediate else None)
    s = m.slave
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    if event_mode:
        s.updateDiscreteStates()
        s.enterStepMode()
    t, k = 0.0, 0
    while t < T_END - 1e-12 and len(run.steps) < 200:
        target = min((k + 1) * H, T_END)   # the same arithmetic as run_cs
        event, terminate, early, last = s.doStep(t, target - t)
        run.steps.append((bool(event), bool(terminate), bool(early), last, target))
        t = last
        if event:
            run.event_times.append(t)
            s.enterEventMode()
            s.updateDiscreteStates()
            s.enterStepMode()
        if t == target:
            k += 1
            run.samples[round(t, 9)] = m.values()
    m.close()
    return run


GRID = [round((k + 1) * H, 9) for k in range(int(round(T_END / H)))]


@pytest.fixture(scope="module")
def plain_run(jumper3) -> FlagRun:
    """No event mode, no early return, no callback: the plain Co-Simulation run."""
    return run_flags(*jumper3, event_mode=False, early_return=False)


def assert_same_trajectory(run: FlagRun, plain: FlagRun) -> None:
    for t in GRID:
        for name in STATE:
            assert run.samples[t][name] == pytest.approx(plain.samples[t][name],
                                                         abs=1e-9 if name[0] == "y" else 1e-8), (t, name)


def test_the_plain_run_steps_on_the_grid(plain_run, reference) -> None:
    assert list(plain_run.samples) == GRID
    assert all(not event and not terminate and not early and last == target
               for event, terminate, early, last, target in plain_run.steps)
    assert T_END > reference["t_landing"]  # the run crosses lift-off, the apexes and the landing


@pytest.mark.parametrize("event_mode, early_return, intermediate, ask",
                         [(False, True, False, False), (True, False, False, False),
                          (False, False, True, True), (True, False, True, True)],
                         ids=["F-T", "T-F", "F-F+callback-asking", "T-F+callback-asking"])
def test_without_event_mode_in_force_the_run_is_the_plain_one(jumper3, plain_run, event_mode, early_return,
                                                                intermediate, ask) -> None:
    """Event mode is in force only with eventModeUsed *and* earlyReturnAllowed. Otherwise the FMU
    handles every event inside doStep: no earlyReturn (never where it is not allowed, even when the
    callback asks for one), no eventHandlingNeeded, and the outputs bit for bit those of the plain run."""
    run = run_flags(*jumper3, event_mode=event_mode, early_return=early_return, intermediate=intermediate,
                    ask_early_return=ask)
    assert all(not early for _, _, early, _, _ in run.steps), "earlyReturn without earlyReturnAllowed" \
        if not early_return else "earlyReturn without a reason"
    assert all(not event for event, _, _, _, _ in run.steps), "eventHandlingNeeded outside event mode"
    assert [last for _, _, _, last, _ in run.steps] == [target for *_, target in run.steps]
    assert list(run.samples) == GRID
    if not intermediate:
        assert run.samples == plain_run.samples  # bit for bit, at every communication point
    else:
        # the callback makes the engine stop at each event (to call it there) and restart: the
        # same trajectory, to round-off (1e-9 m / 1e-8 m/s as above)
        assert_same_trajectory(run, plain_run)
        # lift-off, the apexes, the landing and the next lift-off: the callback is called, but may not return early
        assert len(run.can_return_early) >= 4 and not any(run.can_return_early)


def test_event_mode_with_early_return_is_the_plain_run_between_events(jumper3, plain_run, reference) -> None:
    """(T, T): early returns at the events only (with eventHandlingNeeded), and on the grid the
    plain run's trajectory (the event mode restarts the integrator at each event: round-off,
    1e-9 m / 1e-8 m/s as above; the first event comes before the first grid point)."""
    run = run_flags(*jumper3, event_mode=True, early_return=True)
    events = [(last, target) for event, _, early, last, target in run.steps if event]
    assert all(early for event, _, early, _, _ in run.steps if event)
    assert all(last < target for last, target in events)
    assert len(events) >= 2 + len(reference["apex_times"])
    assert abs(run.event_times[0] - reference["t_liftoff"]) < EVENT_TIME_TOL
    assert list(run.samples) == GRID
    assert_same_trajectory(run, plain_run)


def test_a_callback_early_return_needs_earlyreturnallowed(jumper3, plain_run) -> None:
    """(F, T) with a callback that asks at every event: each ask is honoured (an early return at the
    event's time, no eventHandlingNeeded); the grid points still come, on the plain run's trajectory."""
    run = run_flags(*jumper3, event_mode=False, early_return=True, intermediate=True, ask_early_return=True)
    early = [(last, target) for event, _, e, last, target in run.steps if e]
    assert early and all(last < target for last, target in early)
    assert not any(event for event, *_ in run.steps)
    assert run.can_return_early and all(run.can_return_early)
    assert list(run.samples) == GRID
    assert_same_trajectory(run, plain_run)
