"""Folding kinematics (eqs. 2-4, 7): safe closed forms against the paper's printed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tmpjump import OutOfRangeError, preset_design
from tmpjump.model import kinematics as kin
from tmpjump.units import DEG

from helpers import oracle_params, random_designs
import oracle_model as oracle


def _printed_theta_S(alpha: float, thM: np.ndarray) -> np.ndarray:
    """Eq. 4 as printed: acos(sin(theta_G/2) / sin(alpha)) with eq. 3 for theta_G."""
    thG = 2.0 * np.arctan(np.tan(alpha) * np.cos(thM))
    return np.arccos(np.sin(thG / 2.0) / np.sin(alpha))


@pytest.mark.parametrize("design", random_designs(6, seed=1) + [preset_design("nonlinear")])
def test_theta_S_closed_form_equals_eq4(design) -> None:
    thM = np.linspace(5 * DEG, 85 * DEG, 41)  # away from 0 where the acos form loses precision
    assert np.allclose(kin.theta_S(design, thM), _printed_theta_S(design.alpha, thM), rtol=0, atol=1e-12)


@pytest.mark.parametrize("design", random_designs(6, seed=2))
def test_sub_fold_factor_equals_printed_factor_and_derivative(design) -> None:
    """d theta_S/d theta_M equals eq. 1's printed factor and a finite difference of theta_S."""
    thM = np.linspace(5 * DEG, 85 * DEG, 41)
    thG = kin.theta_G(design, thM)
    thS = kin.theta_S(design, thM)
    printed = np.cos(thG / 2) ** 3 * np.sin(thM) / (np.cos(design.alpha) * np.sin(thS))
    factor = kin.dtheta_S_dtheta_M(design, thM)
    assert np.allclose(factor, printed, rtol=1e-12, atol=0)
    h = 1e-6
    fd = (kin.theta_S(design, thM + h) - kin.theta_S(design, thM - h)) / (2 * h)
    assert np.allclose(factor, fd, rtol=1e-8)
    fd2 = (kin.dtheta_S_dtheta_M(design, thM + h) - kin.dtheta_S_dtheta_M(design, thM - h)) / (2 * h)
    assert np.allclose(kin.d2theta_S_dtheta_M2(design, thM), fd2, rtol=1e-6, atol=1e-9)


def test_safe_forms_near_full_fold() -> None:
    """Near theta_M -> 0 the safe forms stay exact where the printed ones degrade or divide 0/0."""
    d = preset_design("nonlinear")
    thM = np.array([1e-9, 1e-6, 1e-3])
    thS = kin.theta_S(d, thM)
    assert np.allclose(thS, np.cos(d.alpha) * thM, rtol=1e-6)  # tan(theta_S) ~ cos(alpha) theta_M
    assert np.all(np.isfinite(kin.dtheta_S_dtheta_M(d, np.array([0.0, 1e-12]))))
    assert kin.dtheta_S_dtheta_M(d, 0.0) == pytest.approx(math.cos(d.alpha), rel=1e-15)
    # The printed acos form has lost about ten digits at theta_M = 1e-6 (relative error ~1e-4):
    assert abs(_printed_theta_S(d.alpha, np.array([1e-6]))[0] / thS[1] - 1) > 1e-6


def test_baseline_fold_lengths() -> None:
    """Section 2: c = d = l = m = 30 mm, alpha = 40 deg gives 90 mm and 46.67 mm."""
    d = preset_design("baseline")
    assert d.main_fold_length * 1e3 == pytest.approx(90.0, abs=1e-12)
    assert d.sub_fold_length * 1e3 == pytest.approx(30 / math.sin(40 * DEG), rel=1e-15)
    assert round(d.sub_fold_length * 1e3, 2) == 46.67
    assert oracle.fold_lengths(oracle.PRESETS["baseline"])[1] * 1e3 == pytest.approx(46.67, abs=0.005)


@pytest.mark.parametrize("design", random_designs(4, seed=3))
def test_angles_against_oracle(design) -> None:
    p = oracle_params(design)
    lo, hi = design.full_stretch_compression, design.full_fold_compression
    for u in np.linspace(lo, hi, 23)[1:-1]:
        assert float(kin.theta_M(design, u)) == pytest.approx(oracle.theta_M(p, u), rel=1e-13)
        thM = kin.theta_M(design, u)
        assert float(kin.theta_G(design, thM)) == pytest.approx(oracle.theta_G(p, u), rel=1e-13)
        assert float(kin.theta_S(design, thM)) == pytest.approx(oracle.theta_S(p, u), rel=1e-9)


def test_resting_state_and_reachable_range() -> None:
    d = preset_design("nonlinear")
    assert float(kin.theta_M(d, 0.0)) == pytest.approx(d.theta_M0, rel=1e-15)
    assert d.resting_height == pytest.approx(8 * 0.0342 * math.sin(60 * DEG))
    with pytest.raises(OutOfRangeError, match="reachable range"):
        kin.theta_M(d, d.full_fold_compression)
    with pytest.raises(OutOfRangeError, match="-36.6554 mm"):
        kin.theta_M(d, np.array([0.0, -0.05]))
    with pytest.raises(OutOfRangeError):
        kin.theta_M(d, float("nan"))


def test_folding_ratio_round_trip() -> None:
    d = preset_design("parametric-base")
    u = kin.compression_for_folding_ratio(d, 0.75)
    assert u == pytest.approx(8 * 0.030 * (math.sin(60 * DEG) - math.sin(22.5 * DEG)), rel=1e-14)
    assert float(kin.folding_ratio(kin.theta_M(d, u))) == pytest.approx(0.75, rel=1e-13)
    # the two prototypes at 110 mm (the paper's 75 % is the nonlinear one's R_F, roughly)
    assert float(kin.folding_ratio(kin.theta_M(preset_design("nonlinear"), 0.110))) == pytest.approx(0.693, abs=1e-3)
