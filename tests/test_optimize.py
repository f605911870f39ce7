"""The appendix optimisation and the jump optimisation (tmpjump.studies.optimize_linear, tmpjump.studies.optimize_jump).

Expected values: the objective and the force constraint recomputed with tests/oracle_model.py;
known properties of the problems (c, l, m enter only through their sum; a force limit binds;
airtime falls with alpha, Section 4); the reference solver at the optimum.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import oracle_model as om
from helpers import oracle_params, relative_error
from tmpjump.cli import main
from tmpjump.studies.optimize_jump import JumpProblem, ReleaseLimits, maximise
from tmpjump.studies.optimize_linear import Problem, nonlinear_target, optimise_reading, search
from tmpjump.paper.published import LINEAR_TMP_OPTIMA
from tmpjump.model.presets import preset_jumper
from tmpjump.paper.readings import reading
from tmpjump.simulation.solver import release_jump
from tmpjump.studies.sweep import StudyBase

MAIN_FOLD_8 = reading("main-fold-8")


@pytest.fixture(scope="module")
def problem():
    return Problem(nonlinear_target(MAIN_FOLD_8), 8, MAIN_FOLD_8)


def test_objective_of_the_papers_design_equals_an_independent_evaluation(problem):
    row = LINEAR_TMP_OPTIMA[0]
    values = dict(alpha_deg=row.alpha_deg, c_mm=row.c_mm, d_mm=row.d_mm, l_mm=row.l_mm, m_mm=row.m_mm)
    design = problem.design(values)
    p = oracle_design(problem, values)
    u = np.linspace(0.0, 0.110, 2000)
    F_target = om.force(oracle_params("nonlinear", **MAIN_FOLD_8.overrides), 0.110)
    assert problem.target.F_target == pytest.approx(F_target, rel=1e-10)
    expected = sum(abs(om.force(p, x) - F_target * x / 0.110) for x in u)
    assert problem.error(design) == pytest.approx(expected, rel=1e-9)


def oracle_design(problem: Problem, values: dict) -> dict:
    """The oracle's parameters of the problem's design of ``values`` (user units, converted by tests/helpers.py)."""
    return oracle_params("nonlinear", N=problem.N, kM_hat=problem.kM_hat, kS_hat=problem.kS_hat, **values,
                         **problem.reading.overrides)


def test_scaling_meets_the_force_constraint_exactly(problem):
    rng = np.random.default_rng(7)
    for _ in range(5):
        values = dict(alpha_deg=rng.uniform(30, 70), c_mm=rng.uniform(20, 40), d_mm=rng.uniform(20, 40),
                      l_mm=rng.uniform(20, 40), m_mm=rng.uniform(20, 40))
        scaled, _ = problem.constrained(values)
        F_end = om.force(oracle_design(problem, scaled), 0.110)
        assert F_end == pytest.approx(problem.target.F_target, rel=1e-9)
        # only c, l, m change, by one common factor
        ratios = [scaled[k] / values[k] for k in ("c_mm", "l_mm", "m_mm")]
        assert ratios == pytest.approx([ratios[0]] * 3, rel=1e-12)
        assert scaled["d_mm"] == values["d_mm"] and scaled["alpha_deg"] == values["alpha_deg"]


def test_powell_and_nelder_mead_agree_on_the_error_and_on_c_plus_l_plus_m(problem):
    start = problem.objective(np.full(5, 0.5))
    found = [search(problem, method, max_evaluations=1200) for method in ("Powell", "Nelder-Mead")]
    for r in found:
        assert r.feasible and r.F_u_max_N == pytest.approx(problem.target.F_target, rel=1e-9)
        assert r.error_N < start
        assert 30 <= r.alpha_deg <= 70 and all(20 - 1e-9 <= v <= 40 + 1e-9 for v in (r.c_mm, r.d_mm, r.l_mm, r.m_mm))
    a, b = found
    assert a.error_N == pytest.approx(b.error_N, rel=1e-3)
    assert a.c_mm + a.l_mm + a.m_mm == pytest.approx(b.c_mm + b.l_mm + b.m_mm, rel=1e-3)


def _oracle_error(problem: Problem, values: dict) -> tuple[float, float]:
    """The appendix error sum |F - F_ideal| at 2000 points and F(u_max), both by the oracle, N."""
    p = oracle_design(problem, values)
    F_target = om.force(oracle_params("nonlinear", **MAIN_FOLD_8.overrides), 0.110)
    u = np.linspace(0.0, 0.110, 2000)
    return sum(abs(om.force(p, x) - F_target * x / 0.110) for x in u), om.force(p, 0.110)


def test_enumerating_N_keeps_the_best_feasible_search():
    res = optimise_reading(MAIN_FOLD_8, N_values=(7, 8), methods=("Powell",), max_evaluations=300)
    assert {r.N for r in res.runs} == {7, 8}
    # every run's error and final force recomputed by the oracle; the best is the oracle's smallest
    errors = {}
    for r in res.runs:
        error, F_end = _oracle_error(Problem(res.target, r.N, MAIN_FOLD_8), r.values)
        assert r.error_N == pytest.approx(error, rel=1e-9) and r.F_u_max_N == pytest.approx(F_end, rel=1e-10)
        assert r.feasible == (abs(F_end / res.target.F_target - 1) < 1e-6)
        errors[r.N] = error
    assert res.best["Powell"].N == min((r.N for r in res.runs if r.feasible), key=errors.get)
    # the paper's two designs evaluated in this model (the oracle's numbers), beside its printed errors
    for row, ours, _ in res.paper:
        values = dict(alpha_deg=row.alpha_deg, c_mm=row.c_mm, d_mm=row.d_mm, l_mm=row.l_mm, m_mm=row.m_mm)
        assert ours.error_N == pytest.approx(_oracle_error(Problem(res.target, row.N, MAIN_FOLD_8), values)[0],
                                             rel=1e-9)
    assert [row.error_N for row, _, _ in res.paper] == [205.1, 206.5]  # printed in the paper (MODEL.md)


def test_linear_equivalent_command(capsys):
    assert main(["optimize", "linear-equivalent", "--readings", "main-fold-8", "--max-evaluations", "150",
                 "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    (r,) = payload["readings"]
    assert r["reading"] == "main-fold-8" and {o["method"] for o in r["optima"]} == {"Powell", "Nelder-Mead"}
    assert r["paper"][0]["printed_error_N"] == 205.1 and r["paper"][0]["design"]["alpha"] == pytest.approx(70 * np.pi / 180)
    # the reported optimum's error, recomputed by the oracle from the reported design (SI)
    optimum = r["optima"][0]
    design = {k: optimum["design"][k] for k in ("N", "alpha", "c", "d", "l", "m")}
    assert design["N"] == 8
    p = {**om.PRESETS["nonlinear"], **design, **MAIN_FOLD_8.overrides, "kM_hat": 0.0946, "kS_hat": 0.0186}
    F_target = om.force(oracle_params("nonlinear", **MAIN_FOLD_8.overrides), 0.110)
    error = sum(abs(om.force(p, x) - F_target * x / 0.110) for x in np.linspace(0.0, 0.110, 2000))
    assert optimum["error_N"] == pytest.approx(error, rel=1e-9)


@pytest.mark.parametrize("argv, words", [
    (["--N-values", "4"], "6 <= N <= 10"),
    (["--readings", "nonsense"], "reading"),
    (["--points", "1"], "at least 2"),
])
def test_linear_equivalent_bad_input(capsys, argv, words):
    assert main(["optimize", "linear-equivalent", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and words in err and err.count("\n") == 1


# -- the jump ----------------------------------------------------------------------------------------
def test_release_limits_compress_to_the_first_limit():
    design = preset_jumper("nonlinear").design
    free = ReleaseLimits(("compression", 110.0))
    assert free.compression(design) == pytest.approx(0.110)
    by_force = ReleaseLimits(("compression", 110.0), max_force=3.0)
    u = by_force.compression(design)
    assert u < 0.110 and om.force(oracle_params("nonlinear"), u) == pytest.approx(3.0, rel=1e-9)
    by_ratio = ReleaseLimits(("compression", 110.0), max_folding_ratio=0.6)
    assert by_ratio.compression(design) == pytest.approx(om.u_max_from_folding_ratio(oracle_params("nonlinear"), 0.6))


def test_jump_optimum_over_alpha_sits_at_the_small_alpha_bound_and_respects_the_force_limit():
    base = StudyBase.from_jumper(preset_jumper("parametric-base"), ("folding_ratio", 0.75))
    problem = JumpProblem(base, {"alpha": (30.0, 70.0)}, ReleaseLimits(("folding_ratio", 0.75), max_force=5.0))
    best = maximise(problem, popsize=6, maxiter=4, seed=2, serial=True)
    # Section 4: airtime falls with alpha, so the search drifts to the lower bound
    assert best.values["alpha"] < 36.0
    assert best.metrics["F_max_N"] <= 5.0 * (1 + 1e-9)
    ref = release_jump(best.jumper)
    assert relative_error(best.metrics["airtime_s"], ref.airtime) < 1e-6
    # 4 generations of 6: the population has not settled, and the result says so and what to change
    assert not best.converged and best.spread > best.tol
    assert best.convergence_note().startswith("not converged") and "--maxiter" in best.convergence_note()


def test_jump_search_reports_convergence_when_the_population_settles():
    """One parameter, a narrow range: differential evolution settles well before 20 generations."""
    base = StudyBase.from_jumper(preset_jumper("parametric-base"), ("folding_ratio", 0.75))
    problem = JumpProblem(base, {"alpha": (30.0, 30.1)}, ReleaseLimits(("folding_ratio", 0.75)))
    best = maximise(problem, popsize=4, maxiter=20, seed=1, serial=True)
    assert best.converged and best.spread <= best.tol and best.generations < 20
    assert best.convergence_note().startswith("converged")


def test_jump_command_bad_input(capsys):
    assert main(["optimize", "jump", "--param", "eta", "--values", "0.5:0.9"]) == 2
    assert "design parameter" in capsys.readouterr().err
    assert main(["optimize", "jump", "--param", "alpha", "--values", "70:30"]) == 2
    assert "LO < HI" in capsys.readouterr().err
    assert main(["optimize", "jump", "--max-folding-ratio", "1.5"]) == 2
    assert "R_F" in capsys.readouterr().err
