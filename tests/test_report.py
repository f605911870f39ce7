"""The paper-reproduction report: honest rows, the parametric trends, figures on disk."""

from __future__ import annotations

import re

import pytest

from tmpjump.paper import published as paper
from tmpjump.paper.readings import READINGS, reading
from tmpjump.report.paper_report import paper_comparison, trend_checks, write_comparisons, write_paper_report
from tmpjump.paper.trends import classify

from helpers import relative_error
import oracle_model as oracle


@pytest.fixture(scope="module")
def printed():
    """The printed model's comparison with the full one-at-a-time study of N, d and alpha."""
    return paper_comparison(reading("printed"), trends=True)


def test_paper_trends_the_printed_model_shows(printed) -> None:
    """Section 4: airtime and clearance rise with N and d, fall with alpha; every TMP beats its spring."""
    t = printed.trends
    for param, direction in (("N", "rises"), ("d_mm", "rises"), ("alpha_deg", "falls")):
        for metric in ("airtime", "clearance"):
            assert classify([getattr(r, metric) for r in t[param]]) == direction, (param, metric)
    assert all(r.airtime_ratio > 1 and r.clearance_ratio > 1 and r.R_n > 1 for rows in t.values() for r in rows)
    assert classify([r.R_n for r in t["alpha_deg"]]) == "rises"  # "a higher alpha gives a higher R_n"
    assert classify([r.F_max for r in t["alpha_deg"]]) == "falls"  # "... but a smaller reaction force"
    assert classify([r.R_n for r in t["N"]]) == "flat"  # "N ... will not affect the nonlinearity ratio"


def test_trends_the_model_does_not_show_are_reported_not_forced(printed, tmp_path) -> None:
    checks = trend_checks(printed.trends)
    misses = [c for c in checks if not c[4]]
    path = write_comparisons([printed], tmp_path)
    text = path.read_text()
    for param, metric, expected, got, _ in misses:
        assert re.search(rf"\| {re.escape(param)} \| {metric} \| {re.escape(expected)} \| {re.escape(got)} \| \*\*no\*\* \|",
                         text), (param, metric)
        assert f"trend of {metric} with {param}" in text  # listed in the summary


def test_rows_against_oracle_and_paper(printed) -> None:
    rows = {r.quantity: r for r in printed.jumping + printed.prototypes + printed.baseline}
    for name in ("nonlinear", "linear"):
        ref = oracle.jump(oracle.PRESETS[name])
        assert relative_error(rows[f"{name}: airtime"].model, ref["airtime"]) < 1e-6
        assert relative_error(rows[f"{name}: clearance"].model, ref["clearance"] * 1e3) < 1e-6
        assert rows[f"{name}: airtime"].paper == paper.JUMP_ANALYTICAL[name].airtime
    # the printed model does not reproduce the linear prototype: the report must say so
    assert rows["linear: airtime"].reproduced is False
    assert rows["F_max linear / F_max nonlinear"].model > 3
    assert rows["main-fold length l + m + c"].reproduced is True
    assert rows["main-fold share of F at R_F = 0.75"].model > 0.5
    assert rows["R_n of the sub-fold part"].model > rows["R_n of the main-fold part"].model


def test_report_file_has_every_reading_and_its_figures(tmp_path) -> None:
    path = write_paper_report(tmp_path, trends=False)
    text = path.read_text()
    for r in READINGS:
        assert f"## Reading `{r.key}`" in text
        for fig in (f"baseline_{r.key}.png", f"force_curves_{r.key}.png", f"jump_nonlinear_{r.key}.png", f"jump_linear_{r.key}.png"):
            assert (tmp_path / fig).stat().st_size > 1000
            assert f"]({fig})" in text
    assert "What is not reproduced" in text
    assert "0.461 ± 0.014" in text  # the experiment, for reference
    assert not list(tmp_path.glob("*.part"))
