"""The cross-check kit's files and references, piece by piece, against values worked out here.

tests/test_crosscheck.py checks the exported tree as a whole (fmpy's validation, importers); this
file checks the pieces without FMUs, fast: the input tables against the rows the cross-check rules
ask for, written out by hand; the output grid; CSV and ``.opt`` files read back by fmpy; the
references against the independent oracle (tests/oracle_model.py).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_ref_opt_file

import oracle_model as oracle
from tmpjump.harness import crosscheck as xc

P = oracle.PRESETS["nonlinear"]  # the cases' preset, as the oracle converted MODEL.md's table


def _compression_at(theta_M: float) -> float:
    """Eq. 2 solved for u: N d (sin theta_M0 - sin theta_M), m."""
    return P["N"] * P["d"] * (math.sin(P["theta_M0"]) - math.sin(theta_M))


def test_the_output_grid_has_every_step_and_both_ends() -> None:
    for case in xc.CASES.values():
        t = xc.output_times(case)
        n = round(case.stop / case.step)
        assert t.size == n + 1 and t[0] == 0.0 and t[-1] == case.stop
        assert np.allclose(np.diff(t), case.step, rtol=1e-9, atol=0.0)


def test_the_force_input_table_writes_each_step_as_two_rows() -> None:
    """F_ext 0 N, 3 N from 0.8 s, 0 N from 1.3 s, to the stop at 1.9 s (the cross-check rule: a
    step is two rows at the same time, the value before and after)."""
    names, rows = xc.input_table(xc.CASES["TMPJumperRepeated"])
    assert names == ["time", "F_ext"]
    assert rows.tolist() == [[0.0, 0.0], [0.8, 0.0], [0.8, 3.0], [1.3, 3.0], [1.3, 0.0], [1.9, 0.0]]
    assert xc.input_table(xc.CASES["TMPJumper"]) is None


def test_the_spring_damper_history_crosses_both_kinks_and_its_table_has_corner_rows() -> None:
    a = _compression_at(math.radians(38.0)) + 0.02   # 20 mm past theta_M = theta_1 (compression)
    b = _compression_at(math.radians(70.0)) - 0.01   # 10 mm past theta_M = theta_2 (extension)
    case = xc.CASES["TMPSpringDamper"]
    times, values = case.u_corners
    assert times == (0.0, 0.4, 1.2, 1.6)
    assert values == pytest.approx((0.0, a, b, 0.0), rel=1e-12, abs=1e-15)
    s0, s1, s2 = a / 0.4, (b - a) / 0.8, -b / 0.4
    names, rows = xc.input_table(case)
    assert names == ["time", "u", "u_dot"]
    expected = [[0.0, 0.0, s0], [0.4, a, s0], [0.4, a, s1], [1.2, b, s1], [1.2, b, s2], [1.6, 0.0, s2]]
    assert rows.shape == (6, 3)
    assert rows == pytest.approx(np.array(expected), rel=1e-12, abs=1e-15)
    # the inputs at a time: u interpolated, u_dot the slope after a corner (right limit)
    u, u_dot = xc.spring_inputs(case, np.array([0.2, 0.4, 0.8, 1.2, 1.6]))
    assert u == pytest.approx([a / 2, a, (a + b) / 2, b, 0.0], rel=1e-12, abs=1e-15)
    assert u_dot == pytest.approx([s0, s1, s1, s2, s2], rel=1e-12)


def test_the_spring_damper_reference_is_the_oracles_force_law() -> None:
    case = xc.CASES["TMPSpringDamper"]
    ref = xc.spring_reference(case)
    u, u_dot = xc.spring_inputs(case, ref["time"])
    C = oracle.damping(P)
    for k in range(0, ref["time"].size, 131):
        F = oracle.force(P, float(u[k]))
        assert ref["F_spring"][k] == pytest.approx(F, rel=1e-9, abs=1e-12)
        assert ref["F_damper"][k] == pytest.approx(C * u_dot[k], rel=1e-12, abs=1e-15)
        assert ref["F"][k] == pytest.approx(F + C * u_dot[k], rel=1e-9, abs=1e-12)
        assert ref["theta_M"][k] == pytest.approx(oracle.theta_M(P, float(u[k])), rel=1e-12)


def test_the_jumper_reference_starts_at_the_release_and_lifts_off_with_the_oracle() -> None:
    case = xc.CASES["TMPJumper"]
    ref = xc.jumper_reference(case)
    H0 = P["N"] * P["d"] * math.sin(P["theta_M0"])
    assert ref["u"][0] == pytest.approx(0.110, rel=1e-12) and ref["y1"][0] == 0.0
    assert ref["u"] == pytest.approx(H0 - (ref["y2"] - ref["y1"]), rel=1e-12, abs=1e-15)
    expected = oracle.jump(P)
    airborne = np.flatnonzero(ref["y1"] > 0)
    assert expected["t_liftoff"] <= ref["time"][airborne[0]] <= expected["t_liftoff"] + case.step
    assert ref["time"][airborne[-1]] <= expected["t_landing"] <= ref["time"][airborne[-1]] + case.step


def test_csv_and_opt_files_read_back_exactly(tmp_path: Path) -> None:
    rows = np.array([[0.0, 0.1 + 0.2, math.pi], [1e-3, -1e-17, 1.0 / 3.0]])
    text = xc.csv_text(["time", "y1", "v1"], rows)
    assert text.splitlines()[0] == '"time","y1","v1"'
    back = xc.parse_csv(text, "the written CSV")
    assert back.dtype.names == ("time", "y1", "v1")
    assert np.array_equal(np.column_stack([back[n] for n in back.dtype.names]), rows)  # every digit
    case = xc.CASES["TMPJumperLinear"]
    path = tmp_path / "case_ref.opt"
    path.write_text(xc.opt_text(case))
    opt = read_ref_opt_file(str(path))
    assert opt["StartTime"] == 0.0 and opt["StopTime"] == 0.98
    assert opt["StepSize"] == 1e-3 and opt["RelTol"] == 1e-6


def test_a_csv_of_one_row_and_unknown_cases_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "short.csv"
    path.write_text('"time","y1"\n0.0,0.0\n')
    with pytest.raises(xc.CrossCheckError, match="at least two"):
        xc.read_csv(path)
    path.write_text('"time","y1"\n0.0,0.0\n0.001,0.0\n')
    assert xc.read_csv(path).size == 2
    with pytest.raises(xc.CrossCheckError, match="unknown case 'Nope'"):
        xc.check_case_name("Nope")
    assert xc.check_case_name("TMPJumper") is xc.CASES["TMPJumper"]
    assert xc.case_of_folder(tmp_path / "results" / "TMPSpringDamper") is xc.CASES["TMPSpringDamper"]
    with pytest.raises(xc.CrossCheckError, match="not a case of ours"):
        xc.case_of_folder(tmp_path / "Other")
