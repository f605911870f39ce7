"""Equations of motion of the two-mass jumper (MODEL.md, "Jump dynamics", eqs. 10-15).

State ``x = [y1, v1, y2, v2]`` (m, m/s): heights and velocities of the lower mass m1 and the
upper mass m2, ground at y1 = 0. The compression is ``u = H0 - (y2 - y1)``. Two modes:

* ``GROUND``: m1 rests on the ground (y1' = v1' = 0), ``m2 v2' = f - m2 g - F_ext``;
* ``FLIGHT``: ``m1 v1' = -f - m1 g`` and ``m2 v2' = f - m2 g - F_ext``;

with the bellow force on m2 ``f = F(u) - C (v2 - v1)`` and the external force ``F_ext``
(N, downward on m2). This module is the vector field and its Jacobian; it knows nothing of
solvers. The spring law is a :class:`ForceLaw`, so that the equivalent linear jumper is the
same system with another law.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from tmpjump.model import bellow_force as tmp_force
from tmpjump.model import elementwise as ew
from tmpjump.model.design import TMPDesign
from tmpjump.model.jumper import Jumper

if TYPE_CHECKING:  # only for the annotations: a batch of designs is duck-typed like one design
    from tmpjump.model.design_batch import DesignBatch, JumperBatch

FloatArray = NDArray[np.float64]

GROUND = 0
FLIGHT = 1
MODE_NAMES = {GROUND: "ground", FLIGHT: "flight"}

STATE_NAMES = ("y1", "v1", "y2", "v2")

DOMAIN_MARGIN = 1e-12
"""Relative margin that keeps trial states of an integrator inside the asin domain: the force is
evaluated at the nearest admissible compression and a fold-limit event ends the run."""


class ForceLaw(Protocol):
    """A spring between the two masses: force, stiffness and energy as functions of u (m)."""

    @property
    def name(self) -> str:
        """What the spring is ("tmp", "linear")."""

    @property
    def u_lower(self) -> float | FloatArray:
        """Lowest admissible compression, m (full stretch)."""

    @property
    def u_upper(self) -> float | FloatArray:
        """Highest admissible compression, m (fully folded)."""

    def force(self, u: float | FloatArray) -> float | FloatArray:
        """Spring force, N, positive pushing the masses apart."""

    def stiffness(self, u: float | FloatArray) -> float | FloatArray:
        """dF/du, N/m."""

    def energy(self, u: float | FloatArray) -> float | FloatArray:
        """Stored energy relative to u = 0, J."""

    def take(self, index: NDArray[np.intp]) -> "ForceLaw":
        """The law of the designs at ``index`` of a batch."""


# eq=False: a law over a DesignBatch is compared and hashed by identity, like the batch itself.
@dataclass(frozen=True, eq=False)
class TMPForceLaw:
    """The TMP bellow of a design (the physics of :mod:`tmpjump.model.bellow_force`).

    ``design`` is one :class:`~tmpjump.model.design.TMPDesign` (u a float, results floats) or a
    :class:`~tmpjump.model.design_batch.DesignBatch` (u an array of one compression per design,
    results arrays): the same law for the reference solver and the batch engine.
    """

    design: TMPDesign | DesignBatch
    name: str = "tmp"

    @property
    def u_lower(self) -> float | FloatArray:
        return self.design.full_stretch_compression

    @property
    def u_upper(self) -> float | FloatArray:
        return self.design.full_fold_compression

    @cached_property  # for a batch: arrays, computed once rather than at every force evaluation
    def admissible_range(self) -> tuple[float | FloatArray, float | FloatArray]:
        """The compressions (lowest, highest) that :meth:`admissible` keeps u within, m."""
        span = self.u_upper - self.u_lower
        return self.u_lower + DOMAIN_MARGIN * span, self.u_upper - DOMAIN_MARGIN * span

    def admissible(self, u: float | FloatArray) -> float | FloatArray:
        """``u`` moved just inside the reachable range if an integrator's trial state left it."""
        lo, hi = self.admissible_range
        if isinstance(u, np.ndarray) or isinstance(lo, np.ndarray):
            return np.minimum(np.maximum(u, lo), hi)  # np.clip's numbers, without its Python wrapper
        return min(max(u, lo), hi)

    def force(self, u: float | FloatArray) -> float | FloatArray:
        return ew.as_float(tmp_force.force(self.design, self.admissible(u)))

    def stiffness(self, u: float | FloatArray) -> float | FloatArray:
        return ew.as_float(tmp_force.tangent_stiffness(self.design, self.admissible(u)))

    def energy(self, u: float | FloatArray) -> float | FloatArray:
        return ew.as_float(tmp_force.stored_energy(self.design, self.admissible(u)))

    def take(self, index: NDArray[np.intp]) -> "TMPForceLaw":
        """The law of the designs at ``index`` of a batch."""
        if isinstance(self.design, TMPDesign):
            raise TypeError("take() selects designs of a batch; this law has one design")
        return TMPForceLaw(self.design.take(index), self.name)


@dataclass(frozen=True, eq=False)
class LinearForceLaw:
    """A linear spring F = k u (the equivalent linear spring of a jumper; k an array for a batch)."""

    k: float | FloatArray
    name: str = "linear"
    u_lower: float = -math.inf
    u_upper: float = math.inf

    def force(self, u: float | FloatArray) -> float | FloatArray:
        return self.k * u

    def stiffness(self, u: float | FloatArray) -> float | FloatArray:
        return self.k

    def energy(self, u: float | FloatArray) -> float | FloatArray:
        return 0.5 * self.k * u * u

    def take(self, index: NDArray[np.intp]) -> "LinearForceLaw":
        """The springs at ``index`` of a batch."""
        return LinearForceLaw(np.asarray(self.k)[index], self.name)


