"""Rigid-folding kinematics of the TMP bellow (MODEL.md, "Kinematics", eqs. 2-4 and 7).

All functions are vectorised over the compression ``u`` (m) or the main-fold angle
``theta_M`` (rad) and return NumPy arrays (0-d for scalar input).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tmpjump.model import elementwise as ew
from tmpjump.model.parameters import BellowParameters
from tmpjump.errors import InvalidParameterError, OutOfRangeError
from tmpjump.units import MM

FloatArray = NDArray[np.float64]


def sin_theta_M(design: BellowParameters, u: ArrayLike) -> FloatArray:
    """sin(theta_M) = sin(theta_M0) - u / (N d) (eq. 2 with Delta y = u), dimensionless.

    Computed as ``u * (1 / (N d))`` (within an ulp of the quotient), as the C physics does: there a
    division would wait on every force evaluation, and both sides keep the same operations.
    """
    return design.sin_theta_M0 - np.asarray(u, dtype=float) * design.inverse_stack_length


def _lane(x: ArrayLike, at: int) -> float:
    """Entry ``at`` of a limit that may be one number or one per design of a batch."""
    flat = np.ravel(np.asarray(x, dtype=float))
    return float(flat[at] if at < flat.size else flat[0])


def check_reachable(design: BellowParameters, u: ArrayLike) -> FloatArray:
    """Return ``u`` as an array, raising if any value lies outside the reachable range.

    Raises
    ------
    OutOfRangeError
        If some u is NaN, or outside (-N d (1 - sin theta_M0), N d sin theta_M0).
    """
    u_arr = np.asarray(u, dtype=float)
    _check_sine(design, u_arr, sin_theta_M(design, u_arr))
    return u_arr


def _check_sine(design: BellowParameters, u_arr: FloatArray, s: FloatArray) -> None:
    """Raise OutOfRangeError unless every sin(theta_M) = s (at compressions u_arr) is inside (0, 1)."""
    if s.ndim == 0:  # the integrators' hot path: one compression at a time
        bad_any, first, at = not 0.0 < float(s) < 1.0, float(u_arr), 0
    elif s.min(initial=0.5) > 0.0 and s.max(initial=0.5) < 1.0:  # two reductions: the batch engine's hot path
        return
    else:
        bad = ~((s > 0.0) & (s < 1.0))
        bad_any = bool(np.any(bad))
        at = int(np.flatnonzero(np.ravel(bad))[0]) if bad_any else 0
        first = float(np.ravel(np.broadcast_to(u_arr, s.shape))[at]) if bad_any else 0.0
    if bad_any:
        # A batch of designs has arrays of limits: name those of the lane that is out of range.
        lo, hi = (_lane(x, at) for x in (design.full_stretch_compression, design.full_fold_compression))
        raise OutOfRangeError(
            f"compression u = {first!r} m ({first / MM:.6g} mm) is outside the reachable range "
            f"{lo / MM:.6g} mm < u < {hi / MM:.6g} mm (theta_M between 90 deg and 0 deg)")


def theta_M(design: BellowParameters, u: ArrayLike) -> FloatArray:
    """Main-fold angle theta_M(u), rad (eq. 2). Raises outside the reachable range."""
    u_arr = check_reachable(design, u)
    return np.arcsin(sin_theta_M(design, u_arr))


def theta_G(design: BellowParameters, thM: ArrayLike) -> FloatArray:
    """Angle between the x axis and the main fold, 2 atan(tan(alpha) cos(theta_M)), rad (eq. 3)."""
    return 2.0 * np.arctan(ew.tan(design.alpha) * np.cos(np.asarray(thM, dtype=float)))


def sub_fold_angle(design: BellowParameters, sin_m: ArrayLike, cos_m: ArrayLike) -> FloatArray:
    """Sub-fold angle theta_S, rad, from sin and cos of theta_M: tan(theta_S) = cos(alpha) tan(theta_M).

    The same as eq. 4, acos(sin(theta_G/2)/sin(alpha)), but without its loss of precision near
    theta_M -> 0 (and one atan instead of an atan2 of a sine and a cosine).
    """
    return np.arctan(design.cos_alpha * np.asarray(sin_m, dtype=float) / np.asarray(cos_m, dtype=float))


@dataclass(frozen=True)
class FoldAngles:
    """The fold angles at a set of compressions, and sin and cos of theta_M."""

    sin_theta_M: FloatArray
    cos_theta_M: FloatArray
    theta_M: FloatArray
    theta_S: FloatArray


def fold_angles(design: BellowParameters, u: ArrayLike) -> FoldAngles:
    """The fold angles at compression ``u`` (m) by algebra from sin(theta_M) of eq. 2.

    ``cos(theta_M) = sqrt((1 - s)(1 + s))`` (no cancellation as s -> 1), ``theta_M = asin(s)``
    and theta_S from :func:`sub_fold_angle`: one asin and one atan, no sin, cos or atan2 of an
    angle the kinematics give in closed form. The C physics (tmp_physics.c, fold_angles_at)
    performs the same operations. Raises outside the reachable range.
    """
    u_arr = np.asarray(u, dtype=float)
    s = sin_theta_M(design, u_arr)
    _check_sine(design, u_arr, s)
    c = np.sqrt((1.0 - s) * (1.0 + s))
    return FoldAngles(s, c, np.arcsin(s), sub_fold_angle(design, s, c))


def theta_S(design: BellowParameters, thM: ArrayLike) -> FloatArray:
    """Sub-fold angle at main-fold angle ``thM``, rad (:func:`sub_fold_angle` of its sine and cosine)."""
    th = np.asarray(thM, dtype=float)
    return sub_fold_angle(design, np.sin(th), np.cos(th))


def dtheta_S_dtheta_M(design: BellowParameters, thM: ArrayLike) -> FloatArray:
    """d theta_S / d theta_M at main-fold angle ``thM`` (see :func:`sub_fold_slope`)."""
    return sub_fold_slope(design, np.sin(np.asarray(thM, dtype=float)))


def sub_fold_slope(design: BellowParameters, sin_m: ArrayLike) -> FloatArray:
    """d theta_S / d theta_M = cos(alpha) / (cos^2 theta_M + cos^2 alpha sin^2 theta_M), from sin(theta_M).

    Equals the sub-fold factor cos^3(theta_G/2) sin(theta_M) / (cos(alpha) sin(theta_S)) of
    eq. 1, without its 0/0 at theta_M -> 0; written as cos(alpha) / (1 - (sin(alpha) sin(theta_M))^2).
    """
    return design.cos_alpha / (1.0 - (design.sin_alpha * np.asarray(sin_m, dtype=float)) ** 2)


def d2theta_S_dtheta_M2(design: BellowParameters, thM: ArrayLike) -> FloatArray:
    """Second derivative of theta_S with respect to theta_M, 1/rad (see :func:`sub_fold_curvature`)."""
    th = np.asarray(thM, dtype=float)
    return sub_fold_curvature(design, np.sin(th), np.cos(th))


def sub_fold_curvature(design: BellowParameters, sin_m: ArrayLike, cos_m: ArrayLike) -> FloatArray:
    """d^2 theta_S / d theta_M^2 from sin and cos of theta_M, 1/rad (sin 2 theta_M = 2 s c)."""
    s, c = np.asarray(sin_m, dtype=float), np.asarray(cos_m, dtype=float)
    s2a = design.sin_alpha ** 2
    denom = 1.0 - s2a * (s * s)
    return design.cos_alpha * s2a * (2.0 * s * c) / (denom * denom)


def theta_S0(design: BellowParameters) -> float:
    """Resting sub-fold angle theta_S(theta_M0), rad (at the rest's sin, with the cosine by algebra as in :func:`fold_angles`)."""
    s0 = design.sin_theta_M0
    return ew.as_float(sub_fold_angle(design, s0, ew.sqrt((1.0 - s0) * (1.0 + s0))))


def dtheta_M_du(design: BellowParameters, cos_m: ArrayLike) -> FloatArray:
    """d theta_M / du = -1 / (N d cos theta_M), rad/m, from cos(theta_M)."""
    return -1.0 / (design.stack_length * np.asarray(cos_m, dtype=float))


def compression_at(design: BellowParameters, thM: ArrayLike) -> FloatArray:
    """Compression u at main-fold angle theta_M: N d (sin theta_M0 - sin theta_M), m."""
    return design.stack_length * (design.sin_theta_M0 - np.sin(np.asarray(thM, dtype=float)))


def folding_ratio(thM: ArrayLike) -> FloatArray:
    """Folding ratio R_F = (90 deg - theta_M) / 90 deg at main-fold angle theta_M (eq. 7)."""
    return (0.5 * math.pi - np.asarray(thM, dtype=float)) / (0.5 * math.pi)


def compression_for_folding_ratio(design: BellowParameters, R_F: float) -> float:
    """Compression u_max reaching the folding ratio R_F, N d (sin theta_M0 - sin((1 - R_F) 90 deg)), m.

    Raises
    ------
    InvalidParameterError
        Unless 1 - theta_M0/90 deg < R_F < 1 (a compression short of the fully folded state).
    """
    lowest = 1.0 - design.theta_M0 / (0.5 * math.pi)
    if not (math.isfinite(R_F) and lowest < R_F < 1.0):
        raise InvalidParameterError(
            "folding_ratio", R_F,
            f"{lowest:.6g} < R_F < 1 (compression from the resting theta_M0 short of full folding)")
    return float(compression_at(design, (1.0 - R_F) * 0.5 * math.pi))
