"""Many designs at once: TMP designs and jumpers whose parameters are NumPy arrays.

A :class:`DesignBatch` holds n validated :class:`~tmpjump.model.design.TMPDesign` s as one array per
parameter; a :class:`JumperBatch` does the same for :class:`~tmpjump.model.jumper.Jumper` s. The
physics functions of :mod:`tmpjump.model.kinematics`, :mod:`tmpjump.model.bellow_force` and
:mod:`tmpjump.model.damping` accept them in place of a single design, with ``u`` an array of n
compressions (one per design, or anything that broadcasts against shape (n,)): the physics
is written once and evaluated for every design in one vectorised call.

Every design is validated one at a time (by constructing its ``TMPDesign`` / ``Jumper``)
before it joins a batch; a batch never holds an invalid design. All designs of a batch share
the discrete options (``crease_law``, ``liftoff``); :func:`group_by_options` splits a list
of jumpers accordingly.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cached_property
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from tmpjump.model.damping import damping_coefficient
from tmpjump.model.design import DESIGN_REALS, TMPDesign
from tmpjump.model.jumper import EXPERIMENT_REALS, Jumper
from tmpjump.errors import InvalidParameterError
from tmpjump.model.bellow_force import force, nonlinearity_ratio, stored_energy

FloatArray = NDArray[np.float64]
IndexArray = NDArray[np.intp]

# the numeric parameters, one array each, in the one parameter order (tmpjump.model.jumper.PARAMETER_ORDER)
_DESIGN_ARRAYS = ("N",) + DESIGN_REALS
_JUMPER_ARRAYS = EXPERIMENT_REALS


# eq=False: compared and hashed by identity, so that the physics' per-design caches
# (functools.lru_cache on the crease objects) accept a batch like a single design.
def _common_option(items: Sequence[Any], kind: type, noun: str, option: str, label: str) -> str:
    """The one value of ``option`` that all ``items`` (a non-empty sequence of ``kind``) share.

    Raises
    ------
    InvalidParameterError
        If the sequence is empty, holds something else than ``kind``, or mixes values of ``option``.
    """
    if len(items) == 0:
        raise InvalidParameterError(f"{noun}s", "an empty list", f"at least one {noun}")
    for item in items:
        if not isinstance(item, kind):
            raise InvalidParameterError(f"{noun}s", repr(item), f"a sequence of {kind.__name__}")
    values = {getattr(item, option) for item in items}
    if len(values) > 1:
        raise InvalidParameterError(option, sorted(values), f"one {label} per batch "
                                    f"(split the {noun}s with group_by_options)")
    return values.pop()


@dataclass(frozen=True, eq=False)
class DesignBatch:
    """n TMP designs, one array of shape (n,) per parameter (SI, as :class:`TMPDesign`).

    Build it with :meth:`from_designs`; the geometric properties (``kM0``, ``kS0``,
    ``resting_height``, ...) are those of :class:`TMPDesign`, evaluated element-wise.
    """

    N: FloatArray
    alpha: FloatArray
    c: FloatArray
    d: FloatArray
    l: FloatArray  # noqa: E741  (the paper's name)
    m: FloatArray
    kM_hat: FloatArray
    kS_hat: FloatArray
    theta_M0: FloatArray
    theta_1: FloatArray
    theta_2: FloatArray
    main_fold_coefficient: FloatArray
    crease_law: str = "secant"

    @classmethod
    def from_designs(cls, designs: Sequence[TMPDesign]) -> "DesignBatch":
        """Stack validated designs (all with the same crease law) into a batch.

        Raises
        ------
        InvalidParameterError
            If the list is empty, holds something else than a TMPDesign, or mixes crease laws.
        """
        law = _common_option(designs, TMPDesign, "design", "crease_law", "crease law")
        arrays = {name: np.array([float(getattr(d, name)) for d in designs]) for name in _DESIGN_ARRAYS}
        return cls(**arrays, crease_law=law)

    def __len__(self) -> int:
        return int(self.N.size)

    def take(self, index: IndexArray) -> "DesignBatch":
        """The sub-batch of the designs at ``index`` (an integer array)."""
        return DesignBatch(**{name: getattr(self, name)[index] for name in _DESIGN_ARRAYS},
                           crease_law=self.crease_law)

    def design(self, i: int) -> TMPDesign:
        """Design ``i`` as a (validated) :class:`TMPDesign`."""
        values = {name: float(getattr(self, name)[i]) for name in _DESIGN_ARRAYS}
        values["N"] = int(values["N"])
        return TMPDesign(**values, crease_law=self.crease_law)  # type: ignore[arg-type]

    # The formulas are TMPDesign's own (no second copy); cached because the integrator asks
    # for them at every force evaluation.
    main_fold_length = cached_property(TMPDesign.main_fold_length.fget)  # type: ignore[attr-defined]
    sub_fold_length = cached_property(TMPDesign.sub_fold_length.fget)  # type: ignore[attr-defined]
    kM0 = cached_property(TMPDesign.kM0.fget)  # type: ignore[attr-defined]
    kS0 = cached_property(TMPDesign.kS0.fget)  # type: ignore[attr-defined]
    resting_height = cached_property(TMPDesign.resting_height.fget)  # type: ignore[attr-defined]
    full_stretch_compression = cached_property(TMPDesign.full_stretch_compression.fget)  # type: ignore
    full_fold_compression = cached_property(TMPDesign.full_fold_compression.fget)  # type: ignore
    sin_alpha = cached_property(TMPDesign.sin_alpha.fget)  # type: ignore[attr-defined]
    cos_alpha = cached_property(TMPDesign.cos_alpha.fget)  # type: ignore[attr-defined]
    sin_theta_M0 = cached_property(TMPDesign.sin_theta_M0.fget)  # type: ignore[attr-defined]
    stack_length = cached_property(TMPDesign.stack_length.fget)  # type: ignore[attr-defined]
    inverse_stack_length = cached_property(TMPDesign.inverse_stack_length.fget)  # type: ignore[attr-defined]


@dataclass(frozen=True, eq=False)
class JumperBatch:
    """n jumping experiments: a :class:`DesignBatch` and one array per jumper parameter (SI).

    The derived quantities (``H0``, ``F_max``, ``stored_energy``, ``k_eq``, ``R_n``, ``C``) are
    computed by the physics functions, element-wise, like the cached properties of :class:`Jumper`.
    """

    design: DesignBatch
    eta: FloatArray
    m1: FloatArray
    m2: FloatArray
    u_max: FloatArray
    g: FloatArray
    liftoff: str = "contact-force"

    @classmethod
    def from_jumpers(cls, jumpers: Sequence[Jumper]) -> "JumperBatch":
        """Stack validated jumpers (same crease law and lift-off criterion) into a batch."""
        criterion = _common_option(jumpers, Jumper, "jumper", "liftoff", "lift-off criterion")
        arrays = {name: np.array([float(getattr(j, name)) for j in jumpers]) for name in _JUMPER_ARRAYS}
        return cls(design=DesignBatch.from_designs([j.design for j in jumpers]), **arrays, liftoff=criterion)

    def __len__(self) -> int:
        return int(self.eta.size)

    def take(self, index: IndexArray) -> "JumperBatch":
        """The sub-batch at ``index``; derived quantities already computed are carried over."""
        out = JumperBatch(design=self.design.take(index),
                          **{name: getattr(self, name)[index] for name in _JUMPER_ARRAYS},
                          liftoff=self.liftoff)
        known = {f.name for f in fields(self)}
        for name, value in self.__dict__.items():  # cached_property values
            if name not in known and isinstance(value, np.ndarray):
                out.__dict__[name] = value[index]
        return out

    def jumper(self, i: int) -> Jumper:
        """Jumper ``i`` as a (validated) :class:`Jumper`."""
        return Jumper(design=self.design.design(i), eta=float(self.eta[i]), m1=float(self.m1[i]),
                      m2=float(self.m2[i]), u_max=float(self.u_max[i]), g=float(self.g[i]),
                      liftoff=self.liftoff)  # type: ignore[arg-type]

    @property
    def H0(self) -> FloatArray:
        """Resting heights, m."""
        return self.design.resting_height

    @cached_property
    def F_max(self) -> FloatArray:
        """F(u_max) of every design, N."""
        return force(self.design, self.u_max)

    @cached_property
    def stored_energy(self) -> FloatArray:
        """U(u_max) of every design, J."""
        return stored_energy(self.design, self.u_max)

    @cached_property
    def k_eq(self) -> FloatArray:
        """Equivalent linear stiffness F(u_max)/u_max, N/m."""
        return self.F_max / self.u_max

    @cached_property
    def R_n(self) -> FloatArray:
        """Nonlinearity ratio U(u_max) / (F(u_max) u_max / 2)."""
        return np.asarray(nonlinearity_ratio(self.design, self.u_max), dtype=float)

    @cached_property
    def C(self) -> FloatArray:
        """Damping coefficients (eqs. 12-13), N s/m."""
        return np.asarray(damping_coefficient(self.eta, self.k_eq, self.m1, self.m2), dtype=float)


def group_by_options(jumpers: Sequence[Jumper]) -> dict[tuple[str, str], IndexArray]:
    """Indices of the jumpers that share a (crease_law, liftoff) pair, in first-seen order."""
    groups: dict[tuple[str, str], list[int]] = {}
    for i, j in enumerate(jumpers):
        groups.setdefault((j.design.crease_law, j.liftoff), []).append(i)
    return {key: np.asarray(idx, dtype=np.intp) for key, idx in groups.items()}

