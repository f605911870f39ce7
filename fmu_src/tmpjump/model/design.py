"""The validated parameter objects: one TMP bellow design and one jumping experiment.

Both are immutable dataclasses in SI units (m, kg, rad, N/rad). They are validated
once, at construction, against the limits of MODEL.md ("Limits"); every rejected
value raises :class:`~tmpjump.errors.InvalidParameterError` naming the parameter,
its value and the allowed range. Constructors taking mm / deg / g exist for the
edge of the package (CLI, scripts).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

from tmpjump.model import elementwise as ew
from tmpjump.errors import InvalidParameterError
from tmpjump.units import DEG, GRAM, MM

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


def _finite(name: str, value: Any, shown: str | None = None) -> float:
    """Return ``value`` as a float, rejecting bools, non-numbers, NaN and inf."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidParameterError(name, value, "a real number")
    x = float(value)
    if not math.isfinite(x):
        raise InvalidParameterError(name, value, "a finite number (not NaN or inf)")
    return x


def _show(value: float, unit: str) -> str:
    """Format an SI value together with its user-facing unit for error messages."""
    if unit == "deg":
        return f"{value:.6g} rad ({value / DEG:.6g} deg)"
    if unit == "mm":
        return f"{value:.6g} m ({value / MM:.6g} mm)"
    if unit == "g":
        return f"{value:.6g} kg ({value / GRAM:.6g} g)"
    return f"{value:.6g}" + (f" {unit}" if unit else "")


def _positive(name: str, value: Any, unit: str = "") -> float:
    x = _finite(name, value)
    if x <= 0.0:
        raise InvalidParameterError(name, _show(x, unit), f"{name} > 0")
    return x


def _open_interval(name: str, value: Any, lo: float, hi: float, unit: str, allowed: str) -> float:
    x = _finite(name, value)
    if not lo < x < hi:
        raise InvalidParameterError(name, _show(x, unit), allowed)
    return x


