"""The physical bounds of every model parameter: one table for the design classes, the FMUs and the CLI.

A value inside the open intervals of MODEL.md ("Limits") can still be no TMP design at all (a
1e308 kg mass, a 1e-310 rad sub-fold angle) and make the equations overflow: F = NaN, C = inf.
This table closes every parameter to the range where it is a physical jumper made of folded
sheets and where the model's numbers stay finite; MODEL.md ("Limits") gives the reasons in
brief. :class:`~tmpjump.model.design.TMPDesign` and :class:`~tmpjump.model.jumper.Jumper`
validate against it, :mod:`tmpjump.fmi.interface` writes it into the FMUs' ``min``/``max``
(which the native FMUs enforce at the end of initialisation and for inputs when they are set),
and the CLI's flags use it.

Relations between parameters (``theta_1 < theta_2``, ``u_max < N d sin theta_M0``, u0 in the
reachable range) are checked by the classes and the FMUs on top of these fixed bounds.

All values SI (m, kg, rad, N/rad, m/s^2, N, m/s); intervals are closed.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

from tmpjump.errors import InvalidParameterError
from tmpjump.units import DEG, GRAM, MM


@dataclass(frozen=True)
class Bound:
    """The closed interval ``[min, max]`` of one parameter (SI) and why.

    Parameters
    ----------
    name : str
        The MODEL.md name (also the FMU variable and the CLI's).
    min, max : float
        Smallest and largest allowed value, SI.
    unit : str
        ``"m"``, ``"rad"``, ``"kg"`` or another SI unit (``""``: none); lengths, angles and masses
        are shown in mm, deg and g as well.
    reason : str
        The physical reason, in a few words.
    """

    name: str
    min: float
    max: float
    unit: str
    reason: str

    def shown(self, value: float) -> str:
        """A value in SI and in its display unit (mm, deg, g)."""
        if self.unit == "rad":
            return f"{value:.6g} rad ({value / DEG:.6g} deg)"
        if self.unit == "m":
            return f"{value:.6g} m ({value / MM:.6g} mm)"
        if self.unit == "kg":
            return f"{value:.6g} kg ({value / GRAM:.6g} g)"
        return f"{value:.6g}" + (f" {self.unit}" if self.unit else "")

    @property
    def allowed(self) -> str:
        """The interval in words: ``"1 deg <= alpha <= 89 deg"``."""
        def short(x: float) -> str:
            if self.unit == "rad":
                return f"{x / DEG:.6g} deg"
            if self.unit == "m":
                return f"{x / MM:.6g} mm"
            if self.unit == "kg":
                return f"{x / GRAM:.6g} g"
            return f"{x:.6g}" + (f" {self.unit}" if self.unit else "")

        return f"{short(self.min)} <= {self.name} <= {short(self.max)} ({self.reason})"


_ANGLE_REASON = "at least 1 deg from the fully folded (0 deg) and flat (90 deg) ends of the fold range"
_CREASE_RANGE_REASON = "inside the fold range (0, 90 deg); near its ends the stiffening is switched off"
_LENGTH_REASON = "creases from a tenth of a millimetre (folded film) to a metre"
_STIFFNESS_REASON = "from thin paper to stiff hinges; the paper's creases are 0.0186 and 0.0946 N/rad"
_MASS_REASON = "from a 0.1 g end cap to a 100 kg payload"

PARAMETER_BOUNDS: dict[str, Bound] = {b.name: b for b in (
    Bound("N", 1, 100, "", "unit cells of one bellow; the paper studies 6 to 10"),
    Bound("alpha", 1.0 * DEG, 89.0 * DEG, "rad",
          "the sub-fold d/sin(alpha) stays under 57 d; the unit cell degenerates at 0 and 90 deg"),
    Bound("c", 1e-4, 1.0, "m", _LENGTH_REASON),
    Bound("d", 1e-4, 1.0, "m", _LENGTH_REASON),
    Bound("l", 1e-4, 1.0, "m", _LENGTH_REASON),
    Bound("m", 1e-4, 1.0, "m", _LENGTH_REASON),
    Bound("kM_hat", 1e-6, 1e3, "N/rad", _STIFFNESS_REASON),
    Bound("kS_hat", 1e-6, 1e3, "N/rad", _STIFFNESS_REASON),
    Bound("theta_M0", 1.0 * DEG, 89.0 * DEG, "rad", _ANGLE_REASON),
    # the crease law's linear range may reach almost to 0 and 90 deg: that switches its stiffening off
    # (the paper report's plain crease uses 1e-9 rad and 90 deg - 1e-9 rad); the sec^2 stays finite
    Bound("theta_1", 1e-9, 0.5 * math.pi - 1e-9, "rad", _CREASE_RANGE_REASON),
    Bound("theta_2", 1e-9, 0.5 * math.pi - 1e-9, "rad", _CREASE_RANGE_REASON),
    Bound("main_fold_coefficient", 0.01, 1e3, "",
          "a geometric factor: printed 32, the paper's appendix implies 8"),
    Bound("eta", 0.01, 1.0, "", "an energy ratio; below 1 % the bellow is no spring"),
    Bound("m1", 1e-4, 100.0, "kg", _MASS_REASON),
    Bound("m2", 1e-4, 100.0, "kg", _MASS_REASON),
    Bound("u_max", 1e-6, 100.0, "m",
          "at least 1 um (k_eq = F(u_max)/u_max), at most N d of the largest bellow; also u_max < N d sin theta_M0"),
    Bound("u0", -100.0, 100.0, "m", "within N d of the largest bellow; also inside the reachable range"),
    Bound("g", 1e-3, 100.0, "m/s^2", "from a small asteroid to 10 g"),
    # inputs of the FMUs
    Bound("F_ext", -1e4, 1e4, "N", "10 kN, far beyond what an origami bellow carries"),
    Bound("u", -100.0, 100.0, "m", "within N d of the largest bellow; also inside the reachable range"),
    Bound("u_dot", -1e3, 1e3, "m/s", "1 km/s, beyond any folding speed"),
)}
"""Every bounded parameter and FMU input, by name."""


def check_bound(name: str, value: Any) -> float:
    """``value`` as a float if it is a finite real inside the bounds of ``name``.

    Raises
    ------
    InvalidParameterError
        For a non-number, NaN, inf or a value outside the bounds, naming the parameter, its
        value (in SI and display units) and the allowed range with its reason.
    KeyError
        For a name without bounds.
    """
    bound = PARAMETER_BOUNDS[name]
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidParameterError(name, value, "a real number")
    x = float(value)
    if not math.isfinite(x):
        raise InvalidParameterError(name, value, f"a finite number: {bound.allowed}")
    if not bound.min <= x <= bound.max:
        raise InvalidParameterError(name, bound.shown(x), bound.allowed)
    return x
