"""The NumPy batch engine's lane bookkeeping: every lane of a mixed batch is its own solo run.

Lanes end at different times and leave the live arrays (tmpjump.simulation.batch_numpy's
``_compact``); their results are written by global lane index, and the steps of their last events
are located together at the end. A slip in that bookkeeping writes one lane's numbers into
another's row. So every lane of shuffled random batches, mixed with lanes that end early (a fold
limit on the way up, no lift-off at all, lift-off at the release) and a long flight, is compared

* with the same jumper run alone: bit for bit (the engine's arithmetic is element-wise, so a
  lane cannot depend on its batch mates), in every result array and the reason of a failure;
* with the independent oracle (tests/oracle_model.py, DOP853 at rtol 1e-12): airtime, clearance,
  lift-off and landing times within 1e-6 relative (the batch engine's rtol 1e-9 gives ~1e-8,
  tests/test_batch_accuracy.py), and the same kind of failure.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import oracle_model as om
from helpers import oracle_params, random_designs, relative_error
from tmpjump.model.design import TMPDesign
from tmpjump.model.design_batch import JumperBatch
from tmpjump.model.jumper import Jumper
from tmpjump.simulation.batch import BatchOptions, evaluate_jumpers, release_jumps
from tmpjump.simulation.batch_results import JUMP_ARRAYS

REQUIRED = 1e-6  # as tests/test_batch.py: the batch engine against an rtol 1e-12 reference
DEG = math.pi / 180.0  # the test's own constant: every jumper here is built in SI


def _fold_at_stretch() -> Jumper:
    """theta_M0 = 84 deg, released at 75 % folding ratio: the bellow reaches full stretch on its way up."""
    design = TMPDesign(N=8, alpha=50 * DEG, c=0.030, d=0.030, l=0.030, m=0.030, kM_hat=0.0186, kS_hat=0.0946,
                       theta_M0=84 * DEG)
    return Jumper.from_folding_ratio(design, 0.75, eta=0.89, m1=0.0177, m2=0.0176)


def _no_liftoff() -> Jumper:
    """2 mm of compression cannot lift a 200 g lower mass."""
    design = TMPDesign(N=8, alpha=30 * DEG, c=0.0215, d=0.0342, l=0.0399, m=0.0232, kM_hat=0.0186, kS_hat=0.0946)
    return Jumper(design=design, eta=0.89, m1=0.200, m2=0.0176, u_max=0.002)


def _long_flight() -> Jumper:
    """Light masses on a stiff bellow: a flight several times the others' (1.7 s)."""
    design = TMPDesign(N=8, alpha=30 * DEG, c=0.0211, d=0.0342, l=0.0399, m=0.0232, kM_hat=0.0946, kS_hat=0.0946)
    return Jumper(design=design, eta=0.5, m1=0.003, m2=0.003, u_max=0.110)


def _random_jumpers(n: int, seed: int, liftoff: str) -> list[Jumper]:
    """Random designs of the study's bounds with random experiments (a low eta damps the bellow's
    oscillation in flight, which keeps the step counts, and the test's time, down)."""
    rng = np.random.default_rng(seed)
    out = []
    for design in random_designs(n, seed=seed, crease_laws=("secant",)):
        design = design.replace(theta_M0=float(rng.uniform(50, 70)) * DEG)
        out.append(Jumper.from_folding_ratio(design, float(rng.uniform(0.6, 0.85)), eta=float(rng.uniform(0.3, 0.7)),
                                             m1=float(rng.uniform(0.012, 0.025)), m2=float(rng.uniform(0.012, 0.025)),
                                             liftoff=liftoff))
    return out


def _mixed_batch(n: int, seed: int) -> list[Jumper]:
    """Random jumpers with the early-ending lanes and the long flight, shuffled (twice each, apart)."""
    special = [_fold_at_stretch(), _no_liftoff(), _long_flight()]
    jumpers = _random_jumpers(n, seed, "contact-force") + special + special
    order = np.random.default_rng(seed + 1).permutation(len(jumpers))
    return [jumpers[i] for i in order]


def _row(res, i: int) -> tuple:
    return tuple(float(getattr(res, k)[i]) for k in JUMP_ARRAYS) + (res.error[i],)


def _same(a: tuple, b: tuple) -> bool:
    """Bit for bit, NaN equal to NaN."""
    return all((x == y) or (isinstance(x, float) and math.isnan(x) and math.isnan(y)) for x, y in zip(a, b))


@pytest.fixture(scope="module")
def mixed() -> tuple[list[Jumper], object]:
    jumpers = _mixed_batch(10, seed=2701)
    return jumpers, release_jumps(JumperBatch.from_jumpers(jumpers))


