"""Unit conversions at the edge of the package (CLI, presets, FMU display units).

Everything inside tmpjump is SI (m, kg, s, N, rad). These helpers are the only
place where mm, g and degrees are turned into SI or back.
"""

from __future__ import annotations

import math

MM = 1e-3
"""One millimetre in metres."""
GRAM = 1e-3
"""One gram in kilograms."""
DEG = math.pi / 180.0
"""One degree in radians."""


def mm(value_mm: float) -> float:
    """Millimetres to metres."""
    return value_mm * MM


def grams(value_g: float) -> float:
    """Grams to kilograms."""
    return value_g * GRAM


def deg(value_deg: float) -> float:
    """Degrees to radians."""
    return value_deg * DEG
