"""The paper's one-at-a-time parametric study (Section 4): its rows and the trends they show.

For each value of one parameter of the ``parametric-base`` design, at R_F = 0.75: the TMP
jump, the equivalent linear jump, their ratios, and R_n (computed by
:func:`tmpjump.studies.sweep.one_at_a_time_rows`). A design that fails (a fold limit, no lift-off) is a
row with its reason. Trends are classified from the computed values.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np


STUDY_VALUES: dict[str, tuple[float, ...]] = {
    "N": (6, 7, 8, 9, 10),
    "d_mm": (20.0, 25.0, 30.0, 35.0, 40.0),
    "alpha_deg": (30.0, 40.0, 50.0, 60.0, 70.0),
}
"""The swept values inside the bounds of Table 2 (user units)."""

FLAT_TOLERANCE = 0.01
"""A series whose spread (max - min) / mean is below this is called 'flat'."""


@dataclass(frozen=True)
class StudyRow:
    """One design of a one-at-a-time study (SI; NaN where it failed, with ``error`` set)."""

    parameter: str
    value: float
    airtime: float
    clearance: float
    airtime_linear: float
    clearance_linear: float
    R_n: float
    F_max: float
    error: str = ""

    @property
    def airtime_ratio(self) -> float:
        return self.airtime / self.airtime_linear

    @property
    def clearance_ratio(self) -> float:
        return self.clearance / self.clearance_linear


def classify(series: Sequence[float], flat_tolerance: float = FLAT_TOLERANCE) -> str:
    """'rises', 'falls', 'flat' (spread below the tolerance), 'mixed', or 'failed' (NaNs)."""
    y = np.asarray(series, dtype=float)
    if y.size < 2 or not np.all(np.isfinite(y)):
        return "failed"
    if (y.max() - y.min()) / abs(y.mean()) < flat_tolerance:
        return "flat"
    dy = np.diff(y)
    if np.all(dy > 0):
        return "rises"
    if np.all(dy < 0):
        return "falls"
    return "mixed"