def test_the_batch_holds_every_kind_of_lane(mixed) -> None:
    """The lanes end at very different steps and in every way: landed, fold limit, no lift-off."""
    jumpers, res = mixed
    errors = res.error
    assert sum("fold limit" in e and "full stretch" in e for e in errors) == 2
    assert sum("no lift-off" in e for e in errors) == 2
    landed = [i for i, e in enumerate(errors) if not e]
    assert len(landed) >= 10
    airtimes = res.airtime[landed]
    assert np.max(airtimes) > 3 * np.median(airtimes)  # the long flights
    assert len(set(res.steps.tolist())) > len(jumpers) // 2  # the lanes leave the batch at different steps


def test_every_lane_equals_its_solo_run_bit_for_bit(mixed) -> None:
    jumpers, res = mixed
    for i, jumper in enumerate(jumpers):
        alone = release_jumps(JumperBatch.from_jumpers([jumper]))
        assert _same(_row(res, i), _row(alone, 0)), (i, _row(res, i), _row(alone, 0))


def test_every_lane_agrees_with_the_oracle(mixed) -> None:
    jumpers, res = mixed
    for i, jumper in enumerate(jumpers):
        p = oracle_params(jumper.design, jumper)
        if res.error[i]:
            # the oracle fails the same way (its own messages: full stretch, no lift-off by t_max)
            with pytest.raises(RuntimeError, match="full stretch" if "fold limit" in res.error[i] else "no lift-off") as exc:
                om.jump(p, t_max=2.0)
            if "fold limit" in res.error[i]:  # at the same time (the engine's message prints 6 digits)
                t_batch, t_oracle = (float(re.search(r"at t = ([-+0-9.e]+) s", text).group(1))  # type: ignore[union-attr]
                                     for text in (res.error[i], str(exc.value)))
                assert t_batch == pytest.approx(t_oracle, rel=1e-5), i
            assert all(math.isnan(getattr(res, k)[i]) for k in ("airtime", "clearance", "t_landing"))
            continue
        expected = om.jump(p)
        for key in ("airtime", "clearance", "t_liftoff", "t_landing"):
            assert relative_error(float(getattr(res, key)[i]), expected[key]) < REQUIRED, (i, key)


def test_a_batch_and_its_reversal_give_the_same_rows(mixed) -> None:
    """The order of the lanes (which lane finishes next to which) changes nothing."""
    jumpers, res = mixed
    back = release_jumps(JumperBatch.from_jumpers(jumpers[::-1]))
    n = len(jumpers)
    for i in range(n):
        assert _same(_row(res, i), _row(back, n - 1 - i)), i


def test_evaluate_jumpers_puts_every_option_group_back_in_its_rows() -> None:
    """Mixed lift-off criteria and crease laws are run as separate batches and written back by index:
    every design's TMP and linear rows equal the design run alone."""
    jumpers = _random_jumpers(3, seed=2702, liftoff="spring-only") + _random_jumpers(3, seed=2703, liftoff="contact-force")
    jumpers += [j.replace(design=j.design.replace(crease_law="tangent")) for j in _random_jumpers(2, seed=2704,
                                                                                                     liftoff="contact-force")]
    jumpers.append(_no_liftoff())
    order = np.random.default_rng(2705).permutation(len(jumpers))
    jumpers = [jumpers[i] for i in order]
    together = evaluate_jumpers(jumpers)
    for i, jumper in enumerate(jumpers):
        alone = evaluate_jumpers([jumper])
        for kind in ("tmp", "linear"):
            assert _same(_row(getattr(together, kind), i), _row(getattr(alone, kind), 0)), (i, kind)
        for name in ("F_max", "stored_energy", "R_n", "k_eq", "C", "H0", "u_max"):
            assert getattr(together, name)[i] == getattr(alone, name)[0], (i, name)
        assert together.error[i] == alone.error[0]


def test_a_lane_failing_after_others_have_left_keeps_its_row() -> None:
    """With t_end = 1 s the long flights fail late ("did not land within 1 s"), after the short
    jumps have left the batch: the reason lands in their own rows, as in their solo runs."""
    options = BatchOptions(t_end=1.0)
    jumpers = [_long_flight()] + _random_jumpers(3, seed=2706, liftoff="contact-force") + [_long_flight()]
    together = release_jumps(JumperBatch.from_jumpers(jumpers), options=options)
    late = [i for i, e in enumerate(together.error) if "did not land within 1.0 s" in e]
    assert late == [0, len(jumpers) - 1]
    assert all(not together.error[i] for i in range(1, len(jumpers) - 1))
    for i, jumper in enumerate(jumpers):
        alone = release_jumps(JumperBatch.from_jumpers([jumper]), options=options)
        assert _same(_row(together, i), _row(alone, 0)), (i, _row(together, i), _row(alone, 0))
