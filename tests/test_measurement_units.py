"""User units at the edge: the package's conversions against constants written here.

The presets (MODEL.md's table in mm, deg and g) against the oracle's own conversion of the same
table; tmpjump.units against the definitions of the units; the appendix's crease-stiffness test
(eq. 20) from N, mm and deg against the formula worked out here.
"""

from __future__ import annotations

import math

import pytest

import oracle_model as oracle
from helpers import oracle_params
from tmpjump import units
from tmpjump.measurements.crease_test import CreaseTest
from tmpjump.model.design import TMPDesign
from tmpjump.model.presets import preset_design, preset_jumper

MM, GRAM, DEG = 1e-3, 1e-3, math.pi / 180.0  # the test's own


@pytest.mark.parametrize("name", ["nonlinear", "linear", "parametric-base"])
def test_presets_in_si_are_the_oracles_conversion_of_the_table(name) -> None:
    jumper = preset_jumper(name)
    p = oracle_params(name)
    for key in ("alpha", "c", "d", "l", "m", "theta_M0", "theta_1", "theta_2", "kM_hat", "kS_hat"):
        assert getattr(jumper.design, key) == pytest.approx(p[key], rel=1e-15), key
    for key in ("eta", "m1", "m2", "u_max"):
        assert getattr(jumper, key) == pytest.approx(p[key], rel=1e-14), key


def test_user_unit_design_and_jumper_overrides() -> None:
    design = TMPDesign.from_user_units(N=7, alpha_deg=45.0, c_mm=25.0, d_mm=31.0, l_mm=27.0, m_mm=22.0,
                                       kM_hat=0.02, kS_hat=0.05, theta_M0_deg=55.0, theta_1_deg=30.0,
                                       theta_2_deg=75.0)
    assert (design.alpha, design.theta_M0, design.theta_1, design.theta_2) == pytest.approx(
        (45.0 * DEG, 55.0 * DEG, 30.0 * DEG, 75.0 * DEG), rel=1e-15)
    assert (design.c, design.d, design.l, design.m) == pytest.approx((0.025, 0.031, 0.027, 0.022), rel=1e-15)
    jumper = preset_jumper("nonlinear", m1_g=20.0, m2_g=15.0, compression_mm=80.0)
    assert (jumper.m1, jumper.m2, jumper.u_max) == pytest.approx((0.020, 0.015, 0.080), rel=1e-15)
    assert preset_design("nonlinear", theta_M0_deg=52.0).theta_M0 == pytest.approx(52.0 * DEG, rel=1e-15)


def test_the_unit_helpers_are_the_definitions() -> None:
    assert units.mm(21.1) == pytest.approx(0.0211, rel=1e-15)
    assert units.grams(17.7) == pytest.approx(0.0177, rel=1e-15)
    assert units.deg(30.0) == pytest.approx(math.pi / 6, rel=1e-15)
    assert (units.MM, units.GRAM, units.DEG) == pytest.approx((MM, GRAM, DEG), rel=1e-15)


def test_crease_stiffness_from_a_load_test_in_user_units() -> None:
    """Eq. 20: k_theta = F d / (theta_0 - theta_l); k_hat = k_theta / length. 0.5 N at 20 mm folding
    a 30 mm crease from 90 to 60 deg: 0.01 N m / (pi/6) = 0.0190986 N m/rad, 0.63662 N/rad."""
    test = CreaseTest.from_user_units([0.5, 1.0], 20.0, 90.0, [60.0, 45.0], 30.0)
    k_theta = [0.5 * 0.020 / (30.0 * DEG), 1.0 * 0.020 / (45.0 * DEG)]
    assert list(test.k_theta) == pytest.approx(k_theta, rel=1e-14)
    assert list(test.k_hat) == pytest.approx([k / 0.030 for k in k_theta], rel=1e-14)
    assert list(test.mean_angle) == pytest.approx([75.0 * DEG, 67.5 * DEG], rel=1e-15)
    loads = test.to_dict()["loads"]
    assert loads[0]["d_perp_m"] == pytest.approx(0.020, rel=1e-15)
    assert loads[1]["k_hat_N_per_rad"] == pytest.approx(k_theta[1] / 0.030, rel=1e-14)
    assert loads[1]["k_theta_Nm_per_rad"] == pytest.approx(k_theta[1], rel=1e-14)
    assert test.to_dict()["length_m"] == pytest.approx(0.030, rel=1e-15)
    assert test.theta_0[0] == pytest.approx(0.5 * math.pi, rel=1e-15)
