"""Design and jumper objects: presets, unit conversion at the edge, validation messages."""

from __future__ import annotations

import dataclasses
import math

import pytest

from tmpjump import InvalidParameterError, Jumper, TMPDesign, preset_design, preset_jumper
from tmpjump.model.presets import PRESET_NAMES
from tmpjump.units import DEG

import oracle_model as oracle


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_presets_match_the_paper_tables(name: str) -> None:
    """Every preset equals the oracle's transcription of the MODEL.md table (SI)."""
    d = preset_design(name)
    ref = oracle.PRESETS[name]
    for key in ("N", "alpha", "c", "d", "l", "m", "kM_hat", "kS_hat", "theta_M0", "theta_1", "theta_2"):
        assert getattr(d, key) == pytest.approx(ref[key], rel=1e-15), key
    if "u_max" in ref:
        j = preset_jumper(name)
        for key in ("eta", "m1", "m2", "u_max"):
            assert getattr(j, key) == pytest.approx(ref[key], rel=1e-14), key


def test_user_units_convert_at_the_edge() -> None:
    d = TMPDesign.from_user_units(N=8, alpha_deg=45, c_mm=30, d_mm=25, l_mm=20, m_mm=35,
                                  kM_hat=0.01, kS_hat=0.02, theta_M0_deg=50)
    assert d.alpha == pytest.approx(math.pi / 4)
    assert (d.c, d.d, d.l, d.m) == pytest.approx((0.030, 0.025, 0.020, 0.035))
    assert d.theta_M0 == pytest.approx(50 * DEG)
    j = Jumper.from_user_units(d, eta=0.9, m1_g=20, m2_g=15, compression_mm=80)
    assert (j.m1, j.m2, j.u_max) == pytest.approx((0.020, 0.015, 0.080))


def test_design_is_immutable_and_hashable() -> None:
    d = preset_design("nonlinear")
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.alpha = 0.1  # type: ignore[misc]
    assert hash(d) == hash(preset_design("nonlinear"))
    assert d.replace(alpha=0.6).alpha == 0.6


@pytest.mark.parametrize(
    "change, name, allowed",
    [
        (dict(N=0), "N", "N >= 1"),
        (dict(N=7.5), "N", "integer"),
        (dict(N=True), "N", "integer"),
        (dict(alpha=0.0), "alpha", "1 deg <= alpha <= 89 deg"),
        (dict(alpha=100 * DEG), "alpha", "1 deg <= alpha <= 89 deg"),
        (dict(c=-0.01), "c", "0.1 mm <= c <= 1000 mm"),
        (dict(d=0.0), "d", "0.1 mm <= d <= 1000 mm"),
        (dict(l=float("nan")), "l", "finite"),
        (dict(m=float("inf")), "m", "finite"),
        (dict(kM_hat=0.0), "kM_hat", "1e-06 N/rad <= kM_hat <= 1000 N/rad"),
        (dict(kS_hat=-1.0), "kS_hat", "kS_hat <= 1000 N/rad"),
        (dict(theta_M0=math.pi / 2), "theta_M0", "theta_M0 <= 89 deg"),
        (dict(theta_1=0.0), "theta_1", "theta_1 <= 90 deg"),
        (dict(theta_2=30 * DEG), "theta_2", "theta_1"),
        (dict(main_fold_coefficient=0.0), "main_fold_coefficient", "0.01 <= main_fold_coefficient"),
        (dict(crease_law="cubic"), "crease_law", "'secant', 'tangent'"),
        (dict(alpha="30"), "alpha", "a real number"),
        # positive and finite, but no TMP design: outside MODEL.md's closed limits (they would give NaN/inf)
        (dict(alpha=1e-310), "alpha", "1 deg <= alpha"),
        (dict(kM_hat=1e308), "kM_hat", "<= 1000 N/rad"),
        (dict(c=1e308), "c", "<= 1000 mm"),
        (dict(main_fold_coefficient=1e308), "main_fold_coefficient", "<= 1000"),
        (dict(N=10**6), "N", "N <= 100"),
    ],
)
def test_invalid_design_names_parameter_value_and_range(change: dict, name: str, allowed: str) -> None:
    with pytest.raises(InvalidParameterError) as info:
        preset_design("nonlinear").replace(**change)
    err = info.value
    assert isinstance(err, ValueError)
    assert err.name == name
    assert allowed in str(err)
    assert str(err).startswith(f"invalid {name} = ")


@pytest.mark.parametrize(
    "change, name",
    [(dict(eta=0.0), "eta"), (dict(eta=1.01), "eta"), (dict(m1=0.0), "m1"), (dict(m2=-1e-3), "m2"),
     (dict(u_max=0.0), "u_max"), (dict(u_max=0.2370), "u_max"), (dict(g=0.0), "g"),
     (dict(liftoff="instant"), "liftoff"), (dict(eta=float("nan")), "eta"),
     # positive and finite, but a 5e-324 or 1e308 kg mass would give C = inf, F = NaN: outside the limits
     (dict(m1=5e-324), "m1"), (dict(m1=1e308), "m1"), (dict(m2=1e-310), "m2"), (dict(g=1e308), "g")],
)
def test_invalid_jumper(change: dict, name: str) -> None:
    with pytest.raises(InvalidParameterError) as info:
        preset_jumper("nonlinear").replace(**change)
    assert info.value.name == name


def test_u_max_error_states_the_reachable_limit() -> None:
    with pytest.raises(InvalidParameterError, match=r"236\.945 mm"):
        preset_jumper("nonlinear", compression_mm=300)


def test_eta_one_is_allowed_and_gives_no_damping() -> None:
    assert preset_jumper("nonlinear", eta=1.0).C == 0.0


def test_folding_ratio_constructor_and_limits() -> None:
    d = preset_design("parametric-base")
    j = Jumper.from_folding_ratio(d, 0.75, eta=0.89, m1=0.0177, m2=0.0176)
    assert j.u_max == pytest.approx(oracle.u_max_from_folding_ratio(oracle.PRESETS["parametric-base"], 0.75),
                                    rel=1e-14)
    assert j.folding_ratio == pytest.approx(0.75, rel=1e-12)
    for bad in (0.2, 1.0, float("nan")):
        with pytest.raises(InvalidParameterError, match="folding_ratio"):
            Jumper.from_folding_ratio(d, bad, eta=0.89, m1=0.0177, m2=0.0176)


def test_baseline_has_no_experiment_unless_given() -> None:
    with pytest.raises(InvalidParameterError, match="m1_g"):
        preset_jumper("baseline")
    j = preset_jumper("baseline", eta=0.9, m1_g=10, m2_g=10, compression_mm=100)
    assert j.u_max == pytest.approx(0.1)


def test_unknown_preset() -> None:
    with pytest.raises(InvalidParameterError, match="nonlinear, linear, baseline, parametric-base"):
        preset_design("stiff")
