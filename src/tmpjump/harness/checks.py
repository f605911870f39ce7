"""Check rows: one measured number against one threshold, pass or fail.

Every check of the harness is a :class:`Check`. A check whose measurement could not be made
(the FMU refused a call, a run did not finish) has ``measured = nan`` and fails, with the
reason in ``detail``: a harness that cannot measure something never reports it as passed.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Iterable, Sequence


@dataclass(frozen=True)
class Check:
    """One row of the report.

    Attributes
    ----------
    subject : str
        What was checked, e.g. ``"fmi2/TMPJumper"`` or ``"cosim"``.
    group : str
        ``static``, ``reference``, ``linear`` or ``cosim``.
    name : str
        What was measured, e.g. ``"nonlinear CS 10 ms: airtime rel. error"``.
    measured : float
        The measured value (nan if it could not be measured).
    threshold : float
        The limit: the check passes if ``measured <= threshold`` (relation ``<=``) or
        ``measured >= threshold`` (relation ``>=``).
    unit : str
        Unit of measured and threshold (``"s"``, ``"m"``, ``""`` for ratios and counts).
    relation : str
        ``"<="`` or ``">="``.
    detail : str
        Free text: what went wrong, or where the number comes from.
    """

    subject: str
    group: str
    name: str
    measured: float
    threshold: float
    unit: str = ""
    relation: str = "<="
    detail: str = ""

    @property
    def passed(self) -> bool:
        m = float(self.measured)
        if not math.isfinite(m):
            return False
        return m <= self.threshold if self.relation == "<=" else m >= self.threshold

    @property
    def verdict(self) -> str:
        return "PASS" if self.passed else "FAIL"

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["measured"] = float(self.measured) if math.isfinite(float(self.measured)) else None
        out["passed"] = self.passed
        return out


def at_most(subject: str, group: str, name: str, measured: float, threshold: float, unit: str = "",
            detail: str = "") -> Check:
    """A check that passes if ``measured <= threshold``."""
    return Check(subject, group, name, float(measured), float(threshold), unit, "<=", detail)


def at_least(subject: str, group: str, name: str, measured: float, threshold: float, unit: str = "",
             detail: str = "") -> Check:
    """A check that passes if ``measured >= threshold``."""
    return Check(subject, group, name, float(measured), float(threshold), unit, ">=", detail)


def not_measured(subject: str, group: str, names: Iterable[str], thresholds: Sequence[float] | float,
                 reason: str, unit: str = "") -> list[Check]:
    """Failed rows for measurements that could not be made, with the reason."""
    names = list(names)
    limits = [thresholds] * len(names) if isinstance(thresholds, (int, float)) else list(thresholds)
    return [Check(subject, group, n, math.nan, float(t), unit, "<=", reason) for n, t in zip(names, limits)]


def failed(checks: Iterable[Check]) -> list[Check]:
    """The rows that did not pass."""
    return [c for c in checks if not c.passed]


def relative_error(value: float, reference: float, floor: float = 0.0) -> float:
    """|value - reference| / max(|reference|, floor)."""
    scale = max(abs(reference), floor)
    if scale == 0.0:
        return abs(value - reference)
    return abs(value - reference) / scale
