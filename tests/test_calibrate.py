"""Calibration (tmpjump.studies.calibrate, tmpjump calibrate).

Expected values: synthetic data from the independent oracle (tests/oracle_model.py: force points,
jump metrics), which a fit must recover, and the oracle's least-squares optimum of the paper fit.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import oracle_model as om
from helpers import oracle_params
from tmpjump.cli import main
from tmpjump.errors import InvalidParameterError
from tmpjump.model.presets import preset_jumper
from tmpjump.simulation.batch import BatchOptions
from tmpjump.studies.calibrate import JumpTarget, calibrate, csv_targets, fit_parameters, paper_targets

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture()
def force_csv(tmp_path):
    """F(u) of the nonlinear geometry with kM_hat = 0.025, kS_hat = 0.08, computed by the oracle."""
    p = oracle_params("nonlinear", kM_hat=0.025, kS_hat=0.08)
    path = tmp_path / "curve.csv"
    lines = ["u_mm,F_N"] + [f"{float(u)!r},{om.force(p, float(u) * 1e-3)!r}" for u in np.linspace(5.0, 110.0, 15)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_crease_stiffnesses_are_recovered_from_force_points(force_csv):
    targets = csv_targets(force_csv, preset_jumper("nonlinear"))
    result = calibrate(targets, ["kM_hat", "kS_hat"])
    fitted = result.fitted()
    assert fitted["kM_hat"]["value"] == pytest.approx(0.025, rel=1e-6)
    assert fitted["kS_hat"]["value"] == pytest.approx(0.08, rel=1e-6)
    assert fitted["kS_hat"]["start"] == pytest.approx(0.0946)
    assert np.max(np.abs(result.residuals)) < 1e-6  # N
    assert result.dof == 13 and all(0 <= f["standard_error"] < 1e-6 for f in fitted.values())


def test_csv_fit_of_design_parameters_shows_no_uncalibrated_paper_table(force_csv, capsys):
    """kM_hat, kS_hat of a CSV design do not apply to the paper's prototypes: no table of them
    titled "the calibrated model" (it showed the uncalibrated prototypes)."""
    assert main(["calibrate", "--csv", str(force_csv), "--fit", "kM_hat,kS_hat", "--max-evaluations", "5"]) == 0
    out = capsys.readouterr().out
    assert "the calibrated model" not in out and "| prototype |" not in out
    assert "none of the fitted parameters (kM_hat, kS_hat)" in out


def test_eta_is_recovered_from_jump_metrics_of_the_oracle():
    ref = om.jump({**om.PRESETS["nonlinear"], "eta": 0.8})
    target = JumpTarget("nonlinear", preset_jumper("nonlinear"), ref["airtime"], ref["clearance"])
    result = calibrate([target], ["eta"], max_evaluations=20)
    assert result.fitted()["eta"]["value"] == pytest.approx(0.8, abs=2e-5)
    assert np.max(np.abs(result.residuals)) < 1e-6  # relative


def test_design_parameters_are_fitted_per_design_and_options_once():
    targets = paper_targets("experimental")
    names = [p.name for p in fit_parameters(["theta_M0", "kS_hat"], targets)]
    assert names == ["theta_M0", "kS_hat[nonlinear]", "kS_hat[linear]"]
    with pytest.raises(InvalidParameterError, match="--fit"):
        fit_parameters(["gamma"], targets)


# The paper's jumping table, analytical row (MODEL.md "What the paper reports"): airtime s, clearance m.
PAPER_ANALYTICAL = {"nonlinear": (0.495, 0.3148), "linear": (0.484, 0.2937)}


def _oracle_cost(main_fold_coefficient: float) -> tuple[float, list[float]]:
    """Half the sum of squared relative residuals of both prototypes' jumps, by the oracle."""
    model, residuals = [], []
    for preset, data in PAPER_ANALYTICAL.items():
        r = om.jump({**om.PRESETS[preset], "main_fold_coefficient": main_fold_coefficient})
        model += [r["airtime"], r["clearance"]]
        residuals += [r["airtime"] / data[0] - 1.0, r["clearance"] / data[1] - 1.0]
    return 0.5 * float(np.dot(residuals, residuals)), model


def test_paper_table_fit_converges_to_the_oracles_least_squares_optimum():
    """Fit A_M to both prototypes' analytical jumps until the solver's own convergence test stops
    it (the C batch engine: 16 evaluations in ~2 s), then check with the oracle that the model
    values at the fit are the oracle's jumps and that the fit is a minimum of the oracle's cost."""
    result = calibrate(paper_targets("analytical"), ["main_fold_coefficient"],
                       options=BatchOptions(engine="c", rtol=1e-10), max_evaluations=60)
    assert "termination condition is satisfied" in result.message, result.message
    (value,) = result.values
    cost, model = _oracle_cost(value)
    np.testing.assert_allclose(result.model, model, rtol=1e-7)
    assert result.cost == pytest.approx(cost, rel=1e-6)
    # a minimum: 1 % either side the oracle's cost is higher (the cost is flat, but not that flat)
    for factor in (0.99, 1.01):
        assert _oracle_cost(factor * value)[0] > cost
    assert 5.0 < value < 12.0  # MODEL.md: the appendix is consistent with A_M = 8, not the printed 32