@dataclass(frozen=True)
class JumperSystem:
    """The jumper's vector field: parameters, spring law and the lift-off criterion.

    Parameters
    ----------
    jumper : Jumper
        Masses, damping, gravity, release compression and lift-off criterion.
    law : ForceLaw, optional
        The spring; default the jumper's TMP bellow.
    """

    jumper: Jumper | JumperBatch
    law: ForceLaw = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.law is None:
            object.__setattr__(self, "law", TMPForceLaw(self.jumper.design))

    def take(self, index: NDArray[np.intp]) -> "JumperSystem":
        """The system of the jumpers at ``index`` of a batch (a JumperBatch and a law over it)."""
        if isinstance(self.jumper, Jumper):
            raise TypeError("take() selects jumpers of a batch; this system has one jumper")
        return JumperSystem(self.jumper.take(index), self.law.take(index))

    @classmethod
    def linear_equivalent(cls, jumper: Jumper) -> "JumperSystem":
        """The same jumper with F(u) replaced by k_eq u (same masses, same C)."""
        return cls(jumper, LinearForceLaw(jumper.k_eq))

    # -- algebraic quantities ----------------------------------------------------------------
    def compression(self, x: FloatArray) -> float | FloatArray:
        """u = H0 - (y2 - y1), m."""
        return self.jumper.H0 - (x[2] - x[0])

    def spring_force(self, x: FloatArray) -> float | FloatArray:
        """Spring part of the bellow force, F(u), N."""
        return self.law.force(self.compression(x))

    def damper_force(self, x: FloatArray) -> float | FloatArray:
        """Damper part of the bellow force on m2, -C (v2 - v1), N."""
        return -self.jumper.C * (x[3] - x[1])

    def bellow_force(self, x: FloatArray) -> float | FloatArray:
        """Bellow force on m2 (upward positive), f = F(u) - C (v2 - v1), N."""
        return self.spring_force(x) + self.damper_force(x)

    def ground_reaction(self, x: FloatArray) -> float | FloatArray:
        """Ground reaction on m1 while it rests on the ground, R = m1 g + f, N."""
        return self.jumper.m1 * self.jumper.g + self.bellow_force(x)

    def liftoff_indicator(self, x: FloatArray) -> float | FloatArray:
        """Positive on the ground, crosses zero downward at lift-off, N.

        ``contact-force``: the ground reaction R; ``spring-only``: m1 g + F(u) (the paper's wording).
        """
        if self.jumper.liftoff == "spring-only":
            return self.jumper.m1 * self.jumper.g + self.spring_force(x)
        return self.ground_reaction(x)

    def mechanical_energy(self, x: FloatArray) -> float | FloatArray:
        """Kinetic + gravitational + stored spring energy, J."""
        j = self.jumper
        return (0.5 * j.m1 * x[1] ** 2 + 0.5 * j.m2 * x[3] ** 2 + j.g * (j.m1 * x[0] + j.m2 * x[2])
                + self.law.energy(self.compression(x)))

    # -- vector field ------------------------------------------------------------------------
    def derivatives(self, x: FloatArray, mode: int | NDArray[np.int_], F_ext: float = 0.0) -> FloatArray:
        """dx/dt in ``mode`` under the external force ``F_ext`` (N, downward on m2).

        For a batch of jumpers (:class:`~tmpjump.model.design_batch.JumperBatch`), ``x`` has shape
        (4, n) and ``mode`` may be an integer array of n modes, one per jumper.
        """
        j = self.jumper
        f = self.bellow_force(x)
        a2 = (f - F_ext) / j.m2 - j.g
        if isinstance(mode, np.ndarray):  # a batch: m1 moves only where the jumper is airborne
            airborne = mode == FLIGHT
            return np.array([np.where(airborne, x[1], 0.0), np.where(airborne, -f / j.m1 - j.g, 0.0), x[3], a2])
        if mode == GROUND:
            return np.array([0.0, 0.0, x[3], a2])
        return np.array([x[1], -f / j.m1 - j.g, x[3], a2])

    def jacobian(self, x: FloatArray, mode: int) -> FloatArray:
        """d(dx/dt)/dx, 4x4, analytic (k_t = dF/du, du/dy1 = 1, du/dy2 = -1)."""
        j = self.jumper
        kt = self.law.stiffness(self.compression(x))
        C = j.C
        # df/dx for f = F(u) - C (v2 - v1)
        df = np.array([kt, C, -kt, -C])
        A = np.zeros((4, 4))
        A[2, 3] = 1.0
        A[3] = df / j.m2
        if mode == FLIGHT:
            A[0, 1] = 1.0
            A[1] = -df / j.m1
        return A

    def input_jacobian(self, mode: int) -> FloatArray:
        """d(dx/dt)/dF_ext, shape (4,)."""
        return np.array([0.0, 0.0, 0.0, -1.0 / self.jumper.m2])

    def release_state(self) -> FloatArray:
        """At rest on the ground at the release compression u_max: [0, 0, H0 - u_max, 0].

        For a batch of jumpers, shape (4, n).
        """
        y2 = self.jumper.H0 - self.jumper.u_max
        zero = np.zeros_like(y2) if isinstance(y2, np.ndarray) else 0.0
        return np.array([zero, zero, y2, zero])
