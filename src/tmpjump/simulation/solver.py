"""The reference solver: the jumper simulated with scipy's ``solve_ivp`` and terminal events.

Numerics only: the vector field is :class:`~tmpjump.model.dynamics.JumperSystem`, the output is a
:class:`Simulation` (every segment between events, with dense output) or, for the paper's
release experiment, a :class:`JumpResult` with the metrics.

Mode switches are located by the integrator's event root-finding (to a few ulps in time):
lift-off when the lift-off indicator falls through zero, landing when y1 falls through zero
(then v1 := 0, a perfectly inelastic contact), and the fold limits theta_M -> 90 deg or 0 deg,
which end the run with :class:`~tmpjump.errors.FoldLimitError`. Local maxima of y1 in flight
are events too, so the clearance is the exact largest maximum, not a sampled one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import OdeSolution, solve_ivp

from tmpjump.model.jumper import Jumper
from tmpjump.model.dynamics import FLIGHT, GROUND, JumperSystem
from tmpjump.errors import FoldLimitError, InvalidParameterError, TMPJumpError
from tmpjump.simulation.history import ForceHistory, as_history

FloatArray = NDArray[np.float64]

MAX_MODE_SWITCHES = 10_000
"""A run with more lift-offs and landings than this is chattering; it stops with an error."""


class NoLiftoffError(TMPJumpError):
    """The jumper never left the ground (or never landed) within the simulated time."""


class SolverError(TMPJumpError):
    """The integrator failed (step size underflow and the like)."""


MIN_RTOL = 1e-13
"""Smallest relative tolerance of the reference solver."""
MIN_ATOL = 1e-20
"""Smallest absolute tolerance, m and m/s (far below any physical resolution)."""


@dataclass(frozen=True)
class SolverOptions:
    """Integrator settings of the reference solver.

    Parameters
    ----------
    rtol, atol : float
        Relative and absolute tolerances of ``solve_ivp`` (atol in m and m/s).
    method : str
        A ``solve_ivp`` method. The default ``LSODA`` was chosen by measurement: at rtol 1e-10 its
        airtime and clearance are within 5e-9 of a rtol 1e-13 run for the presets, where ``DOP853``
        (8th order, fewer but costlier steps) accumulates 1.2e-8 over the linear prototype's many
        in-flight oscillations; both take about a second per jump.
    max_step : float
        Largest step, s.
    max_evaluations : int
        Work bound of one :func:`simulate` call: derivative evaluations before it gives up with a
        SolverError (a release jump of the presets takes 2,000 to 12,000; an extreme design, e.g.
        a 1e300 N/rad crease or g = 1e308 m/s^2, would otherwise run for hours).
    """

    rtol: float = 1e-10
    atol: float = 1e-12
    method: str = "LSODA"
    max_step: float = math.inf
    max_evaluations: int = 100_000

    def __post_init__(self) -> None:
        # Below these the integrator only grinds: rtol under ~100 machine epsilons is clipped by
        # scipy, and a subnormal atol (1e-320) makes the error weight of a zero state infinite.
        for name, low in (("rtol", MIN_RTOL), ("atol", MIN_ATOL)):
            value = getattr(self, name)
            if not (math.isfinite(value) and low <= value < 1):
                raise InvalidParameterError(name, value, f"{low:g} <= {name} < 1")
        if not self.max_step > 0:
            raise InvalidParameterError("max_step", self.max_step, "max_step > 0 s")
        if isinstance(self.max_evaluations, bool) or not isinstance(self.max_evaluations, int) \
                or self.max_evaluations < 1:
            raise InvalidParameterError("max_evaluations", self.max_evaluations, "a positive integer")


@dataclass
class Flight:
    """One flight: lift-off time, landing time (None while airborne), highest y1 so far (m)."""

    t_liftoff: float
    t_landing: float | None = None
    clearance: float = 0.0

    @property
    def airtime(self) -> float | None:
        """Landing minus lift-off time, s (None while airborne)."""
        return None if self.t_landing is None else self.t_landing - self.t_liftoff


@dataclass(frozen=True)
class Segment:
    """A stretch of simulation in one mode, between events or input breakpoints."""

    mode: int
    t: FloatArray
    x: FloatArray  # shape (4, len(t))
    dense: OdeSolution


@dataclass
class Simulation:
    """A simulated history: the segments, the flights, and the final state and mode."""

    system: JumperSystem
    segments: list[Segment] = field(default_factory=list)
    flights: list[Flight] = field(default_factory=list)
    final_state: FloatArray = field(default_factory=lambda: np.zeros(4))
    final_mode: int = GROUND

    def _stack(self, row: int) -> FloatArray:
        return np.concatenate([s.x[row] for s in self.segments]) if self.segments else np.empty(0)

    @property
    def t(self) -> FloatArray:
        """Times of the integrator's steps and of every event, s (an event time appears twice)."""
        return np.concatenate([s.t for s in self.segments]) if self.segments else np.empty(0)

    @property
    def y1(self) -> FloatArray:
        return self._stack(0)

    @property
    def v1(self) -> FloatArray:
        return self._stack(1)

    @property
    def y2(self) -> FloatArray:
        return self._stack(2)

    @property
    def v2(self) -> FloatArray:
        return self._stack(3)

    @property
    def u(self) -> FloatArray:
        """Compression along the trajectory, m."""
        return self.system.jumper.H0 - (self.y2 - self.y1)

    @property
    def phase(self) -> NDArray[np.int_]:
        """Mode at each time: 0 ground, 1 flight."""
        return np.concatenate([np.full(s.t.size, s.mode) for s in self.segments]).astype(int)

    def sample(self, times: ArrayLike) -> tuple[FloatArray, NDArray[np.int_]]:
        """States (4, n) and modes (n) at the given times, from the dense output of each segment.

        At an event time the state after the event is returned.
        """
        ts = np.atleast_1d(np.asarray(times, dtype=float))
        x = np.full((4, ts.size), np.nan)
        mode = np.zeros(ts.size, dtype=int)
        for seg in self.segments:
            inside = (ts >= seg.t[0]) & (ts <= seg.t[-1])
            if np.any(inside):
                x[:, inside] = seg.dense(ts[inside]).reshape(4, -1)
                mode[inside] = seg.mode
                if seg.mode == GROUND:
                    x[0:2, inside] = 0.0
        if np.any(np.isnan(x)):
            raise InvalidParameterError("times", "outside the simulated interval",
                                        f"{self.segments[0].t[0]} s <= t <= {self.segments[-1].t[-1]} s")
        return x, mode


