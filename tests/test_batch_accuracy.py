"""The fast release-jump paths against high-accuracy references, at the accuracy the speed goals state.

References: each engine at a far tighter tolerance (a convergence study: C at rtol 1e-13, the
NumPy engine at rtol 1e-12), held together by their agreement with each other (two independent
implementations of DOP853 with kink stops: the C library and the vectorised NumPy engine) and, for
the presets, with the reference solver (scipy's LSODA, tests/test_native_physics.py). Samples:
random designs of the parametric study's bounds with both crease laws and both lift-off criteria,
designs whose jump crosses the kinks of both stiffening branches (checked here on the reference
solver's trajectory) and designs whose landing starts the next flight at once (A_M = 8, the
tangent crease law). Measured on the development machine: C at the batch default (rtol 1e-9),
worst over 1,000 study designs 3.5e-9 airtime, 6.3e-9 clearance (benchmarks/bench_batch.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tmpjump import preset_jumper, release_jump
from tmpjump.model.bellow_force import breakpoint_angles
from tmpjump.model.design_batch import JumperBatch, group_by_options
from tmpjump.model.jumper import Jumper
from tmpjump.model.kinematics import compression_at
from tmpjump.simulation import dop853
from tmpjump.simulation.batch import BatchOptions, release_jumps
from tmpjump.simulation.batch_native import release_jumps_native
from tmpjump.studies.sweep import StudyBase, random_points, study_bounds

# The batch engines' promised accuracy (BatchOptions): one release jump within 1e-9 of the reference, a batch
# within 3e-8 (airtime; the clearance is held to the same bound).
JUMP_TOLERANCE = 1e-9
BATCH_TOLERANCE = 3e-8
TIGHT_C = dict(rtol=1e-13, atol=1e-16, t_end=10.0)
TIGHT_NUMPY = BatchOptions(rtol=1e-12, atol=1e-15)


def study_jumpers(n: int, seed: int) -> list[Jumper]:
    base = StudyBase.from_jumper(preset_jumper("parametric-base"), ("folding_ratio", 0.75))
    return [base.jumper(p) for p in random_points(study_bounds(), n, seed)]


def variants(jumpers: list[Jumper]) -> list[Jumper]:
    """Other options of the same designs: the tangent law, A_M = 8 (landings that relaunch), spring-only lift-off."""
    out = []
    for i, j in enumerate(jumpers):
        change = ({"crease_law": "tangent"}, {"main_fold_coefficient": 8.0}, {})[i % 3]
        out.append(j.replace(design=j.design.replace(**change), liftoff="spring-only" if i % 2 else j.liftoff))
    return out


def relaunching() -> list[Jumper]:
    """Landings that start the next flight at once (tests/test_native_physics.py)."""
    nonlinear = preset_jumper("nonlinear")
    return [preset_jumper("nonlinear", design=nonlinear.design.replace(main_fold_coefficient=8.0)),
            preset_jumper("nonlinear", design=nonlinear.design.replace(crease_law="tangent"))]


def worst(got, ref) -> float:
    """Largest relative difference of airtime and clearance (every jump must have landed in both)."""
    assert not any(got.error) and not any(ref.error), [e for e in got.error + ref.error if e]
    return float(max(np.max(np.abs(got.airtime - ref.airtime) / ref.airtime),
                     np.max(np.abs(got.clearance - ref.clearance) / ref.clearance)))


def by_options(jumpers: list[Jumper]):
    """(indices, batch) per option set (a batch holds one crease law and one lift-off criterion)."""
    for idx in group_by_options(jumpers).values():
        yield idx, JumperBatch.from_jumpers([jumpers[i] for i in idx])


@pytest.fixture(scope="module")
def sample() -> list[Jumper]:
    base = study_jumpers(150, seed=10)
    return base + variants(base[:60]) + relaunching() + [preset_jumper("nonlinear"), preset_jumper("linear")]


def test_the_sample_crosses_both_kinks() -> None:
    # the preset's release starts below theta_1 and its first stretch goes past theta_2 (both kinks of
    # the main fold and of the sub-fold): seen on the reference solver's trajectory. (That the A_M = 8
    # and tangent variants relaunch at landing is tests/test_native_physics.py's regression test.)
    jumper = preset_jumper("nonlinear")
    u = release_jump(jumper).simulation.u
    kinks = [float(compression_at(jumper.design, th)) for th in breakpoint_angles(jumper.design)]
    assert all(u.min() < k < u.max() for k in kinks), (u.min(), u.max(), kinks)


def test_tight_c_and_numpy_engines_agree(sample) -> None:
    """Two independent implementations at tight tolerances: the references are trustworthy to 1e-10."""
    few = sample[:3] + sample[150:152] + sample[-3:]
    for idx, batch in by_options(few):
        for linear in (False, True):
            c = release_jumps_native(batch, linear=linear, **TIGHT_C)
            numpy = release_jumps(batch, linear=linear, options=TIGHT_NUMPY)
            assert worst(c, numpy) < 1e-10, (idx, linear)


def test_c_release_jump_of_the_preset_within_1e_9() -> None:
    """The configuration of the C speed goal (rtol 1e-9) and the library default (rtol 1e-10)."""
    for name in ("nonlinear", "linear"):
        batch = JumperBatch.from_jumpers([preset_jumper(name)])
        ref = release_jumps_native(batch, **TIGHT_C)
        for rtol, atol in ((1e-9, 1e-12), (1e-10, 1e-12)):
            got = release_jumps_native(batch, rtol=rtol, atol=atol, t_end=10.0)
            assert worst(got, ref) < JUMP_TOLERANCE, (name, rtol)


def test_c_batch_default_within_3e_8_on_random_designs(sample) -> None:
    options = BatchOptions(engine="c")
    for idx, batch in by_options(sample):
        for linear in (False, True):
            got = release_jumps(batch, linear=linear, options=options)
            ref = release_jumps_native(batch, linear=linear, **TIGHT_C)
            assert worst(got, ref) < BATCH_TOLERANCE, (idx, linear)


def test_numpy_batch_default_within_3e_8_on_random_designs(sample) -> None:
    few = sample[:10] + sample[150:153] + sample[-4:]
    for idx, batch in by_options(few):
        for linear in (False, True):
            got = release_jumps(batch, linear=linear, options=BatchOptions())
            ref = release_jumps_native(batch, linear=linear, **TIGHT_C)
            assert worst(got, ref) < BATCH_TOLERANCE, (idx, linear)


def test_c_batch_in_threads_gives_the_same_numbers(sample) -> None:
    idx, batch = next(by_options(sample))
    one = release_jumps(batch, options=BatchOptions(engine="c"))
    three = release_jumps(batch, options=BatchOptions(engine="c", threads=3))
    for name in ("airtime", "clearance", "t_liftoff", "t_landing", "steps"):
        np.testing.assert_array_equal(getattr(three, name), getattr(one, name))


def test_dop853_tableau_has_order_8() -> None:
    """Fixed steps of the vectorised DOP853 on x'' = -x: halving h divides the error by about 2^8."""
    def error(steps: int) -> float:
        h = np.full(1, 1.0 / steps)
        x = np.array([[1.0], [0.0]])
        K = np.empty((dop853.N_STAGES + 1, 2, 1))
        field = lambda y: np.array([y[1], -y[0]])  # noqa: E731
        for _ in range(steps):
            K[0] = field(x)
            dop853.stage_states(field, K, x, h, range(1, dop853.N_STAGES))
            x = x + h * dop853.combine(K, dop853.B_ROW)
        return abs(float(x[0, 0]) - math.cos(1.0))

    ratio = error(4) / error(8)
    assert 2 ** 7.5 < ratio < 2 ** 8.5, ratio


def test_dop853_combine_adds_the_terms_in_order_for_any_lane_count() -> None:
    """combine (one einsum) equals the term-by-term sum bit for bit, whatever the number of lanes:
    a lane's numbers do not depend on its batch mates on the installed NumPy."""
    rng = np.random.default_rng(3)
    rows = list(dop853.COUPLINGS[1:]) + [dop853.ERROR_5_ROW, dop853.ERROR_3_ROW] + list(dop853.DENSE)
    for n in (1, 2, 3, 7, 8, 9, 31, 64, 250, 1001):
        K = rng.standard_normal((dop853.N_STAGES_EXTENDED, 4, n)) * 10.0 ** rng.integers(-6, 6, (1, 4, n))
        for row in rows:
            np.testing.assert_array_equal(dop853.combine(K, row), dop853.combine_terms(K, row))
            np.testing.assert_array_equal(dop853.combine(K, dop853.weights(row)), dop853.combine_terms(K, row))