def test_paper_table_fit_command_reports_both_rows(capsys):
    """The command's output (both paper rows, the weighting); the fit itself is checked above."""
    assert main(["calibrate", "--target", "analytical", "--fit", "main_fold_coefficient", "--max-evaluations", "2",
                 "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    f = payload["fitted"]["main_fold_coefficient"]
    assert f["start"] == 32.0 and math.isfinite(f["value"])
    assert [r["prototype"] for r in payload["paper_tables"]] == ["nonlinear", "linear"]
    assert all(r["applied"] == ["main_fold_coefficient"] for r in payload["paper_tables"])
    for row in payload["paper_tables"]:
        assert row["analytical"]["airtime_s"] in (0.495, 0.484) and math.isfinite(row["experimental"]["airtime_z"])
    assert payload["residuals"]["weighting"] == "(model - data) / data"


@pytest.mark.parametrize("content, argv, words", [
    (None, ["--fit", "kS_hat"], "does not exist"),
    ("u_mm,F_N\n10,abc\n", ["--fit", "kS_hat"], "not a number"),
    ("height,force\n1,2\n", ["--fit", "kS_hat"], "pass --u-column"),
    ("u_mm,F_N\n10,1_0\n20,2\n", ["--fit", "kS_hat"], "line 2, column 'F_N': '1_0' is not a number"),
    # the spreads of force points and the columns of jump metrics: the same strict numbers
    ("u_mm,F_N,F_sd_N\n10,1,0.1\n20,2,1_0\n", ["--fit", "kS_hat"], "column F_sd_N: '1_0' is not a plain number"),
    ("u_mm,F_N,F_sd_N\n10,1,0.1\n20,2,nan\n", ["--fit", "kS_hat"], "column F_sd_N: 'nan' is not a plain number"),
    ("airtime_s,clearance_m\n0.5,0_3\n", ["--fit", "kS_hat"], "column clearance_m: '0_3' is not a plain number"),
    ("u_mm,F_N\n0,0\n0,0\n0,0\n", ["--fit", "kS_hat"], "every force is 0 N"),
    ("u_mm,F_N\n10,1\n10,2\n10,3\n", ["--fit", "kS_hat"], "the displacement never changes"),
    ("u_mm,F_N\n10,1\n20,1\n30,1\n", ["--fit", "kS_hat"], "the force never changes"),
    ("u_mm,F_N\n10,1.0\n", ["--fit", "eta"], "eta only changes jumps"),
    ("u_mm,F_N\n10,1.0\n", ["--fit", "gamma"], "--fit"),
    ("u_mm,F_N\n500,1.0\n", ["--fit", "kS_hat"], "reachable range"),
])
def test_calibrate_csv_bad_input(tmp_path, capsys, content, argv, words):
    path = tmp_path / "data.csv"
    if content is not None:
        path.write_text(content)
    out = tmp_path / "result.json"
    assert main(["calibrate", "--csv", str(path), *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and words in err and err.count("\n") == 1
    assert not out.exists()


def test_paper_targets_refuse_design_flags(capsys):
    assert main(["calibrate", "--target", "analytical", "--alpha-deg", "40"]) == 2
    assert "no design flags with --target" in capsys.readouterr().err


# -- calibrate --csv of the lab-format example files (tools/make_lab_files.py) -------------------------
LAB = ROOT / "examples" / "lab_files"
LAB_FLAGS = json.loads((LAB / "truth.json").read_text())["flags"]
TOLERANCE = 1e-3


def _lab_truth() -> dict:
    """The generator's closed-form truth (written by the same script that wrote the files)."""
    return json.loads((LAB / "truth.json").read_text())["truth_every_cycle"]


def _calibrate_lab(path, flags, capsys, evaluations: int = 12) -> dict:
    # 12 evaluations: the start is the preset and the mean branch is its force, so the
    # least-squares solver converges in a few steps (the smallest honest budget)
    assert main(["calibrate", "--csv", str(path), "--fit", "kM_hat,kS_hat", "--max-evaluations", str(evaluations),
                 "--json", *flags]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("name", sorted(LAB_FLAGS))
def test_calibrate_reads_each_lab_file_as_cycle_does_and_fits_the_true_force(name, capsys):
    """The mean of loading (1 + b) F and release (1 - b) F is the preset's model force: the fit
    gives its crease stiffnesses back, and the file's eta and R_n are the truth."""
    want = _lab_truth()
    out = _calibrate_lab(LAB / name, LAB_FLAGS[name], capsys)
    m = out["measured"]
    for key in ("eta", "R_n_release", "R_n_compress"):
        assert abs(m[key] - want[key]) <= TOLERANCE, key
    # the calibrated model's R_n at u_max is the model's own (R_n on compression of the file)
    assert abs(m["model_R_n_at_u_max"] - want["R_n_compress"]) <= TOLERANCE
    # kM_hat and kS_hat: within 1 %, the bias of the averaged curve's linear interpolation
    # between 0.5 mm samples (grid of 201 points)
    assert out["fitted"]["kM_hat"]["value"] == pytest.approx(want["kM_hat"], rel=0.01)
    assert out["fitted"]["kS_hat"]["value"] == pytest.approx(want["kS_hat"], rel=0.01)


def test_a_clean_file_with_a_tiny_spread_calibrates(tmp_path, capsys):
    """Cycles that differ by 1e-5 relative, the fit started at kS_hat = 0.06 (the preset 0.0946):
    the residuals weighted by that spread are ~1e5 at the start, a large real misfit, not a
    failed design."""
    lines = (LAB / "two_row_header.csv").read_text().splitlines()
    head, rows = lines[:2], lines[2:]
    per_cycle = len(rows) // 4
    out = []
    for i, row in enumerate(rows):
        t, u, F = row.split(",")
        out.append(f"{t},{u},{float(F) * (1 + 1e-5 * (i // per_cycle)):.9f}")
    path = tmp_path / "clean.csv"
    path.write_text("\n".join(head + out) + "\n")
    result = _calibrate_lab(path, ["--kS-hat", "0.06"], capsys, evaluations=30)
    assert result["residuals"]["weighting"] == "(model - data) / sd"
    assert result["fitted"]["kS_hat"]["value"] == pytest.approx(_lab_truth()["kS_hat"], rel=0.01)
