"""The bookkeeping of the studies, against values worked out here: how a run is chunked and batched
(tmpjump.studies.distributed) and how a calibration maps its parameter vector onto designs and
residuals (tmpjump.studies.calibrate). Fast: small batches, force targets where jumps are not needed.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from test_batch_lanes import _random_jumpers, _row, _same
from tmpjump.model.bellow_force import force
from tmpjump.model.presets import preset_design, preset_jumper
from tmpjump.simulation.batch import evaluate_jumpers
from tmpjump.studies import calibrate as cal
from tmpjump.studies import distributed as dist

DEG = math.pi / 180.0  # the test's own constant


# -- chunks and serial batches ------------------------------------------------------------------------
def test_chunks_cover_the_items_in_order() -> None:
    items = list(range(10))
    chunks = dist.chunked(items, 3)
    assert chunks == [[0, 1, 2], [3, 4, 5], [6, 7, 8], [9]]
    assert [len(dist.chunked(list(range(n)), k)) for n, k in ((10, 3), (9, 3), (1, 1000))] == [4, 3, 1]
    assert dist.chunked(items, 5) == [items[:5], items[5:]] and dist.chunked(items[:1], 1000) == [[0]]


def test_serial_batches_group_chunks_up_to_the_limit() -> None:
    assert dist.serial_batches([0, 1, 2, 3], [3, 3, 3, 3], limit=6) == [[0, 1], [2, 3]]
    assert dist.serial_batches([0, 1, 2, 3], [3, 3, 3, 3], limit=5) == [[0], [1], [2], [3]]
    assert dist.serial_batches([0, 1, 2, 3], [2, 2, 2, 2], limit=6) == [[0, 1, 2], [3]]
    assert dist.serial_batches([1, 3], [5, 1, 5, 1], limit=2) == [[1, 3]]
    assert dist.serial_batches([0, 1], [9, 1], limit=5) == [[0], [1]]  # an oversized chunk alone


def test_a_serial_chunked_run_is_the_batch_run_row_for_row() -> None:
    """Chunks of 2 grouped into one serial batch and cut apart again: every row where it belongs."""
    jumpers = _random_jumpers(5, seed=2710, liftoff="contact-force")
    whole = evaluate_jumpers(jumpers)
    report = dist.RunReport()
    chunked = dist.evaluate(jumpers, chunk_size=2, serial=True, report=report)
    assert report.chunks == 3 and report.computed == 3 and report.where == "in this process"
    for i in range(len(jumpers)):
        for kind in ("tmp", "linear"):
            assert _same(_row(getattr(chunked, kind), i), _row(getattr(whole, kind), i)), (i, kind)
        assert chunked.k_eq[i] == whole.k_eq[i] and chunked.error[i] == whole.error[i]


# -- calibration: parameters, targets, residuals --------------------------------------------------------
def _force_target(label: str = "nonlinear") -> cal.ForceTarget:
    design = preset_design(label)
    u = np.array([0.02, 0.05, 0.08])
    return cal.ForceTarget(label, design, u, np.array([1.0, 2.0, 3.0]))


def test_parameters_are_per_design_only_with_several_designs() -> None:
    one = [_force_target()]
    assert [p.name for p in cal.fit_parameters(["kM_hat", "theta_M0"], one)] == ["kM_hat", "theta_M0"]
    two = [_force_target("nonlinear"), _force_target("linear")]
    names = [p.name for p in cal.fit_parameters(["kM_hat", "theta_M0"], two)]
    assert names == ["kM_hat[nonlinear]", "kM_hat[linear]", "theta_M0"]


def test_start_values_and_changes_are_in_user_units() -> None:
    two = [_force_target("nonlinear"), _force_target("linear")]
    params = cal.fit_parameters(["kM_hat", "theta_M0"], two)
    # the presets' kM_hat (MODEL.md) and theta_M0 = 60 deg, in the user's units
    assert [cal._start_value(p, two) for p in params] == pytest.approx([0.0186, 0.0946, 60.0], rel=1e-15)
    changes, eta = cal._changes(params, [0.03, 0.04, 52.0], two[1])
    assert eta is None
    assert changes == pytest.approx({"kM_hat": 0.04, "theta_M0": 52.0 * DEG}, rel=1e-15)
    design = cal._applied_design(params, [0.03, 0.04, 52.0], two[0])
    assert design.kM_hat == 0.03 and design.theta_M0 == pytest.approx(52.0 * DEG, rel=1e-15)


def test_force_csv_compressions_are_read_in_millimetres(tmp_path: Path) -> None:
    path = tmp_path / "points.csv"
    path.write_text("u_mm,F_N\n20,1.5\n55.5,2.5\n")
    (target,) = cal.csv_targets(path, preset_jumper("nonlinear"))
    assert target.u == pytest.approx([0.020, 0.0555], rel=1e-15)
    assert list(target.F) == [1.5, 2.5] and target.sd is None


def test_residuals_scale_and_failed_points() -> None:
    """Unweighted force residuals in N; jump residuals relative to the datum without a spread, in
    spreads with one; a design the values make invalid gets the failed residual, not 0."""
    target = _force_target()
    c = cal.Calibration([target], cal.fit_parameters(["kM_hat"], [target]))
    r = c.residuals(np.array([0.0186]))
    assert r == pytest.approx(np.asarray(force(preset_design("nonlinear"), target.u)) - target.F, rel=1e-12)
    assert list(c.residuals(np.array([-1.0]))) == [cal.FAILED_RESIDUAL] * 3
    jumper = preset_jumper("nonlinear")
    plain = cal.JumpTarget("nonlinear", jumper, 0.5, 0.2)
    spread = cal.JumpTarget("nonlinear", jumper, 0.5, 0.2, 0.01, 0.004)
    assert list(cal.Calibration([plain], []).data()[1]) == [0.5, 0.2]
    assert list(cal.Calibration([spread], []).data()[1]) == [0.01, 0.004]


def test_the_jump_model_puts_airtime_and_clearance_in_their_columns() -> None:
    jumper = _random_jumpers(1, seed=2711, liftoff="contact-force")[0]
    target = cal.JumpTarget("one", jumper, 0.5, 0.2)
    c = cal.Calibration([target], cal.fit_parameters(["eta"], [target]))
    model = c.model(np.array([[jumper.eta]]))[0]
    alone = evaluate_jumpers([jumper], linear=False)
    assert list(model) == [alone.tmp.airtime[0], alone.tmp.clearance[0]]


def test_the_jacobian_is_the_forward_difference_of_the_residuals() -> None:
    target = _force_target()
    c = cal.Calibration([target], cal.fit_parameters(["kM_hat", "kS_hat"], [target]))
    values = np.array([0.02, 0.09])
    h = c.steps(values)
    assert h == pytest.approx(1e-5 * np.maximum(values, 1e-3), rel=1e-15)
    J = c.jacobian(values)
    assert J.shape == (3, 2)
    for j in range(2):
        e = np.zeros(2)
        e[j] = h[j]
        assert J[:, j] == pytest.approx((c.residuals(values + e) - c.residuals(values)) / h[j], rel=1e-9)
    # at the upper bound (1 N/rad) the step goes inward
    assert c.steps(np.array([1.0, 0.09]))[0] < 0 < c.steps(np.array([1.0, 0.09]))[1]
