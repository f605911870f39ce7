"""The harness's check rows (tmpjump.harness.checks) decide pass and fail at their boundaries: a
value at the threshold passes, an unmeasured one (NaN) fails in either direction, the JSON form
says the same, and relative errors use their floor."""

from __future__ import annotations

import math

from tmpjump.harness.checks import Check, at_least, at_most, failed, not_measured, relative_error


def test_the_threshold_itself_passes_in_both_directions() -> None:
    assert at_most("s", "g", "n", 1.0, 1.0).passed and not at_most("s", "g", "n", 1.0 + 1e-12, 1.0).passed
    assert at_least("s", "g", "n", 2.0, 2.0).passed and not at_least("s", "g", "n", 2.0 - 1e-12, 2.0).passed
    assert at_least("s", "g", "n", 3.0, 2.0).passed and not at_most("s", "g", "n", 3.0, 2.0).passed


def test_an_unmeasured_value_never_passes() -> None:
    for relation in ("<=", ">="):
        for value in (math.nan, math.inf, -math.inf):
            row = Check("s", "g", "n", value, 1.0, relation=relation)
            assert not row.passed and row.verdict == "FAIL"
            assert row.to_dict()["passed"] is False and row.to_dict()["measured"] is None
    rows = not_measured("fmu", "cosim", ["a", "b"], [1.0, 2.0], "the FMU refused")
    assert [r.threshold for r in rows] == [1.0, 2.0] and all(math.isnan(r.measured) for r in rows)
    assert failed(rows) == rows and all(r.detail == "the FMU refused" for r in rows)


def test_failed_lists_only_the_failures_and_to_dict_agrees() -> None:
    good, bad = at_most("s", "g", "good", 0.5, 1.0), at_most("s", "g", "bad", 1.5, 1.0)
    assert failed([good, bad]) == [bad]
    assert good.to_dict()["passed"] is True and bad.to_dict()["passed"] is False
    assert good.to_dict()["measured"] == 0.5


def test_relative_error_uses_its_floor() -> None:
    assert relative_error(1.1, 1.0) == 0.10000000000000009
    assert relative_error(1e-9, 0.0, floor=1e-3) == 1e-9 / 1e-3
    assert relative_error(2e-6, 1e-6, floor=1e-3) == 1e-6 / 1e-3
    assert relative_error(3.0, 0.0) == 3.0
