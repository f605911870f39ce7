"""External force histories F_ext(t) acting downward on the upper mass (N).

A history is a callable ``F_ext(t) -> float`` with a tuple of ``breakpoints``: the times where
it is not smooth (a ramp's corners, a release). The reference solver restarts its integrator
at every breakpoint so that a kink or a jump in the input never degrades the accuracy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, Sequence

import numpy as np

from tmpjump.errors import InvalidParameterError


class ForceHistory(Protocol):
    """F_ext(t), N downward on m2, with the times where it is not smooth."""

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Times where F_ext(t) or its slope jumps, s (the solver stops there)."""

    def __call__(self, t: float) -> float:
        """External force at time t (s), N."""


@dataclass(frozen=True)
class ConstantForce:
    """F_ext(t) = value for all t."""

    value: float = 0.0
    breakpoints: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not math.isfinite(self.value):
            raise InvalidParameterError("F_ext", self.value, "a finite force in N")

    def __call__(self, t: float) -> float:
        return self.value


@dataclass(frozen=True)
class PiecewiseLinearForce:
    """F_ext interpolated linearly in a table (times s, strictly increasing; values N).

    Before the first time the first value holds, after the last time the last value. Two equal
    consecutive times are not allowed; a step is written as two times 1 ns apart or, better, as
    a :class:`StepSequence`.
    """

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=float)
        v = np.asarray(self.values, dtype=float)
        if t.ndim != 1 or t.size == 0 or t.shape != v.shape:
            raise InvalidParameterError("F_ext table", f"{t.size} times, {v.size} values",
                                        "equally many times and values, at least one")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise InvalidParameterError("F_ext table", "NaN or inf", "finite times and forces")
        if np.any(np.diff(t) <= 0):
            raise InvalidParameterError("F_ext table times", list(t), "strictly increasing times")

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return tuple(float(x) for x in self.times)

    def __call__(self, t: float) -> float:
        return float(np.interp(t, self.times, self.values))


@dataclass(frozen=True)
class StepSequence:
    """F_ext holding ``values[i]`` from ``times[i]`` until ``times[i+1]`` (zero before times[0])."""

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        PiecewiseLinearForce(self.times, self.values)  # the same checks on the table

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return tuple(float(x) for x in self.times)

    def __call__(self, t: float) -> float:
        i = int(np.searchsorted(self.times, t, side="right")) - 1
        return 0.0 if i < 0 else float(self.values[i])


def compress_release_cycles(
    force: float, *, ramp: float, hold: float, rest: float, cycles: int, start: float = 0.0
) -> PiecewiseLinearForce:
    """A repeated actuator history: ramp up to ``force`` (N), hold, release at once, rest.

    Parameters
    ----------
    force : float
        Peak downward force on m2, N.
    ramp, hold, rest : float
        Duration of the ramp, the hold at peak and the pause after release, s (> 0).
    cycles : int
        Number of compress-release cycles.
    start : float
        Time of the first ramp's start, s.
    """
    for name, value in (("ramp", ramp), ("hold", hold), ("rest", rest)):
        if not (math.isfinite(value) and value > 0):
            raise InvalidParameterError(name, value, f"{name} > 0 s")
    times: list[float] = [start]
    values: list[float] = [0.0]
    t = start
    release = 1e-6  # s: the "instant" release, resolved by a breakpoint on each side
    for _ in range(int(cycles)):
        times += [t + ramp, t + ramp + hold, t + ramp + hold + release]
        values += [force, force, 0.0]
        t += ramp + hold + release + rest
        times.append(t)
        values.append(0.0)
    return PiecewiseLinearForce(tuple(times), tuple(values))


def as_history(F_ext: "ForceHistory | float | None | Sequence[float]") -> ForceHistory:
    """Accept None (zero), a number (constant) or a history."""
    if F_ext is None:
        return ConstantForce(0.0)
    if isinstance(F_ext, (int, float)):
        return ConstantForce(float(F_ext))
    if callable(F_ext):
        if not hasattr(F_ext, "breakpoints"):
            return _CallableForce(F_ext)
        return F_ext
    raise InvalidParameterError("F_ext", F_ext, "None, a number in N, or a force history callable")


@dataclass(frozen=True)
class _CallableForce:
    function: object
    breakpoints: tuple[float, ...] = ()

    def __call__(self, t: float) -> float:
        return float(self.function(t))  # type: ignore[operator]
