"""A small Model Exchange master: an ME FMU integrated by scipy through fmpy's FMI calls.

fmpy's own ME loop (CVode) hands a continuous input to the FMU only at its communication points
and in its root function, i.e. as a staircase on the solver's internal steps. For the
small-signal tests the FMU must see the input signal itself, so this loop sets ``F_ext(t)`` in
every right-hand-side evaluation and integrates with an 8th-order method at tight tolerances.
State events are the FMU's event indicators (a sign change ends a segment; the FMU's event
update follows, as the FMI standard prescribes); the FMU's outputs are read at regular times.
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from tmpjump.harness.fmus import FMUInfo, HarnessError
from tmpjump.harness.instance import Instance, open_instance

RTOL = 1e-11
ATOL = 1e-14  # m and m/s: the states are O(0.1-1); the perturbations under test are O(1e-5)
MAX_EVENTS = 1000


HOLD_OFF = 1e-9
"""s: an event indicator exactly zero after an event is watched again after this time."""
MAX_SEGMENTS = 10_000


def _set_inputs(inst: Instance, names: Sequence[str], values: Any) -> None:
    if len(names):
        inst.set(names, np.atleast_1d(values))


def _indicator(inst: Instance, i: int, direction: float, F_ext: Callable[[float], Any],
               input_names: Sequence[str]) -> Callable[[float, np.ndarray], float]:
    def z(t: float, x: np.ndarray) -> float:
        inst.set_time(t)
        _set_inputs(inst, input_names, F_ext(t))
        inst.set_states(x)
        return float(inst.event_indicators()[i])
    z.terminal = True  # type: ignore[attr-defined]
    z.direction = direction  # type: ignore[attr-defined]
    return z


def integrate(inst: Instance, F_ext: Callable[[float], Any], t_end: float, dt: float,
              outputs: Sequence[str], breakpoints: Sequence[float] = (), rtol: float = RTOL,
              atol: float = ATOL, input_names: Sequence[str] = ("F_ext",), t_start: float = 0.0,
              max_evaluations: int | None = None) -> np.ndarray:
    """Integrate an initialised ME instance from t_start to t_end under the input ``F_ext(t)``.

    ``F_ext(t)`` gives the values of the Real inputs ``input_names`` (default: the TMPJumper's
    F_ext; a float for one input); the instance is left at t_end.

    Each segment watches every event indicator for a change of its domain (FMI: z > 0 or
    z <= 0); one that is exactly zero just after an event is watched again after
    :data:`HOLD_OFF`, so that the segment does not end at its own start. The integration also
    restarts at the input's ``breakpoints`` (s), where F_ext is not smooth.

    ``max_evaluations`` bounds the work: more right-hand-side and event-indicator evaluations
    than that raise :class:`HarnessError` (a horizon such as 1e300 s would otherwise run for ever).

    Returns
    -------
    ndarray, shape (1 + len(outputs), n)
        Time and the named outputs at t = t_start, t_start + dt, ... t_end.
    """
    grid = t_start + np.arange(int(round((t_end - t_start) / dt)) + 1) * dt
    out = np.full((1 + len(outputs), grid.size), np.nan)
    out[0] = grid

    def put(t: float, x: np.ndarray) -> None:
        inst.set_time(t)
        _set_inputs(inst, input_names, F_ext(t))
        inst.set_states(x)

    evaluations = [0]

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        evaluations[0] += 1
        if max_evaluations is not None and evaluations[0] > max_evaluations:
            raise HarnessError(f"{inst.info.label}: integrating to t = {t_end:g} s takes more than "
                               f"{max_evaluations:,} evaluations of its equations (stopped at t = {t:.6g} s); "
                               "choose an earlier time")
        put(t, x)
        return inst.derivatives()

    def sample(t_from: float, t_to: float, dense: Any, last: bool) -> None:
        sel = (grid >= t_from) & ((grid <= t_to) if last else (grid < t_to))
        for k in np.flatnonzero(sel):
            put(grid[k], dense(grid[k]))
            out[1:, k] = inst.get_any(outputs)

    def domain(z: float) -> bool:  # FMI: an event is a change between z > 0 and z <= 0
        return z > 0.0

    t, x = t_start, inst.states()
    n_events = 0
    for _ in range(MAX_SEGMENTS):
        put(t, x)
        z0 = inst.event_indicators()
        # An indicator exactly on zero (just switched) cannot be bracketed from t: skip it briefly.
        watched = [i for i in range(z0.size) if z0[i] != 0.0]
        t_stop_max = min([t_end] + [b for b in breakpoints if b > t + 1e-15])
        if len(watched) < z0.size:
            t_stop_max = min(t_stop_max, t + HOLD_OFF)
        events = [_indicator(inst, i, -1.0 if z0[i] > 0 else 1.0, F_ext, input_names) for i in watched]
        sol = solve_ivp(rhs, (t, t_stop_max), x, method="DOP853", rtol=rtol, atol=atol, events=events or None,
                        dense_output=True)
        if sol.status < 0:
            raise HarnessError(f"{inst.info.label}: the ME integration failed at t = {sol.t[-1]:.6g} s: {sol.message}")
        t_stop = float(sol.t[-1])
        finished = sol.status == 0 and t_stop >= t_end
        if sol.status == 1:
            # The root finder may stop a hair before the crossing: step on (along the local
            # interpolant) until the indicator is really in its new domain, as an importer does.
            i = watched[next(k for k, te in enumerate(sol.t_events) if len(te))]
            for k in range(80):
                x_stop = sol.sol(t_stop)
                put(t_stop, x_stop)
                if domain(float(inst.event_indicators()[i])) != domain(float(z0[i])):
                    break
                t_stop += max(abs(t_stop), 1.0) * 2.0 ** k * np.finfo(float).eps
            sample(t, t_stop, sol.sol, last=False)
            put(t_stop, x_stop)  # sampling moved the FMU to the grid points: back to the event
            inst.event_update()
            n_events += 1
            if n_events > MAX_EVENTS:
                raise HarnessError(f"{inst.info.label}: more than {MAX_EVENTS} state events by t = {t_stop:.6g} s")
        else:
            sample(t, t_stop, sol.sol, last=finished)
            if finished:
                return out
            put(t_stop, sol.y[:, -1])
        t, x = t_stop, inst.states()
    raise HarnessError(f"{inst.info.label}: more than {MAX_SEGMENTS} integration segments by t = {t:.6g} s")


def simulate_me(info: FMUInfo, start_values: dict[str, Any], F_ext: Callable[[float], float], t_end: float,
                dt: float, outputs: Sequence[str], breakpoints: Sequence[float] = ()) -> np.ndarray:
    """Instantiate the FMU's ME interface with its default start values plus ``start_values`` and integrate."""
    with open_instance(info, "ME", start_values, apply_defaults=True) as inst:
        return integrate(inst, F_ext, t_end, dt, outputs, breakpoints)
