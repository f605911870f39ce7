"""Force, tangent stiffness and stored energy of the TMP bellow (MODEL.md, "Force", "Energy metrics").

``F(u)`` is the bellow's reaction force, N, positive when it pushes the two end masses apart
(compression u > 0). Eq. 1 of the paper with the sub-fold factor written as
d theta_S / d theta_M::

    F(u) = -1 / (d cos theta_M) [ A_M (N-1)/N M_M(theta_M) + A_S theta_S'(theta_M) M_S(theta_S) ]

Every function here is vectorised over ``u`` and raises
:class:`~tmpjump.errors.OutOfRangeError` for a compression outside the reachable range.
"""

from __future__ import annotations

import weakref
from contextlib import suppress
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import quad

from tmpjump.model import elementwise as ew
from tmpjump.model import kinematics as kin
from tmpjump.model.crease import Crease
from tmpjump.model.design import TMPDesign
from tmpjump.model.parameters import BellowParameters, Value

FloatArray = NDArray[np.float64]

SUB_FOLD_COEFFICIENT = 32.0
"""A_S of eq. 1, as printed."""


def main_crease(design: BellowParameters) -> Crease:
    """The main-fold crease: k0 = kM_hat (l + m + c), rest theta_M0."""
    return Crease(design.kM0, design.theta_M0, design.theta_1, design.theta_2, design.crease_law)


def sub_crease(design: BellowParameters) -> Crease:
    """The sub-fold crease: k0 = kS_hat d / sin(alpha), rest theta_S0 = theta_S(theta_M0)."""
    return Crease(design.kS0, kin.theta_S0(design), design.theta_1, design.theta_2, design.crease_law)


# One design's creases are built once: the reference solver evaluates the force thousands of times per
# jump, and building a Crease costs about a sixth of a force evaluation. A batch of designs (hashed by
# identity) keeps its creases as long as it lives: the batch engine evaluates the force of the same
# batch at every stage, and rebuilding them (theta_S0, the branch rates) cost a quarter of the force.
_cached_main_crease = lru_cache(maxsize=1024)(main_crease)
_cached_sub_crease = lru_cache(maxsize=1024)(sub_crease)
_batch_creases: "weakref.WeakKeyDictionary[object, tuple[Crease, Crease]]" = weakref.WeakKeyDictionary()


def creases(design: BellowParameters) -> tuple[Crease, Crease]:
    """The main-fold and sub-fold creases of a design (cached for a TMPDesign and for a batch)."""
    if isinstance(design, TMPDesign):
        return _cached_main_crease(design), _cached_sub_crease(design)
    try:
        return _batch_creases[design]
    except (KeyError, TypeError):  # TypeError: an object that cannot be weakly referenced
        pair = main_crease(design), sub_crease(design)
    with suppress(TypeError):
        _batch_creases[design] = pair
    return pair


@dataclass(frozen=True)
class FoldState:
    """Fold angles and crease moments at a set of compressions (intermediate quantities of eq. 1)."""

    sin_theta_M: FloatArray
    cos_theta_M: FloatArray
    theta_M: FloatArray
    theta_S: FloatArray
    theta_S_slope: FloatArray
    moment_M: FloatArray
    moment_S: FloatArray


def fold_state(design: BellowParameters, u: ArrayLike) -> FoldState:
    """Fold angles and crease moments at compression ``u`` (m)."""
    ang = kin.fold_angles(design, u)
    main, sub = creases(design)
    return FoldState(
        sin_theta_M=ang.sin_theta_M,
        cos_theta_M=ang.cos_theta_M,
        theta_M=ang.theta_M,
        theta_S=ang.theta_S,
        theta_S_slope=kin.sub_fold_slope(design, ang.sin_theta_M),
        moment_M=main.moment(ang.theta_M),
        moment_S=sub.moment(ang.theta_S),
    )


