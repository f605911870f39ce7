"""Validation of single parameter values: each check returns the value as a plain Python number or
raises :class:`~tmpjump.errors.InvalidParameterError` naming the parameter, its value (in SI and in
its display unit) and what is allowed. Used by the design and jumper classes."""

from __future__ import annotations

import math
import numbers
from typing import Any

from tmpjump.errors import InvalidParameterError
from tmpjump.units import DEG, GRAM, MM


def finite(name: str, value: Any, shown: str | None = None) -> float:
    """Return ``value`` as a float, rejecting bools, non-numbers, NaN and inf."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidParameterError(name, value, "a real number")
    x = float(value)
    if not math.isfinite(x):
        raise InvalidParameterError(name, value, "a finite number (not NaN or inf)")
    return x


def show(value: float, unit: str) -> str:
    """Format an SI value together with its user-facing unit for error messages."""
    if unit == "deg":
        return f"{value:.6g} rad ({value / DEG:.6g} deg)"
    if unit == "mm":
        return f"{value:.6g} m ({value / MM:.6g} mm)"
    if unit == "g":
        return f"{value:.6g} kg ({value / GRAM:.6g} g)"
    return f"{value:.6g}" + (f" {unit}" if unit else "")


def positive(name: str, value: Any, unit: str = "") -> float:
    x = finite(name, value)
    if x <= 0.0:
        raise InvalidParameterError(name, show(x, unit), f"{name} > 0")
    return x


def open_interval(name: str, value: Any, lo: float, hi: float, unit: str, allowed: str) -> float:
    x = finite(name, value)
    if not lo < x < hi:
        raise InvalidParameterError(name, show(x, unit), allowed)
    return x


def cell_count(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidParameterError("N", value, "an integer number of unit cells N >= 1")
    x = float(value)
    if not math.isfinite(x) or x != round(x) or x < 1:
        raise InvalidParameterError("N", value, "an integer number of unit cells N >= 1")
    return int(round(x))


def choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise InvalidParameterError(name, value, "one of " + ", ".join(repr(c) for c in choices))
    return str(value)
