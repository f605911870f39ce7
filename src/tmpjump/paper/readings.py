"""Named readings of the model: the printed equations and the alternatives of MODEL.md.

The printed equations with the printed parameters do not reproduce both rows of the paper's
jumping table with one reading. These are the readings the project reports side by side; each
is a set of design-option overrides applied to a preset's design.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from tmpjump.model.jumper import Jumper
from tmpjump.model.presets import preset_design, preset_jumper
from tmpjump.units import DEG


@dataclass(frozen=True)
class Reading:
    """A named set of model options (TMPDesign field overrides, SI)."""

    key: str
    label: str
    overrides: dict[str, Any] = field(default_factory=dict)

    def jumper(self, preset: str) -> Jumper:
        """The preset's jumper with this reading's model options."""
        design = preset_design(preset).replace(**self.overrides)
        return preset_jumper(preset, design=design)


READINGS: tuple[Reading, ...] = (
    Reading("printed", "printed model (theta_M0 = 60 deg, secant crease law, A_M = 32)"),
    Reading("tangent-52", "theta_M0 = 52 deg with the tangent crease law",
            {"theta_M0": 52.0 * DEG, "crease_law": "tangent"}),
    Reading("main-fold-8", "main_fold_coefficient A_M = 8", {"main_fold_coefficient": 8.0}),
)
"""The printed model first (the defaults), then the alternatives named in MODEL.md."""


def reading(key: str) -> Reading:
    """The reading called ``key``."""
    from tmpjump.errors import InvalidParameterError

    for r in READINGS:
        if r.key == key:
            return r
    raise InvalidParameterError("reading", key, "one of " + ", ".join(r.key for r in READINGS))
