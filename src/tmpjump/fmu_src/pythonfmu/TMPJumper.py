"""TMPJumper: the two-mass TMP jumping robot as an FMI 2 co-simulation slave (pythonfmu).

A thin wrapper of :mod:`tmpjump`: ``do_step`` runs the reference solver
:func:`tmpjump.simulation.solver.simulate` over ``[t, t + h]`` from the current state and contact mode,
with ``F_ext`` held constant over the step. The solver is adaptive and locates lift-off, apexes
and landing inside the step, so the results do not depend on the communication step size. This class only keeps the flight bookkeeping across steps (the
solver sees one step at a time): ``airborne``, ``airtime`` of the last completed flight,
``clearance`` of the current or last flight, ``t_liftoff``, ``t_landing`` and ``jumps``
(lift-offs so far), and the launch (the first flight: ``launch_airtime``, ``launch_clearance``,
``launch_t_liftoff``, ``launch_t_landing``) and the best flight so far (``best_airtime``,
``best_clearance``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from tmpjump.model.dynamics import FLIGHT, GROUND, JumperSystem
from tmpjump.errors import InvalidParameterError, OutOfRangeError
from tmpjump.model.kinematics import check_reachable
from tmpjump.simulation.solver import SolverOptions, simulate

from tmpjump_slave import TMPSlave, jumper_from_parameters


# The reference tolerances with DOP853 instead of the reference's LSODA: the FMU restarts the
# integrator every communication step, and for such short windows the explicit 8th-order method
# needs no start-up phase. Measured on the presets: 2.5 ms instead of 6.3 ms per 1 ms step, and
# airtime and clearance within 5e-8 of the reference at 1 ms and 10 ms steps with either method.
STEP_SOLVER = SolverOptions(method="DOP853")


@dataclass(frozen=True)
class JumperModel:
    """The validated jumper of the current parameters and its initial state."""

    system: JumperSystem
    initial_state: tuple[float, float, float, float]


@dataclass
class FlightRecord:
    """Flight bookkeeping across communication steps (all SI; zeros before the first event)."""

    airtime: float = 0.0
    clearance: float = 0.0
    t_liftoff: float = 0.0
    t_landing: float = 0.0
    jumps: int = 0
    landings: int = 0
    launch_t_liftoff: float = 0.0
    launch_t_landing: float = 0.0
    launch_airtime: float = 0.0
    launch_clearance: float = 0.0
    best_airtime: float = 0.0  # over the completed flights
    best_clearance: float = 0.0

    def landed(self) -> None:
        """Record the flight that just completed (airtime, clearance, t_landing are its own)."""
        self.landings += 1
        if self.landings == 1:
            self.launch_t_landing, self.launch_airtime = self.t_landing, self.airtime
            self.launch_clearance = self.clearance
        self.best_airtime = max(self.best_airtime, self.airtime)
        self.best_clearance = max(self.best_clearance, self.clearance)


class TMPJumper(TMPSlave):
    """The jumper: input F_ext; outputs the states, forces, contact and flight metrics."""

    MODEL = "TMPJumper"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._x: Optional[np.ndarray] = None
        self._mode = GROUND
        self._record = FlightRecord()

    # -- parameters --------------------------------------------------------------------------
    # u0 is a parameter like any other (start: the nonlinear preset's u_max), as in the native FMUs.
    def _configure(self, values: dict[str, Any]) -> JumperModel:
        system = JumperSystem(jumper_from_parameters(values))
        u0 = values["u0"]
        try:
            check_reachable(system.jumper.design, u0)
        except OutOfRangeError as exc:
            raise InvalidParameterError("u0", u0, f"a compression inside the reachable range ({exc})") from None
        state = system.release_state()
        state[2] = system.jumper.H0 - u0  # at rest on the ground at u = u0
        return JumperModel(system, tuple(float(s) for s in state))

    def _on_initialized(self) -> None:
        self._x = np.array(self._config.initial_state)
        self._mode = GROUND
        self._record = FlightRecord()

    def _current(self) -> tuple[JumperModel, np.ndarray, int]:
        model = self._checked_config()
        if self._x is None:  # before exitInitializationMode: the initial state
            return model, np.array(model.initial_state), GROUND
        return model, self._x, self._mode

    # -- outputs -----------------------------------------------------------------------------
    def _compute(self, name: str) -> Any:
        model, x, mode = self._current()
        system, jumper = model.system, model.system.jumper
        rec = self._record
        values = {
            "H0": lambda: jumper.H0, "k_eq": lambda: jumper.k_eq, "C": lambda: jumper.C,
            "y1": lambda: x[0], "v1": lambda: x[1], "y2": lambda: x[2], "v2": lambda: x[3],
            "u": lambda: system.compression(x),
            "F_spring": lambda: system.spring_force(x),
            "F_damper": lambda: system.damper_force(x),
            "R_ground": lambda: system.ground_reaction(x) if mode == GROUND else 0.0,
            "airborne": lambda: mode == FLIGHT,
            "airtime": lambda: rec.airtime, "clearance": lambda: rec.clearance,
            "t_liftoff": lambda: rec.t_liftoff, "t_landing": lambda: rec.t_landing,
            "jumps": lambda: rec.jumps,
            # during the first flight the launch is the current flight; the best counts it too
            "launch_t_liftoff": lambda: rec.launch_t_liftoff, "launch_t_landing": lambda: rec.launch_t_landing,
            "launch_airtime": lambda: rec.launch_airtime,
            "launch_clearance": lambda: rec.clearance if mode == FLIGHT and rec.landings == 0 else rec.launch_clearance,
            "best_airtime": lambda: rec.best_airtime,
            "best_clearance": lambda: max(rec.best_clearance, rec.clearance) if mode == FLIGHT else rec.best_clearance,
        }
        return values[name]()

    # -- stepping ----------------------------------------------------------------------------
    def _step(self, model: JumperModel, t: float, h: float) -> None:
        assert self._x is not None
        mode_before = self._mode
        sim = simulate(model.system, float(self._values["F_ext"]), t_start=t, t_end=t + h,
                       initial_state=self._x, initial_mode=self._mode, options=STEP_SOLVER)
        # Only a completed step changes anything: a solver error above leaves the state as it was.
        rec = self._record
        for i, flight in enumerate(sim.flights):
            if i == 0 and mode_before == FLIGHT:  # the flight in progress at t goes on
                rec.clearance = max(rec.clearance, flight.clearance)
            else:
                rec.t_liftoff, rec.clearance = flight.t_liftoff, flight.clearance
                rec.jumps += 1
                if rec.jumps == 1:
                    rec.launch_t_liftoff = flight.t_liftoff
            if flight.t_landing is not None:
                rec.t_landing = flight.t_landing
                rec.airtime = flight.t_landing - rec.t_liftoff
                rec.landed()
        self._x = np.array(sim.final_state, dtype=float)
        self._mode = int(sim.final_mode)

    # -- FMU state -----------------------------------------------------------------------------
    def _dynamic_state(self) -> dict[str, Any]:
        return {
            "x": None if self._x is None else [float(v) for v in self._x],
            "mode": int(self._mode),
            "record": dict(vars(self._record)),
        }

    def _restore_dynamic_state(self, dynamic: dict[str, Any]) -> None:
        self._x = None if dynamic["x"] is None else np.array(dynamic["x"], dtype=float)
        self._mode = int(dynamic["mode"])
        self._record = FlightRecord(**dynamic["record"])

    def _input_problem(self, name: str, value: Any) -> Optional[str]:
        problem = super()._input_problem(name, value)
        return f"{problem} (an external force in N)" if problem else None
