"""The batch engine and the batch form of the physics (tmpjump.model.design_batch, tmpjump.simulation.batch).

Expected values: the single-design physics (the batch form must equal it), tests/oracle_model.py,
and the reference solver tmpjump.simulation.solver.release_jump (airtime and clearance within 1e-6).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import oracle_model as om
from helpers import oracle_params, random_designs, relative_error
from tmpjump.simulation.batch import BatchOptions, evaluate_jumpers, release_jumps
from tmpjump.model.jumper import Jumper
from tmpjump.model.design_batch import DesignBatch, JumperBatch, group_by_options
from tmpjump.errors import InvalidParameterError, TMPJumpError
from tmpjump.model.bellow_force import force, nonlinearity_ratio, stored_energy, tangent_stiffness
from tmpjump.model.kinematics import theta_M, theta_S0
from tmpjump.model.presets import preset_design, preset_jumper
from tmpjump.simulation.solver import release_jump

REQUIRED = 1e-6
"""Agreement of airtime and clearance with the reference solver (the batch engines' promise)."""


# -- the physics on a batch of designs --------------------------------------------------------------
@pytest.fixture(scope="module")
def secant_designs():
    return random_designs(24, seed=61, crease_laws=("secant",))


@pytest.mark.parametrize("law", ["secant", "tangent"])
def test_batch_physics_equals_the_single_design_functions_bit_for_bit(law):
    designs = random_designs(16, seed=62, crease_laws=(law,))
    batch = DesignBatch.from_designs(designs)
    u = np.array([0.6 * d.full_fold_compression for d in designs])
    for fun in (force, stored_energy, tangent_stiffness, theta_M):
        expected = np.array([float(fun(d, ui)) for d, ui in zip(designs, u)])
        np.testing.assert_array_equal(fun(batch, u), expected)
    np.testing.assert_array_equal(theta_S0(batch), [theta_S0(d) for d in designs])
    np.testing.assert_array_equal(nonlinearity_ratio(batch, u), [nonlinearity_ratio(d, ui) for d, ui in zip(designs, u)])


def test_batch_force_matches_the_oracle(secant_designs):
    batch = DesignBatch.from_designs(secant_designs)
    u = np.array([0.4 * d.full_fold_compression for d in secant_designs])
    expected = [om.force(oracle_params(d), ui) for d, ui in zip(secant_designs, u)]
    np.testing.assert_allclose(force(batch, u), expected, rtol=1e-10)


def test_jumper_batch_derived_quantities_equal_the_jumpers():
    jumpers = [preset_jumper("nonlinear"), preset_jumper("linear"), preset_jumper("parametric-base")]
    batch = JumperBatch.from_jumpers(jumpers)
    for name in ("F_max", "stored_energy", "k_eq", "R_n", "C", "H0"):
        np.testing.assert_allclose(getattr(batch, name), [getattr(j, name) for j in jumpers], rtol=1e-15)
    sub = batch.take(np.array([2, 0]))
    assert sub.jumper(0) == jumpers[2] and sub.jumper(1) == jumpers[0]
    np.testing.assert_array_equal(sub.C, batch.C[[2, 0]])


def test_batches_reject_mixed_options_and_empty_lists():
    with pytest.raises(InvalidParameterError, match="crease_law"):
        DesignBatch.from_designs([preset_design("nonlinear"), preset_design("nonlinear", crease_law="tangent")])
    with pytest.raises(InvalidParameterError, match="at least one"):
        JumperBatch.from_jumpers([])
    mixed = [preset_jumper("nonlinear"), preset_jumper("nonlinear", liftoff="spring-only"), preset_jumper("linear")]
    groups = group_by_options(mixed)
    assert [list(g) for g in groups.values()] == [[0, 2], [1]]


def test_batch_options_are_validated():
    for bad in (dict(rtol=0.0), dict(atol=2.0), dict(t_end=-1.0), dict(max_steps=0)):
        with pytest.raises(InvalidParameterError):
            BatchOptions(**bad)


# -- the release jumps against the reference solver ------------------------------------------------
def _study_jumpers() -> list[Jumper]:
    """The two prototypes, the parametric base, and random designs (both laws, both lift-off criteria)."""
    out = [preset_jumper("nonlinear"), preset_jumper("linear"), preset_jumper("parametric-base")]
    for i, design in enumerate(random_designs(3, seed=63)):
        out.append(preset_jumper("parametric-base", design=design.replace(theta_M0=math.radians(60)),
                                 liftoff="spring-only" if i == 1 else "contact-force"))
    return out


@pytest.fixture(scope="module")
def study():
    jumpers = _study_jumpers()
    batch = evaluate_jumpers(jumpers)
    reference = []
    for j in jumpers:
        row = []
        for linear in (False, True):
            try:
                r = release_jump(j, linear=linear)
                row.append((r.airtime, r.clearance, ""))
            except TMPJumpError as exc:
                row.append((math.nan, math.nan, str(exc)))
        reference.append(row)
    return jumpers, batch, reference


def test_batch_jumps_agree_with_the_reference_solver(study):
    jumpers, batch, reference = study
    compared = 0
    for i, (tmp_ref, lin_ref) in enumerate(reference):
        for got, (airtime, clearance, error) in ((batch.tmp, tmp_ref), (batch.linear, lin_ref)):
            assert bool(got.error[i]) == bool(error), (i, got.error[i], error)
            if error:
                continue
            assert relative_error(got.airtime[i], airtime) < REQUIRED, i
            assert relative_error(got.clearance[i], clearance) < REQUIRED, i
            compared += 1
    assert compared >= 10


def test_batch_jumps_of_the_two_prototypes_match_the_independent_oracle(study):
    _, batch, _ = study
    # Expected values from tests/oracle_model.py (its own formulas and integrator, DOP853 at 1e-12).
    for i, preset in enumerate(("nonlinear", "linear")):
        for got, linear in ((batch.tmp, False), (batch.linear, True)):
            expected = om.jump(om.PRESETS[preset], linear=linear)
            for key in ("airtime", "clearance", "t_liftoff", "t_landing"):
                assert getattr(got, key)[i] == pytest.approx(expected[key], rel=2e-7), (preset, linear, key)


def test_batch_jump_matches_the_independent_oracle():
    j = preset_jumper("parametric-base")
    expected = om.jump(oracle_params("parametric-base"))
    got = evaluate_jumpers([j], linear=False)
    assert relative_error(got.tmp.airtime[0], expected["airtime"]) < REQUIRED
    assert relative_error(got.tmp.clearance[0], expected["clearance"]) < REQUIRED


def test_a_lane_does_not_depend_on_its_batch_mates():
    jumpers = _study_jumpers()[:4]
    together = release_jumps(JumperBatch.from_jumpers(jumpers))
    alone = release_jumps(JumperBatch.from_jumpers(jumpers[2:3]))
    assert together.airtime[2] == alone.airtime[0] and together.clearance[2] == alone.clearance[0]


def test_failing_lanes_report_their_reasons_and_do_not_stop_the_others():
    good = preset_jumper("nonlinear")
    # theta_M0 close to 90 deg: the bellow is stretched to full stretch on its way up
    stretched = preset_jumper("parametric-base", design=preset_design("parametric-base", theta_M0_deg=84.0))
    stuck = preset_jumper("nonlinear", compression_mm=2.0, m1_g=200.0)  # cannot lift a 200 g mass
    ev = evaluate_jumpers([good, stretched, stuck], linear=False)
    assert ev.tmp.error[0] == "" and math.isfinite(ev.tmp.airtime[0])
    assert "fold limit" in ev.tmp.error[1] and "full stretch" in ev.tmp.error[1]
    assert "no lift-off" in ev.tmp.error[2]
    assert math.isnan(ev.tmp.airtime[1]) and math.isnan(ev.tmp.airtime[2])
    # the reference agrees on both failures (t_end short for the one that never lifts off)
    with pytest.raises(TMPJumpError, match="fold limit"):
        release_jump(stretched)
    with pytest.raises(TMPJumpError, match="no lift-off"):
        release_jump(stuck, t_end=1.0)
