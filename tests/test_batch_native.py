"""The C batch engine (BatchOptions(engine="c")) against the reference solver and the NumPy engine."""

from __future__ import annotations

import re

import pytest

from tmpjump import preset_jumper, release_jump
from tmpjump.simulation.batch import BatchOptions, evaluate_jumpers
from tmpjump.model.jumper import Jumper
from tmpjump.errors import FoldLimitError, InvalidParameterError

from helpers import random_designs, relative_error


@pytest.fixture(scope="module")
def jumpers() -> list[Jumper]:
    designs = random_designs(6, seed=31)
    out = [Jumper.from_folding_ratio(d, 0.72, eta=0.89, m1=0.0177, m2=0.0176) for d in designs]
    # a landing that starts the next flight at once, and the paper's lift-off criterion
    out.append(preset_jumper("nonlinear", design=preset_jumper("nonlinear").design.replace(main_fold_coefficient=8)))
    out.append(preset_jumper("linear", liftoff="spring-only"))
    return out


def test_c_engine_matches_the_reference_solver(jumpers) -> None:
    got = evaluate_jumpers(jumpers, BatchOptions(engine="c"))
    for i, jumper in enumerate(jumpers):
        for linear, runs in ((False, got.tmp), (True, got.linear)):
            try:
                ref = release_jump(jumper, linear=linear)
            except FoldLimitError as exc:  # a design of the sample stretches flat: the same in C
                assert "full stretch" in runs.error[i], runs.error[i]
                t_c = float(re.search(r"t = ([0-9.eE+-]+) s", runs.error[i]).group(1))
                assert abs(t_c - exc.time) < 1e-6 * exc.time
                continue
            assert runs.error[i] == "", runs.error[i]
            assert relative_error(runs.airtime[i], ref.airtime) < 1e-6, (i, linear)
            assert relative_error(runs.clearance[i], ref.clearance) < 1e-6, (i, linear)
            assert relative_error(runs.t_liftoff[i], ref.t_liftoff) < 1e-6, (i, linear)


def test_c_and_numpy_engines_agree(jumpers) -> None:
    c = evaluate_jumpers(jumpers, BatchOptions(engine="c"))
    numpy = evaluate_jumpers(jumpers, BatchOptions(engine="numpy"))
    assert [bool(e) for e in c.tmp.error] == [bool(e) for e in numpy.tmp.error]
    for name in ("airtime", "clearance"):
        for a, b, failed in zip(getattr(c.tmp, name), getattr(numpy.tmp, name), c.tmp.error):
            assert failed or relative_error(a, b) < 1e-6
    assert list(c.R_n) == list(numpy.R_n)  # the same Python physics fills the static metrics


def test_c_engine_failures_are_rows_with_their_reason() -> None:
    good = preset_jumper("nonlinear")
    stretched = preset_jumper("linear", eta=1.0)  # full stretch at t = 0.0205 s (test_solver.py)
    got = evaluate_jumpers([good, stretched, good], BatchOptions(engine="c"))
    assert got.error[0] == got.error[2] == ""
    assert "fold limit" in got.tmp.error[1] or "stretch" in got.tmp.error[1]
    assert got.tmp.airtime[1] != got.tmp.airtime[1]  # NaN where it failed
    assert relative_error(got.tmp.airtime[0], release_jump(good).airtime) < 1e-6


def test_unknown_engine_is_rejected() -> None:
    with pytest.raises(InvalidParameterError, match="engine"):
        BatchOptions(engine="fortran")
