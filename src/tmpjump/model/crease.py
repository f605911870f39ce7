"""The crease law: torsional stiffness with sec^2 stiffening, moment and energy of one crease.

MODEL.md, "Crease law". For a crease with base stiffness k0 (N m/rad), resting angle
theta0 and the bounds theta_1 < theta_2 (rad)::

    k(theta) = k0 sec^2(pi (theta - theta_1) / (3.5 theta_1))       theta < theta_1
             = k0                                                    theta_1 <= theta <= theta_2
             = k0 sec^2(pi (theta - theta_2) / (2 pi - 3.5 theta_2)) theta > theta_2

The moment is ``k(theta) (theta - theta0)`` ("secant", as printed) or the integral of k from
theta0 ("tangent"). The crease energy, the integral of the moment from theta0, is computed in
closed form for both laws from piecewise antiderivatives. Everything is vectorised over theta.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tmpjump.model.parameters import Value

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class Crease:
    """One crease family: base stiffness, resting angle, stiffening bounds and law.

    Parameters
    ----------
    k0 : float or ndarray
        Base torsional stiffness, N m/rad (an array over designs in a batch).
    theta0 : float or ndarray
        Resting angle, rad.
    theta_1, theta_2 : float or ndarray
        Bounds of the linear range, rad.
    law : {"secant", "tangent"}
        Moment law.
    """

    k0: Value
    theta0: Value
    theta_1: Value
    theta_2: Value
    law: str = "secant"

    @cached_property  # a crease of a batch holds arrays: computed once, not at every evaluation
    def a_low(self) -> Value:
        """Rate of the lower stiffening branch, pi / (3.5 theta_1), 1/rad."""
        return math.pi / (3.5 * self.theta_1)

    @cached_property
    def a_high(self) -> Value:
        """Rate of the upper stiffening branch, pi / (2 pi - 3.5 theta_2), 1/rad."""
        return math.pi / (2.0 * math.pi - 3.5 * self.theta_2)

    # -- stiffness ---------------------------------------------------------------------------
    def _branches(self, th: FloatArray) -> tuple[BoolArray, BoolArray, FloatArray, FloatArray]:
        """Masks of the low and high branches and the tangents of their sec^2 arguments."""
        low = th < self.theta_1
        high = th > self.theta_2
        # Outside its own branch an argument is clipped to 0 so that nothing overflows.
        t_low = np.tan(np.where(low, self.a_low * (th - self.theta_1), 0.0))
        t_high = np.tan(np.where(high, self.a_high * (th - self.theta_2), 0.0))
        return low, high, t_low, t_high

    def _stiffening_tangent(self, th: FloatArray) -> FloatArray:
        """The tangent of the sec^2 argument of the branch that ``th`` lies in (0 in the linear range).

        The branches do not overlap (theta_1 < theta_2, both rates > 0), so their arguments, each
        clipped to 0 outside its branch, are added: one of them is exactly 0, and the one tangent
        equals :meth:`_branches`' t_low or t_high bit for bit (the batch engine's hot path: two
        NumPy calls and a tangent fewer per crease than both branches apart).
        """
        return np.tan(self.a_low * np.minimum(th - self.theta_1, 0.0)
                      + self.a_high * np.maximum(th - self.theta_2, 0.0))

    def stiffness(self, theta: ArrayLike) -> FloatArray:
        """k(theta), N m/rad."""
        th = np.asarray(theta, dtype=float)
        # sec^2 = 1 + tan^2, with the tangent of the one branch th is in (0 in the linear range):
        # the same numbers as k0 (1 + t_low^2 + t_high^2), where one of the terms is exactly 0.
        t = self._stiffening_tangent(th)
        return self.k0 * (1.0 + t**2)

    def stiffness_slope(self, theta: ArrayLike) -> FloatArray:
        """dk/dtheta, N m/rad^2: d(sec^2 z)/dz = 2 sec^2 z tan z."""
        th = np.asarray(theta, dtype=float)
        _, _, t_low, t_high = self._branches(th)
        return self.k0 * (2.0 * (1.0 + t_low**2) * t_low * self.a_low
                          + 2.0 * (1.0 + t_high**2) * t_high * self.a_high)

    # -- antiderivatives ---------------------------------------------------------------------
    def _stiffness_integral(self, theta: ArrayLike) -> FloatArray:
        """K(theta), a continuous antiderivative of k, N m/rad (K = k0 theta on the linear range)."""
        th = np.asarray(theta, dtype=float)
        low, high, t_low, t_high = self._branches(th)
        return self.k0 * np.where(low, self.theta_1 + t_low / self.a_low,
                                  np.where(high, self.theta_2 + t_high / self.a_high, th))

    def _log_cos(self, th: FloatArray) -> tuple[FloatArray, FloatArray]:
        low = th < self.theta_1
        high = th > self.theta_2
        lc_low = np.log(np.cos(np.where(low, self.a_low * (th - self.theta_1), 0.0)))
        lc_high = np.log(np.cos(np.where(high, self.a_high * (th - self.theta_2), 0.0)))
        return lc_low, lc_high

    # -- moment ------------------------------------------------------------------------------
    def moment(self, theta: ArrayLike) -> FloatArray:
        """Crease moment M(theta), N m (positive when the crease is opened past its rest)."""
        th = np.asarray(theta, dtype=float)
        if self.law == "secant":
            return self.stiffness(th) * (th - self.theta0)
        return self._stiffness_integral(th) - self._stiffness_integral(self.theta0)

    def moment_slope(self, theta: ArrayLike) -> FloatArray:
        """dM/dtheta, N m/rad."""
        th = np.asarray(theta, dtype=float)
        if self.law == "secant":
            return self.stiffness_slope(th) * (th - self.theta0) + self.stiffness(th)
        return self.stiffness(th)

    # -- energy ------------------------------------------------------------------------------
    def _energy_antiderivative(self, theta: ArrayLike) -> FloatArray:
        """A continuous antiderivative G of the moment, N m: E(theta) = G(theta) - G(theta0)."""
        th = np.asarray(theta, dtype=float)
        low, high, t_low, t_high = self._branches(th)
        lc_low, lc_high = self._log_cos(th)
        k0, t1, t2, a1, a2 = self.k0, self.theta_1, self.theta_2, self.a_low, self.a_high
        if self.law == "secant":
            # int sec^2(a (s - t)) (s - theta0) ds = (s - theta0) tan/a + ln cos / a^2
            # (by parts); each branch is shifted to meet the linear branch at its bound.
            d = th - self.theta0
            g_low = k0 * (d * t_low / a1 + lc_low / a1**2 + 0.5 * (t1 - self.theta0) ** 2)
            g_high = k0 * (d * t_high / a2 + lc_high / a2**2 + 0.5 * (t2 - self.theta0) ** 2)
            g_mid = 0.5 * k0 * d**2
        else:
            # M = K(theta) - K(theta0); int K ds on each branch, continuous at the bounds.
            g_low = k0 * (t1 * th - 0.5 * t1**2 - lc_low / a1**2)
            g_high = k0 * (t2 * th - 0.5 * t2**2 - lc_high / a2**2)
            g_mid = 0.5 * k0 * th**2
            g_shift = self._stiffness_integral(self.theta0) * th
            g_low, g_high, g_mid = g_low - g_shift, g_high - g_shift, g_mid - g_shift
        return np.where(low, g_low, np.where(high, g_high, g_mid))

    def energy(self, theta: ArrayLike) -> FloatArray:
        """Crease energy E(theta) = integral of M from theta0 to theta, J (per unit coefficient)."""
        return self._energy_antiderivative(theta) - self._energy_antiderivative(self.theta0)
