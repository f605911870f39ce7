"""Parametric studies: value parsing, points, rows, the CLI and its outputs (tmpjump.studies.sweep, tmpjump sweep).

Expected values: the reference solver (one point), the paper's Section 4 trends, and the
definitions of the ranges.
"""

from __future__ import annotations

import csv
import json
import math

import pytest

from helpers import relative_error
from tmpjump.cli import main
from tmpjump.errors import InvalidParameterError
from tmpjump.model.presets import preset_design, preset_jumper
from tmpjump.paper.readings import READINGS
from tmpjump.simulation.solver import release_jump
from tmpjump.file_io import atomic_path, read_csv_table, StudyInputError, write_text_atomic
from tmpjump.studies.sweep import (StudyBase, grid, one_at_a_time_rows, parameter, parse_bounds, parse_values,
                           random_points, run_study, study_bounds)
from tmpjump.paper.trends import classify


# -- values and points ------------------------------------------------------------------------------
def test_ranges_include_their_end_and_lists_keep_their_order():
    assert parse_values("alpha", "30:70:5") == tuple(float(v) for v in range(30, 71, 5))
    assert parse_values("d", "20:30:3") == (20.0, 23.0, 26.0, 29.0)
    assert parse_values("c", "0.1:0.3:0.1") == (0.1, 0.2, 0.3)  # no float drift past the end
    assert parse_values("N", "10,6,8") == (10.0, 6.0, 8.0)
    assert parameter("alpha_deg").name == "alpha" and parameter("d_mm").name == "d"


@pytest.mark.parametrize("name, spec, words", [
    ("alpha", "70:30:5", "reversed"),
    ("alpha", "30:70:0", "step > 0"),
    ("alpha", "30:70", "STEP"),
    ("alpha", "30,x", "numbers"),
    ("alpha", "", "at least one"),
    ("N", "6:10:0.5", "whole numbers"),
    ("alfa", "30", "one of"),
])
def test_bad_values_are_rejected_with_what_is_allowed(name, spec, words):
    with pytest.raises(InvalidParameterError, match=words):
        parse_values(name, spec)


def test_bounds_grid_and_random_points():
    assert parse_bounds("alpha", "30:70") == (30.0, 70.0)
    with pytest.raises(InvalidParameterError, match="LO < HI"):
        parse_bounds("alpha", "40:40")
    points = grid([("N", (6.0, 7.0)), ("alpha", (30.0, 40.0, 50.0))])
    assert len(points) == 6 and points[1] == {"N": 6.0, "alpha": 40.0}
    a = random_points(study_bounds(), 50, seed=3)
    assert a == random_points(study_bounds(), 50, seed=3)
    assert all(6 <= p["N"] <= 10 and p["N"] == int(p["N"]) and 30 <= p["alpha"] <= 70 for p in a)
    assert len({p["N"] for p in a}) == 5  # every integer of the range is drawn


def test_values_outside_a_parameters_own_limits_are_input_errors():
    base = StudyBase.from_jumper(preset_jumper("parametric-base"), ("folding_ratio", 0.75))
    base.check_values("alpha", [30.0, 70.0])
    with pytest.raises(InvalidParameterError, match="alpha"):
        base.check_values("alpha", [30.0, 95.0])
    with pytest.raises(InvalidParameterError, match="u_max"):
        base.check_values("compression", [100.0, 500.0])


# -- rows -------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def alpha_rows():
    base = StudyBase.from_jumper(preset_jumper("parametric-base"), ("folding_ratio", 0.75))
    return run_study(base, [{"alpha": a} for a in (30.0, 50.0, 70.0)], serial=True)


def test_a_row_agrees_with_the_reference_solver(alpha_rows):
    jumper = preset_jumper("parametric-base", design=preset_design("parametric-base", alpha_deg=50.0))
    ref = release_jump(jumper)
    row = alpha_rows[1]
    assert row.jumper == jumper
    assert relative_error(row.metrics["airtime_s"], ref.airtime) < 1e-6
    assert relative_error(row.metrics["clearance_m"], ref.clearance) < 1e-6
    assert row.metrics["F_max_N"] == pytest.approx(ref.F_max, rel=1e-12)
    assert row.metrics["R_n"] == pytest.approx(ref.R_n, rel=1e-12)


def test_alpha_trends_of_the_paper(alpha_rows):
    # Section 4: airtime and clearance fall with alpha, the ratio to the linear spring rises, R_n > 1.
    get = lambda k: [r.metrics[k] for r in alpha_rows]  # noqa: E731
    assert classify(get("airtime_s")) == "falls" and classify(get("clearance_m")) == "falls"
    assert classify(get("R_n")) == "rises"
    assert all(r > 1 for r in get("airtime_ratio") + get("clearance_ratio"))