def _event(fun: Callable[[float, FloatArray], float], direction: float, terminal: bool) -> Callable:
    fun.direction = direction  # type: ignore[attr-defined]
    fun.terminal = terminal  # type: ignore[attr-defined]
    return fun


def simulate(
    system: JumperSystem | Jumper,
    F_ext: ForceHistory | float | None = None,
    *,
    t_end: float,
    t_start: float = 0.0,
    initial_state: ArrayLike | None = None,
    initial_mode: int = GROUND,
    stop_after_landings: int | None = None,
    options: SolverOptions = SolverOptions(),
) -> Simulation:
    """Simulate the jumper from ``t_start`` to ``t_end`` under an external force history.

    Parameters
    ----------
    system : JumperSystem or Jumper
        Vector field (jumper and spring law); a Jumper stands for ``JumperSystem(jumper)``, its TMP
        bellow (``JumperSystem.linear_equivalent(jumper)`` is the equivalent linear jumper).
    F_ext : ForceHistory, float or None
        Downward force on m2, N; None for none. The integrator restarts at its breakpoints.
    t_end, t_start : float
        Time interval, s.
    initial_state : array_like, optional
        ``[y1, v1, y2, v2]``; default at rest on the ground at u = u_max (the release).
    initial_mode : int
        ``GROUND`` or ``FLIGHT``. On the ground a non-positive lift-off indicator starts a flight.
    stop_after_landings : int, optional
        Stop at this landing (1 for a single jump).
    options : SolverOptions
        Tolerances and method.

    Raises
    ------
    FoldLimitError
        If theta_M reaches 90 deg or 0 deg.
    SolverError
        If the integrator fails or the contact chatters.

    Examples
    --------
    A free run of the paper's nonlinear prototype: the release jump, then smaller hops.

    >>> from tmpjump import preset_jumper, simulate
    >>> run = simulate(preset_jumper("nonlinear"), t_end=1.0)
    >>> [(round(f.t_liftoff, 4), round(f.t_landing, 4)) for f in run.flights if f.t_landing is not None]
    [(0.0317, 0.6085), (0.6576, 0.9426), (0.9426, 0.9553)]
    """
    if isinstance(system, Jumper):
        system = JumperSystem(system)
    elif not isinstance(system, JumperSystem):
        raise InvalidParameterError("system", type(system).__name__, "a Jumper or a JumperSystem")
    if not (math.isfinite(t_start) and math.isfinite(t_end) and t_end > t_start):
        raise InvalidParameterError("t_end", t_end, f"a finite time > t_start = {t_start} s")
    history = as_history(F_ext)
    x = system.release_state() if initial_state is None else np.array(initial_state, dtype=float)
    if x.shape != (4,) or not np.all(np.isfinite(x)):
        raise InvalidParameterError("initial_state", initial_state, "four finite numbers [y1, v1, y2, v2]")
    sim = Simulation(system)
    mode = initial_mode
    if mode == FLIGHT:
        sim.flights.append(Flight(t_start, None, float(x[0])))
    elif system.liftoff_indicator(x) <= 0.0:
        mode = _take_off(sim, t_start, x)

    stops = sorted({b for b in history.breakpoints if t_start < b < t_end} | {t_end})
    t, switches, landings = t_start, 0, 0
    law = system.law
    # (event, name of the limit it watches): the model ends at either fold limit.
    fold_limits: list[tuple[Callable, str]] = []
    if math.isfinite(law.u_lower):
        fold_limits.append((_event(lambda _t, y: float(system.compression(y) - law.u_lower), -1.0, True),
                            "full stretch (theta_M = 90 deg)"))
    if math.isfinite(law.u_upper):
        fold_limits.append((_event(lambda _t, y: float(law.u_upper - system.compression(y)), -1.0, True),
                            "fully folded (theta_M = 0 deg)"))
    fold_events = [e for e, _ in fold_limits]
    n_fold = len(fold_events)
    liftoff = _event(lambda _t, y: float(system.liftoff_indicator(y)), -1.0, True)
    landing = _event(lambda _t, y: y[0], -1.0, True)
    apex = _event(lambda _t, y: y[1], -1.0, False)

    evaluations = [0]

    def derivatives(tt: float, y: FloatArray, seg_mode: int) -> FloatArray:
        evaluations[0] += 1
        if evaluations[0] > options.max_evaluations:
            raise SolverError(f"the integrator used up its {options.max_evaluations} derivative evaluations by "
                              f"t = {tt:.6g} s (of {t_end:.6g} s): the design is too stiff or too fast to integrate")
        return system.derivatives(y, seg_mode, history(tt))

    while t < t_end:
        t_stop = next(s for s in stops if s > t)
        events = fold_events + ([liftoff] if mode == GROUND else [landing, apex])
        seg_mode = mode
        sol = solve_ivp(lambda tt, y, m=seg_mode: derivatives(tt, y, m), (t, t_stop), x,
                        method=options.method, rtol=options.rtol, atol=options.atol,
                        max_step=options.max_step, events=events, dense_output=True)
        if sol.status < 0:
            raise SolverError(f"integrator failed at t = {sol.t[-1]:.6g} s: {sol.message}")
        sim.segments.append(Segment(mode, sol.t, sol.y, sol.sol))
        if mode == FLIGHT:
            flight = sim.flights[-1]
            apexes = [float(y[0]) for y in sol.y_events[n_fold + 1]]
            # A segment without an apex (cut by t_end or an input breakpoint) still contributes its
            # highest point, so that an unfinished flight reports its clearance so far.
            flight.clearance = max([flight.clearance, *(apexes or [float(np.max(sol.y[0]))])])
        t, x = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status != 1:
            continue
        for i, (_, limit) in enumerate(fold_limits):
            if len(sol.t_events[i]):
                raise FoldLimitError(t, limit, float(system.compression(x)))
        switches += 1
        if switches > MAX_MODE_SWITCHES:
            raise SolverError(f"more than {MAX_MODE_SWITCHES} lift-offs and landings by t = {t:.6g} s "
                              "(the contact chatters)")
        if mode == GROUND:
            mode = _take_off(sim, t, x)
            continue
        sim.flights[-1].t_landing = t
        landings += 1
        x[0], x[1] = 0.0, 0.0  # perfectly inelastic landing of m1
        mode = GROUND
        if stop_after_landings is not None and landings >= stop_after_landings:
            break
        if system.liftoff_indicator(x) <= 0.0:
            mode = _take_off(sim, t, x)
    sim.final_state, sim.final_mode = x, mode
    return sim


