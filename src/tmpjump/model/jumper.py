"""The validated jumping experiment: a TMP bellow between two end masses, released from a compression.

An immutable dataclass in SI units, validated at construction against the limits of MODEL.md; its
derived quantities (F_max, U, k_eq, R_n, C, folding ratio) come from :mod:`tmpjump.model.bellow_force`,
:mod:`tmpjump.model.damping` and :mod:`tmpjump.model.kinematics`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property
from typing import Any

from tmpjump.errors import InvalidParameterError
from tmpjump.model import kinematics
from tmpjump.model.bellow_force import force, nonlinearity_ratio, stored_energy
from tmpjump.model.damping import damping_coefficient
from tmpjump.model.design import DESIGN_FIELDS, LIFTOFF_CRITERIA, STANDARD_GRAVITY, LiftoffCriterion, TMPDesign
from tmpjump.model.bounds import check_bound
from tmpjump.model.parameter_checks import choice, finite, open_interval
from tmpjump.units import GRAM, MM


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
        # each value inside its physical bounds (tmpjump.model.bounds), then u_max < N d sin(theta_M0)
        for name in EXPERIMENT_REALS:
            set_(self, name, check_bound(name, getattr(self, name)))
        top = self.design.full_fold_compression
        set_(self, "u_max", open_interval(
            "u_max", self.u_max, 0.0, top, "mm",
            f"0 < u_max < N d sin(theta_M0) = {top / MM:.6g} mm (the fully folded bellow)"))
        set_(self, "liftoff", choice("liftoff", self.liftoff, LIFTOFF_CRITERIA))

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
        """Build a jumper from masses in grams and a compression in mm or a folding ratio.

        Examples
        --------
        >>> from tmpjump import Jumper, preset_design
        >>> jumper = Jumper.from_user_units(preset_design("nonlinear"), eta=0.88, m1_g=17.7, m2_g=17.7,
        ...                                 compression_mm=110)
        >>> round(jumper.u_max, 3), round(jumper.folding_ratio, 3)   # m, R_F
        (0.11, 0.693)
        """
        u_max = compression_from(design, compression_mm=compression_mm, folding_ratio=folding_ratio)
        return cls(design=design, eta=eta, m1=finite("m1", m1_g) * GRAM, m2=finite("m2", m2_g) * GRAM,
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
        return float(force(self.design, self.u_max))

    @cached_property
    def stored_energy(self) -> float:
        """Energy stored at the release compression, U(u_max), J."""
        return float(stored_energy(self.design, self.u_max))

    @cached_property
    def k_eq(self) -> float:
        """Stiffness of the equivalent linear spring, F(u_max)/u_max, N/m."""
        return self.F_max / self.u_max

    @cached_property
    def R_n(self) -> float:
        """Nonlinearity ratio U(u_max) / (F(u_max) u_max / 2)."""
        return float(nonlinearity_ratio(self.design, self.u_max))

    @cached_property
    def C(self) -> float:
        """Equivalent viscous damping coefficient between the masses (eqs. 12-13), N s/m."""
        return float(damping_coefficient(self.eta, self.k_eq, self.m1, self.m2))

    @property
    def folding_ratio(self) -> float:
        """Folding ratio R_F at the release compression (eq. 7)."""
        return float(kinematics.folding_ratio(kinematics.theta_M(self.design, self.u_max)))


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
        return finite("u_max", compression_mm) * MM
    return kinematics.compression_for_folding_ratio(design, finite("folding_ratio", folding_ratio))


EXPERIMENT_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(Jumper) if f.name != "design")
"""The experiment's parameters in the order of the dataclass's fields."""
EXPERIMENT_REALS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(Jumper) if f.type == "float")
"""The real-valued experiment parameters (all but the ``liftoff`` choice)."""
PARAMETER_ORDER: tuple[str, ...] = DESIGN_FIELDS + EXPERIMENT_FIELDS
"""The one order of a jumper's parameters: the design's fields, then the experiment's. The batch
arrays, the C library's parameter vector (its enum ``TMP_P_*`` is generated from this list by
:mod:`tmpjump.native.parameter_header`) and the FMUs' parameter rows follow it."""