def force_parts(design: BellowParameters, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """The main-fold and sub-fold contributions to F(u), N; they sum to :func:`force`."""
    st = fold_state(design, u)
    lever = -1.0 / (design.d * st.cos_theta_M)
    main = lever * design.main_fold_coefficient * (design.N - 1) / design.N * st.moment_M
    sub = lever * SUB_FOLD_COEFFICIENT * st.theta_S_slope * st.moment_S
    return main, sub


def force(design: BellowParameters, u: ArrayLike) -> FloatArray:
    """Bellow reaction force F(u), N (eq. 1).

    Examples
    --------
    >>> from tmpjump import preset_design
    >>> from tmpjump.model.bellow_force import force
    >>> [round(float(f), 3) for f in force(preset_design("nonlinear"), [0.0, 0.055, 0.11])]   # N at u in m
    [0.0, 3.122, 4.738]
    """
    main, sub = force_parts(design, u)
    return main + sub + 0.0  # + 0.0: the resting state prints as 0, not -0


def tangent_stiffness(design: BellowParameters, u: ArrayLike) -> FloatArray:
    """Local stiffness k_t = dF/du, N/m, analytic.

    With F = lever(theta_M) * Q(theta_M), lever = -1/(d cos theta_M) and
    Q = a M_M + b theta_S' M_S: dF/du = (lever' Q + lever Q') d theta_M/du.
    """
    st = fold_state(design, u)
    main, sub = creases(design)
    a = design.main_fold_coefficient * (design.N - 1) / design.N
    b = SUB_FOLD_COEFFICIENT
    cos_m, sin_m = st.cos_theta_M, st.sin_theta_M
    q = a * st.moment_M + b * st.theta_S_slope * st.moment_S
    dq = (a * main.moment_slope(st.theta_M)
          + b * kin.sub_fold_curvature(design, sin_m, cos_m) * st.moment_S
          + b * (st.theta_S_slope * st.theta_S_slope) * sub.moment_slope(st.theta_S))
    lever = -1.0 / (design.d * cos_m)
    dlever = -sin_m / (design.d * (cos_m * cos_m))
    return (dlever * q + lever * dq) * kin.dtheta_M_du(design, cos_m)


def stored_energy(design: BellowParameters, u: ArrayLike) -> FloatArray:
    """Stored energy U(u) = integral of F from 0 to u, J, from the crease energies (closed form).

    ``U = A_M (N-1) E_M(theta_M) + A_S N E_S(theta_S)``, with E the crease energy of
    :meth:`tmpjump.model.crease.Crease.energy`.

    Examples
    --------
    >>> from tmpjump import preset_design
    >>> from tmpjump.model.bellow_force import stored_energy
    >>> round(float(stored_energy(preset_design("nonlinear"), 0.11)), 4)   # J at u = 110 mm
    0.3206
    """
    st = fold_state(design, u)
    main, sub = creases(design)
    return (design.main_fold_coefficient * (design.N - 1) * main.energy(st.theta_M)
            + SUB_FOLD_COEFFICIENT * design.N * sub.energy(st.theta_S))


def stored_energy_quadrature(design: TMPDesign, u: float, *, epsrel: float = 1e-13) -> float:
    """U(u) by adaptive quadrature of F over [0, u], J: an independent check of :func:`stored_energy`.

    The crease-law bounds are passed to the integrator as breakpoints, where F has kinks.
    """
    u = float(kin.check_reachable(design, u))
    breaks = [float(kin.compression_at(design, th)) for th in breakpoint_angles(design)]
    lo, hi = min(0.0, u), max(0.0, u)
    points = sorted(p for p in breaks if lo < p < hi)
    value, _ = quad(lambda x: float(force(design, x)), 0.0, u, points=points or None,
                    epsabs=0.0, epsrel=epsrel, limit=200)
    return value


def breakpoint_angles(design: TMPDesign) -> list[float]:
    """Main-fold angles (rad) where a crease enters or leaves its linear range.

    For a :class:`~tmpjump.model.design_batch.DesignBatch`, four arrays (one angle per design):
    every valid design has all four inside (0, 90 deg).
    """
    import math

    angles = [design.theta_1, design.theta_2]
    # theta_S = theta_x  <=>  tan(theta_M) = tan(theta_x) / cos(alpha)
    for th in (design.theta_1, design.theta_2):
        angles.append(ew.as_float(np.arctan(ew.tan(th) / ew.cos(design.alpha))))
    if isinstance(design.alpha, np.ndarray):
        return angles
    return [a for a in angles if 0.0 < a < 0.5 * math.pi]


def equivalent_stiffness(design: BellowParameters, u_max: Value) -> Value:
    """k_eq = F(u_max) / u_max of the linear spring with the same force at u_max, N/m."""
    return ew.as_float(force(design, u_max)) / u_max


def nonlinearity_ratio(design: BellowParameters, u_max: Value) -> Value:
    """R_n = U(u_max) / (F(u_max) u_max / 2): stored energy over that of the equivalent linear spring.

    Examples
    --------
    >>> from tmpjump import preset_design
    >>> from tmpjump.model.bellow_force import nonlinearity_ratio
    >>> round(float(nonlinearity_ratio(preset_design("nonlinear"), 0.11)), 3)
    1.23
    """
    return ew.as_float(stored_energy(design, u_max)) / (0.5 * ew.as_float(force(design, u_max)) * u_max)