def _take_off(sim: Simulation, t: float, x: FloatArray) -> int:
    """Start a flight at time t from the ground: m1 at rest on the ground."""
    x[0], x[1] = 0.0, 0.0
    sim.flights.append(Flight(t, None, 0.0))
    return FLIGHT


@dataclass(frozen=True)
class JumpResult:
    """The release jump of MODEL.md: metrics and the simulated history.

    Attributes
    ----------
    airtime : float
        Landing minus lift-off time, s.
    clearance : float
        Largest local maximum of y1 in flight, m.
    t_liftoff, t_landing : float
        Event times, s.
    F_max : float
        Spring force at the release compression, N.
    stored_energy : float
        Spring energy at the release compression, J.
    R_n : float
        Nonlinearity ratio (1 for the linear spring).
    k_eq : float
        Equivalent linear stiffness, N/m.
    C : float
        Damping coefficient, N s/m.
    H0 : float
        Resting height, m.
    simulation : Simulation
        Trajectories (t, y1, v1, y2, v2, u, phase) and dense output.
    """

    airtime: float
    clearance: float
    t_liftoff: float
    t_landing: float
    F_max: float
    stored_energy: float
    R_n: float
    k_eq: float
    C: float
    H0: float
    law: str
    simulation: Simulation

    # Trajectories, for convenience.
    @property
    def t(self) -> FloatArray:
        return self.simulation.t

    @property
    def y1(self) -> FloatArray:
        return self.simulation.y1

    @property
    def v1(self) -> FloatArray:
        return self.simulation.v1

    @property
    def y2(self) -> FloatArray:
        return self.simulation.y2

    @property
    def v2(self) -> FloatArray:
        return self.simulation.v2

    @property
    def u(self) -> FloatArray:
        return self.simulation.u

    @property
    def phase(self) -> NDArray[np.int_]:
        return self.simulation.phase

    def metrics(self) -> dict[str, float]:
        """The scalar results, SI, keys with units (as printed by ``tmpjump jump --json``)."""
        return {
            "airtime_s": self.airtime,
            "clearance_m": self.clearance,
            "t_liftoff_s": self.t_liftoff,
            "t_landing_s": self.t_landing,
            "F_max_N": self.F_max,
            "stored_energy_J": self.stored_energy,
            "R_n": self.R_n,
            "k_eq_N_per_m": self.k_eq,
            "C_Ns_per_m": self.C,
            "H0_m": self.H0,
        }


