"""The validated TMP bellow design (the jumping experiment is :mod:`tmpjump.model.jumper`).

It is an immutable dataclass in SI units (m, kg, rad, N/rad). They are validated
once, at construction, against the limits of MODEL.md ("Limits"); every rejected
value raises :class:`~tmpjump.errors.InvalidParameterError` naming the parameter,
its value and the allowed range. A constructor taking mm / deg exists for the
edge of the package (CLI, scripts).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

from tmpjump.model import elementwise as ew
from tmpjump.errors import InvalidParameterError
from tmpjump.model.bounds import check_bound
from tmpjump.model.parameter_checks import cell_count, choice, finite, show
from tmpjump.units import DEG, MM

CreaseLaw = Literal["secant", "tangent"]
LiftoffCriterion = Literal["contact-force", "spring-only"]

CREASE_LAWS: tuple[str, ...] = ("secant", "tangent")
LIFTOFF_CRITERIA: tuple[str, ...] = ("contact-force", "spring-only")

STANDARD_GRAVITY = 9.81
"""Gravitational acceleration used by the paper, m/s^2."""

DEFAULT_THETA_M0 = 60.0 * DEG
DEFAULT_THETA_1 = 38.0 * DEG
DEFAULT_THETA_2 = 70.0 * DEG
DEFAULT_MAIN_FOLD_COEFFICIENT = 32.0


@dataclass(frozen=True)
class TMPDesign:
    """One Tachi-Miura Polyhedron bellow (MODEL.md, "Design parameters"), SI units.

    Parameters
    ----------
    N : int
        Number of unit cells, >= 1.
    alpha : float
        Sub-fold angle, rad, in (0, pi/2).
    c, d, l, m : float
        Crease lengths, m, > 0 (``d`` is the unit-cell height).
    kM_hat, kS_hat : float
        Torsional stiffness per unit length of the main and sub-folds, N/rad (N m/rad per m), > 0.
    theta_M0 : float
        Resting main-fold angle, rad, in (0, pi/2). Default 60 deg.
    theta_1, theta_2 : float
        Lower and upper bound of the linear crease range, rad, 0 < theta_1 < theta_2 < pi/2.
        Defaults 38 deg and 70 deg.
    main_fold_coefficient : float
        The coefficient A_M of the main-fold term of eq. 1 (printed: 32), > 0.
    crease_law : {"secant", "tangent"}
        ``"secant"``: M = k(theta) (theta - theta0), as printed; ``"tangent"``: M = integral of k.
    """

    N: int
    alpha: float
    c: float
    d: float
    l: float  # noqa: E741  (the paper's name)
    m: float
    kM_hat: float
    kS_hat: float
    theta_M0: float = DEFAULT_THETA_M0
    theta_1: float = DEFAULT_THETA_1
    theta_2: float = DEFAULT_THETA_2
    main_fold_coefficient: float = DEFAULT_MAIN_FOLD_COEFFICIENT
    crease_law: CreaseLaw = "secant"

    def __post_init__(self) -> None:
        set_ = object.__setattr__  # frozen: normalise the validated values once
        # each value inside its physical bounds (tmpjump.model.bounds), then the relations
        set_(self, "N", int(check_bound("N", cell_count(self.N))))
        for name in DESIGN_REALS:
            set_(self, name, check_bound(name, getattr(self, name)))
        if not self.theta_2 > self.theta_1:
            raise InvalidParameterError("theta_2", show(self.theta_2, "deg"),
                                        f"theta_1 ({self.theta_1 / DEG:.6g} deg) < theta_2 < 90 deg")
        set_(self, "crease_law", choice("crease_law", self.crease_law, CREASE_LAWS))

    # -- construction at the edge ------------------------------------------------------------
    @classmethod
    def from_user_units(
        cls,
        *,
        N: int,
        alpha_deg: float,
        c_mm: float,
        d_mm: float,
        l_mm: float,
        m_mm: float,
        kM_hat: float,
        kS_hat: float,
        theta_M0_deg: float = 60.0,
        theta_1_deg: float = 38.0,
        theta_2_deg: float = 70.0,
        main_fold_coefficient: float = DEFAULT_MAIN_FOLD_COEFFICIENT,
        crease_law: CreaseLaw = "secant",
    ) -> "TMPDesign":
        """Build a design from angles in degrees and lengths in millimetres.

        Examples
        --------
        >>> from tmpjump import TMPDesign
        >>> design = TMPDesign.from_user_units(N=8, alpha_deg=50, c_mm=10, d_mm=30, l_mm=30, m_mm=20,
        ...                                    kM_hat=0.0146, kS_hat=0.0083)
        >>> round(design.resting_height * 1e3, 2)   # mm
        207.85
        >>> TMPDesign.from_user_units(N=8, alpha_deg=100, c_mm=10, d_mm=30, l_mm=30, m_mm=20,
        ...                           kM_hat=0.0146, kS_hat=0.0083)
        Traceback (most recent call last):
        ...
        tmpjump.errors.InvalidParameterError: invalid alpha = 1.74533 rad (100 deg): allowed 1 deg <= alpha <= 89 deg ...
        """
        return cls(
            N=N,
            alpha=finite("alpha", alpha_deg) * DEG,
            c=finite("c", c_mm) * MM,
            d=finite("d", d_mm) * MM,
            l=finite("l", l_mm) * MM,
            m=finite("m", m_mm) * MM,
            kM_hat=kM_hat,
            kS_hat=kS_hat,
            theta_M0=finite("theta_M0", theta_M0_deg) * DEG,
            theta_1=finite("theta_1", theta_1_deg) * DEG,
            theta_2=finite("theta_2", theta_2_deg) * DEG,
            main_fold_coefficient=main_fold_coefficient,
            crease_law=crease_law,
        )

    def replace(self, **changes: Any) -> "TMPDesign":
        """A copy with some parameters changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The parameters by their MODEL.md names, SI units."""
        return dataclasses.asdict(self)

    # -- geometry that defines the design (MODEL.md, "Design parameters") --------------------
    @property
    def main_fold_length(self) -> float:
        """Length of the main folds of a unit cell, l + m + c, m."""
        return self.l + self.m + self.c

    @property
    def sub_fold_length(self) -> float:
        """Length of a sub-fold, d / sin(alpha), m."""
        return self.d / ew.sin(self.alpha)

    @property
    def kM0(self) -> float:
        """Base main-fold torsional stiffness kM_hat (l + m + c), N m/rad."""
        return self.kM_hat * self.main_fold_length

    @property
    def kS0(self) -> float:
        """Base sub-fold torsional stiffness kS_hat d / sin(alpha), N m/rad."""
        return self.kS_hat * self.sub_fold_length

    # -- elementary functions of the parameters, that the kinematics ask for at every force evaluation
    @property
    def sin_alpha(self) -> float:
        """sin(alpha) (dimensionless)."""
        return ew.sin(self.alpha)

    @property
    def cos_alpha(self) -> float:
        """cos(alpha) (dimensionless)."""
        return ew.cos(self.alpha)

    @property
    def sin_theta_M0(self) -> float:
        """sin(theta_M0) of the resting state (dimensionless)."""
        return ew.sin(self.theta_M0)

    @property
    def stack_length(self) -> float:
        """N d, the height of the stack of unit cells at theta_M = 90 deg, m."""
        return self.N * self.d

    @property
    def inverse_stack_length(self) -> float:
        """1 / (N d), 1/m (eq. 2 multiplies by it)."""
        return 1.0 / self.stack_length

    @property
    def resting_height(self) -> float:
        """Resting height H0 = N d sin(theta_M0), m."""
        return self.N * self.d * ew.sin(self.theta_M0)

    @property
    def full_stretch_compression(self) -> float:
        """Compression at full stretch (theta_M = 90 deg), -N d (1 - sin theta_M0), m (negative)."""
        return -self.N * self.d * (1.0 - ew.sin(self.theta_M0))

    @property
    def full_fold_compression(self) -> float:
        """Compression when fully folded (theta_M = 0 deg), N d sin(theta_M0), m."""
        return self.resting_height


DESIGN_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(TMPDesign))
"""The design's parameters in their one order, the dataclass's fields: the design part of the
parameter vector (:data:`tmpjump.model.jumper.PARAMETER_ORDER`)."""
DESIGN_REALS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(TMPDesign) if f.type == "float")
"""The real-valued design parameters (all but the cell count ``N`` and the ``crease_law`` choice)."""