def _cell_count(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidParameterError("N", value, "an integer number of unit cells N >= 1")
    x = float(value)
    if not math.isfinite(x) or x != round(x) or x < 1:
        raise InvalidParameterError("N", value, "an integer number of unit cells N >= 1")
    return int(round(x))


def _choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise InvalidParameterError(name, value, "one of " + ", ".join(repr(c) for c in choices))
    return str(value)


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
        half_pi = math.pi / 2
        set_ = object.__setattr__  # frozen: normalise the validated values once
        set_(self, "N", _cell_count(self.N))
        set_(self, "alpha", _open_interval("alpha", self.alpha, 0.0, half_pi, "deg", "0 deg < alpha < 90 deg"))
        for name in ("c", "d", "l", "m"):
            set_(self, name, _positive(name, getattr(self, name), "mm"))
        for name in ("kM_hat", "kS_hat"):
            set_(self, name, _positive(name, getattr(self, name), "N/rad"))
        set_(self, "theta_M0", _open_interval(
            "theta_M0", self.theta_M0, 0.0, half_pi, "deg", "0 deg < theta_M0 < 90 deg"))
        set_(self, "theta_1", _open_interval(
            "theta_1", self.theta_1, 0.0, half_pi, "deg", "0 deg < theta_1 < theta_2 < 90 deg"))
        set_(self, "theta_2", _open_interval(
            "theta_2", self.theta_2, self.theta_1, half_pi, "deg",
            f"theta_1 ({self.theta_1 / DEG:.6g} deg) < theta_2 < 90 deg"))
        set_(self, "main_fold_coefficient", _positive("main_fold_coefficient", self.main_fold_coefficient))
        set_(self, "crease_law", _choice("crease_law", self.crease_law, CREASE_LAWS))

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
        """Build a design from angles in degrees and lengths in millimetres."""
        return cls(
            N=N,
            alpha=_finite("alpha", alpha_deg) * DEG,
            c=_finite("c", c_mm) * MM,
            d=_finite("d", d_mm) * MM,
            l=_finite("l", l_mm) * MM,
            m=_finite("m", m_mm) * MM,
            kM_hat=kM_hat,
            kS_hat=kS_hat,
            theta_M0=_finite("theta_M0", theta_M0_deg) * DEG,
            theta_1=_finite("theta_1", theta_1_deg) * DEG,
            theta_2=_finite("theta_2", theta_2_deg) * DEG,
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


@dataclass(frozen=True)
class Jumper:
    """A jumping experiment: a TMP bellow between two end masses (MODEL.md, "Jump dynamics").

    Parameters
    ----------
    design : TMPDesign
        The bellow.
    eta : float
        Efficiency ratio E_release / E_compress, in (0, 1]; sets the damping (eqs. 12-13).
    m1, m2 : float
        Lower and upper end mass, kg, > 0.
    u_max : float
        Compression before release, m, inside (0, N d sin theta_M0).
    g : float
        Gravitational acceleration, m/s^2, > 0.
    liftoff : {"contact-force", "spring-only"}
        Lift-off criterion: the ground reaction (spring plus damper) falls to zero (default), or the
        paper's wording, the spring's pull alone exceeds m1 g.
    """

    design: TMPDesign
    eta: float
    m1: float
    m2: float
    u_max: float
    g: float = STANDARD_GRAVITY
    liftoff: LiftoffCriterion = "contact-force"

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if not isinstance(self.design, TMPDesign):
            raise InvalidParameterError("design", self.design, "a TMPDesign")
        eta = _finite("eta", self.eta)
        if not 0.0 < eta <= 1.0:
            raise InvalidParameterError("eta", eta, "0 < eta <= 1")
        set_(self, "eta", eta)
        set_(self, "m1", _positive("m1", self.m1, "g"))
        set_(self, "m2", _positive("m2", self.m2, "g"))
        set_(self, "g", _positive("g", self.g, "m/s^2"))
        top = self.design.full_fold_compression
        set_(self, "u_max", _open_interval(
            "u_max", self.u_max, 0.0, top, "mm",
            f"0 < u_max < N d sin(theta_M0) = {top / MM:.6g} mm (the fully folded bellow)"))
        set_(self, "liftoff", _choice("liftoff", self.liftoff, LIFTOFF_CRITERIA))

    @classmethod
    def from_user_units(
        cls,
        design: TMPDesign,
        *,
        eta: float,
        m1_g: float,
        m2_g: float,
        compression_mm: float | None = None,
        folding_ratio: float | None = None,
        g: float = STANDARD_GRAVITY,
        liftoff: LiftoffCriterion = "contact-force",
    ) -> "Jumper":
        """Build a jumper from masses in grams and a compression in mm or a folding ratio."""
        u_max = compression_from(design, compression_mm=compression_mm, folding_ratio=folding_ratio)
        return cls(design=design, eta=eta, m1=_finite("m1", m1_g) * GRAM, m2=_finite("m2", m2_g) * GRAM,
                   u_max=u_max, g=g, liftoff=liftoff)

    @classmethod
    def from_folding_ratio(cls, design: TMPDesign, folding_ratio: float, **kwargs: Any) -> "Jumper":
        """Build a jumper whose compression u_max gives the folding ratio R_F (eq. 7)."""
        return cls(design=design, u_max=compression_from(design, folding_ratio=folding_ratio), **kwargs)

    def replace(self, **changes: Any) -> "Jumper":
        """A copy with some parameters changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The design's and the experiment's parameters in one flat dict, MODEL.md names, SI."""
        out = self.design.to_dict()
        out.update(eta=self.eta, m1=self.m1, m2=self.m2, u_max=self.u_max, g=self.g, liftoff=self.liftoff)
        return out

    # -- derived quantities (formulas live in force.py and damping.py) ------------------------
    @property
    def H0(self) -> float:
        """Resting height of the bellow, m."""
        return self.design.resting_height

    @cached_property
    def F_max(self) -> float:
        """Bellow force at the release compression, F(u_max), N."""
        from tmpjump.model.bellow_force import force

        return float(force(self.design, self.u_max))

    @cached_property
    def stored_energy(self) -> float:
        """Energy stored at the release compression, U(u_max), J."""
        from tmpjump.model.bellow_force import stored_energy

        return float(stored_energy(self.design, self.u_max))

    @cached_property
    def k_eq(self) -> float:
        """Stiffness of the equivalent linear spring, F(u_max)/u_max, N/m."""
        return self.F_max / self.u_max

    @cached_property
    def R_n(self) -> float:
        """Nonlinearity ratio U(u_max) / (F(u_max) u_max / 2)."""
        from tmpjump.model.bellow_force import nonlinearity_ratio

        return float(nonlinearity_ratio(self.design, self.u_max))

    @cached_property
    def C(self) -> float:
        """Equivalent viscous damping coefficient between the masses (eqs. 12-13), N s/m."""
        from tmpjump.model.damping import damping_coefficient

        return damping_coefficient(self.eta, self.k_eq, self.m1, self.m2)

    @property
    def folding_ratio(self) -> float:
        """Folding ratio R_F at the release compression (eq. 7)."""
        from tmpjump.model.kinematics import folding_ratio, theta_M

        return float(folding_ratio(theta_M(self.design, self.u_max)))


def compression_from(
    design: TMPDesign, *, compression_mm: float | None = None, folding_ratio: float | None = None
) -> float:
    """The release compression u_max, m, from exactly one of a compression in mm or a folding ratio.

    Raises
    ------
    InvalidParameterError
        If both or neither are given, or the folding ratio is outside the compressive range.
    """
    if (compression_mm is None) == (folding_ratio is None):
        raise InvalidParameterError(
            "compression", f"compression_mm={compression_mm}, folding_ratio={folding_ratio}",
            "exactly one of a compression (mm) or a folding ratio R_F")
    if compression_mm is not None:
        return _finite("u_max", compression_mm) * MM
    from tmpjump.model.kinematics import compression_for_folding_ratio

    return compression_for_folding_ratio(design, _finite("folding_ratio", folding_ratio))
