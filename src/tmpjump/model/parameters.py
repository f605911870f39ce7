"""What the physics functions read: one design (floats) or a batch of designs (arrays), as Protocols.

The model functions of :mod:`tmpjump.model` are written once and evaluated either for one
:class:`~tmpjump.model.design.TMPDesign` / :class:`~tmpjump.model.jumper.Jumper` (every parameter a
float) or for a :class:`~tmpjump.model.design_batch.DesignBatch` / ``JumperBatch`` (every parameter a
NumPy array over designs); these Protocols say so to the type checker. SI units throughout.
"""

from __future__ import annotations

from typing import Protocol, Union

import numpy as np
from numpy.typing import NDArray

Value = Union[float, NDArray[np.float64]]
"""A parameter of one design (float) or of a batch of designs (array over designs)."""


class BellowParameters(Protocol):
    """A TMP bellow's parameters (MODEL.md "Parameters") and its derived geometry."""

    @property
    def N(self) -> Value: ...  # unit cells
    @property
    def alpha(self) -> Value: ...  # rad
    @property
    def c(self) -> Value: ...  # m
    @property
    def d(self) -> Value: ...  # m
    @property
    def l(self) -> Value: ...  # noqa: E741,E704  m (the paper's name)
    @property
    def m(self) -> Value: ...  # m
    @property
    def kM_hat(self) -> Value: ...  # N/rad per unit length
    @property
    def kS_hat(self) -> Value: ...  # N/rad per unit length
    @property
    def theta_M0(self) -> Value: ...  # rad
    @property
    def theta_1(self) -> Value: ...  # rad
    @property
    def theta_2(self) -> Value: ...  # rad
    @property
    def main_fold_coefficient(self) -> Value: ...
    @property
    def crease_law(self) -> str: ...
    @property
    def kM0(self) -> Value: ...  # N/rad
    @property
    def kS0(self) -> Value: ...  # N/rad

    @property
    def sin_alpha(self) -> Value: ...

    @property
    def cos_alpha(self) -> Value: ...

    @property
    def sin_theta_M0(self) -> Value: ...

    @property
    def stack_length(self) -> Value: ...  # m, N d
    @property
    def inverse_stack_length(self) -> Value: ...  # 1/m, 1 / (N d)
    @property
    def full_stretch_compression(self) -> Value: ...  # m (negative)
    @property
    def full_fold_compression(self) -> Value: ...  # m