def test_a_failing_design_is_a_row_with_its_reason():
    base = StudyBase.from_jumper(preset_jumper("parametric-base"), ("compression", 110.0))
    rows = run_study(base, [{"theta_M0": 60.0}, {"theta_M0": 84.0}, {"d": 10.0}], serial=True)
    assert rows[0].ok
    assert "fold limit" in rows[1].error and math.isnan(rows[1].metrics["airtime_s"])
    assert rows[1].metrics["F_max_N"] > 0  # the static metrics still exist
    assert rows[2].error.startswith("invalid design") and "u_max" in rows[2].error  # 110 mm > N d sin(theta_M0)


def test_one_at_a_time_rows_have_the_trends_module_format():
    rows = one_at_a_time_rows("N", [6, 8], READINGS[0], serial=True)
    assert [r.value for r in rows] == [6.0, 8.0] and rows[0].parameter == "N"
    assert rows[1].airtime > rows[0].airtime  # the paper: airtime rises with N
    ref = release_jump(preset_jumper("parametric-base"))
    assert relative_error(rows[1].airtime, ref.airtime) < 1e-6


# -- files ------------------------------------------------------------------------------------------
def test_atomic_writes_leave_no_half_written_file(tmp_path):
    target = tmp_path / "out.csv"
    write_text_atomic(target, "old\n")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("partial")
            raise RuntimeError("interrupted")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]


def test_csv_reading_errors_name_the_file_and_the_problem(tmp_path):
    with pytest.raises(StudyInputError, match="does not exist"):
        read_csv_table(tmp_path / "none.csv", [("u_mm", "F_N")])
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\n")
    with pytest.raises(StudyInputError, match="needs the columns"):
        read_csv_table(bad, [("u_mm", "F_N")])
    bad.write_text("u_mm,F_N\n1,2,3\n")
    with pytest.raises(StudyInputError, match="line 2"):
        read_csv_table(bad, [("u_mm", "F_N")])


# -- the command -------------------------------------------------------------------------------------
def test_sweep_command_writes_csv_json_and_figures(tmp_path, capsys):
    out_csv, plots = tmp_path / "sweep.csv", tmp_path / "figs"
    status = main(["sweep", "--param", "d", "--values", "25:35:10", "--serial", "--no-progress",
                   "--csv", str(out_csv), "--json", "--plot-dir", str(plots)])
    assert status == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["study"]["parameters"] == ["d"] and payload["study"]["release"] == {"folding_ratio": 0.75}
    rows = payload["rows"]
    assert [r["point"]["d_mm"] for r in rows] == [25.0, 35.0]
    assert rows[0]["design"]["d"] == pytest.approx(0.025) and rows[0]["design"]["N"] == 8  # MODEL.md names, SI
    assert rows[1]["metrics"]["airtime_s"] > rows[0]["metrics"]["airtime_s"]  # the paper: rises with d
    with open(out_csv, newline="") as f:
        table = list(csv.DictReader(f))
    assert [float(r["d_mm"]) for r in table] == [25.0, 35.0]
    assert float(table[0]["airtime_s"]) == rows[0]["metrics"]["airtime_s"]  # full precision
    assert sorted(p.name for p in plots.iterdir()) == ["force_curves.png", "jump_trends.png"]


def test_sweep_command_samples_and_grids(tmp_path, capsys):
    assert main(["sweep", "--samples", "3", "--seed", "5", "--param", "alpha", "--values", "30:70",
                 "--serial", "--no-progress", "--json", "--plot-dir", str(tmp_path)]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert len(rows) == 3 and all(30 <= r["point"]["alpha_deg"] <= 70 for r in rows)
    assert (tmp_path / "scatter.png").exists()


@pytest.mark.parametrize("argv, words", [
    (["--param", "alpha", "--values", "70:30:5"], "reversed"),
    (["--param", "gamma", "--values", "1"], "invalid --param"),
    (["--param", "alpha", "--values", "30:100:10"], "alpha"),
    (["--param", "alpha"], "one --values after each --param"),
    (["--param", "alpha", "--values", "40", "--alpha-deg", "45"], "also fixed"),
])
def test_sweep_command_bad_input_is_one_error_line_and_no_file(tmp_path, capsys, argv, words):
    out_csv = tmp_path / "never.csv"
    status = main(["sweep", *argv, "--serial", "--no-progress", "--csv", str(out_csv)])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and err.startswith("error:") and words in err
    assert not out_csv.exists()