def release_jump(
    jumper: Jumper,
    *,
    linear: bool = False,
    t_end: float = 10.0,
    options: SolverOptions = SolverOptions(),
) -> JumpResult:
    """The paper's release experiment: from rest at u = u_max, F_ext = 0, until the first landing.

    Parameters
    ----------
    jumper : Jumper
        The experiment.
    linear : bool
        Simulate the equivalent linear jumper (F = k_eq u, same masses and C) instead.
    t_end : float
        Give up if no landing happened by this time, s.
    options : SolverOptions
        Integrator settings.

    Raises
    ------
    NoLiftoffError
        If the jumper does not lift off and land within ``t_end``.
    FoldLimitError
        If a fold limit is reached.

    Examples
    --------
    >>> from tmpjump import preset_jumper, release_jump
    >>> result = release_jump(preset_jumper("nonlinear"))
    >>> round(result.airtime, 4), round(result.clearance * 1e3, 1)   # s, mm
    (0.5768, 416.3)
    >>> round(release_jump(preset_jumper("nonlinear"), linear=True).airtime, 4)
    0.5151
    """
    system = JumperSystem.linear_equivalent(jumper) if linear else JumperSystem(jumper)
    sim = simulate(system, None, t_end=t_end, stop_after_landings=1, options=options)
    if not sim.flights:
        raise NoLiftoffError(
            f"no lift-off within {t_end} s: the bellow's pull never exceeded the lower mass's weight "
            f"m1 g = {jumper.m1 * jumper.g:.6g} N (compress more, or lighten m1)")
    flight = sim.flights[0]
    if flight.t_landing is None:
        raise NoLiftoffError(f"lifted off at {flight.t_liftoff:.6g} s but did not land within {t_end} s")
    u_max = jumper.u_max
    return JumpResult(
        airtime=flight.t_landing - flight.t_liftoff,
        clearance=flight.clearance,
        t_liftoff=flight.t_liftoff,
        t_landing=flight.t_landing,
        F_max=float(system.law.force(u_max)),
        stored_energy=float(system.law.energy(u_max)),
        R_n=float(system.law.energy(u_max) / (0.5 * system.law.force(u_max) * u_max)),
        k_eq=jumper.k_eq,
        C=jumper.C,
        H0=jumper.H0,
        law=system.law.name,
        simulation=sim,
    )
