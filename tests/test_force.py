"""Force, stiffness and energy: F = dU/du, closed-form energy = quadrature, and the oracle."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from tmpjump.model import bellow_force as fm
from tmpjump import preset_design, preset_jumper
from tmpjump.model.crease import Crease
from tmpjump.model.damping import damping_coefficient
from tmpjump.units import DEG

from helpers import oracle_params, random_designs
import oracle_model as oracle

# Each design with the oracle's inputs: a preset's name and overrides in the user's units (converted
# by tests/helpers.py, not by the package), or the random design itself (built in SI by the test).
_PRESET_CASES = [(n, {}) for n in ("nonlinear", "linear", "baseline", "parametric-base")] + [
    ("nonlinear", {"crease_law": "tangent", "theta_M0_deg": 52}), ("linear", {"main_fold_coefficient": 8})]
ORACLE_CASES = ([(preset_design(n, **user), (n, user)) for n, user in _PRESET_CASES]
                + [(d, (d, {})) for d in random_designs(8, seed=11)])
DESIGNS = [design for design, _ in ORACLE_CASES]


def _grid(design, n: int = 31, margin: float = 0.02) -> np.ndarray:
    lo, hi = design.full_stretch_compression, design.full_fold_compression
    span = hi - lo
    return np.linspace(lo + margin * span, hi - margin * span, n)


@pytest.mark.parametrize("design", DESIGNS)
def test_force_is_derivative_of_crease_energy(design) -> None:
    """F(u) = dU/du with U the closed-form crease energy (central difference, h = 1e-6 m)."""
    u = _grid(design)
    h = 1e-6
    fd = (fm.stored_energy(design, u + h) - fm.stored_energy(design, u - h)) / (2 * h)
    F = fm.force(design, u)
    scale = np.max(np.abs(F))
    assert np.max(np.abs(fd - F)) / scale < 1e-7


@pytest.mark.parametrize("design", DESIGNS)
def test_crease_energy_equals_quadrature_of_force(design) -> None:
    for u in _grid(design, 7):
        closed = float(fm.stored_energy(design, u))
        numeric = fm.stored_energy_quadrature(design, u)
        assert closed == pytest.approx(numeric, rel=1e-10, abs=1e-15)


@pytest.mark.parametrize("design", DESIGNS)
def test_tangent_stiffness_is_derivative_of_force(design) -> None:
    u = _grid(design)
    h = 1e-7
    fd = (fm.force(design, u + h) - fm.force(design, u - h)) / (2 * h)
    kt = fm.tangent_stiffness(design, u)
    assert np.allclose(kt, fd, rtol=1e-5, atol=1e-6 * np.max(np.abs(kt)))


@pytest.mark.parametrize("design, oracle_input", ORACLE_CASES)
def test_force_and_energy_against_oracle(design, oracle_input) -> None:
    """The independent implementation: force to 1e-12 relative, energy to 1e-10."""
    source, user = oracle_input
    p = oracle_params(source, **user)
    u = _grid(design, 15)
    F = fm.force(design, u)
    U = fm.stored_energy(design, u)
    main, sub = fm.force_parts(design, u)
    scale_F = np.max(np.abs(F))
    for i, ui in enumerate(u):
        assert F[i] == pytest.approx(oracle.force(p, ui), rel=1e-12, abs=1e-13 * scale_F)
        om, os_ = oracle.force_parts(p, ui)
        assert (main[i], sub[i]) == pytest.approx((om, os_), rel=1e-11, abs=1e-13 * scale_F)
        assert U[i] == pytest.approx(oracle.energy(p, ui), rel=1e-10, abs=1e-14)


def test_force_sign_convention() -> None:
    """Compression pushes the masses apart (F > 0), tension pulls (F < 0), F(0) = 0."""
    d = preset_design("nonlinear")
    assert float(fm.force(d, 0.0)) == 0.0
    assert fm.force(d, 0.05) > 0 > fm.force(d, -0.02)
    assert fm.stored_energy(d, 0.05) > 0 and fm.stored_energy(d, -0.02) > 0


@pytest.mark.parametrize("name", ["nonlinear", "linear", "parametric-base"])
def test_metrics_against_oracle(name: str) -> None:
    j = preset_jumper(name)
    p = oracle.PRESETS[name]
    assert j.k_eq == pytest.approx(oracle.k_eq(p), rel=1e-12)
    assert j.R_n == pytest.approx(oracle.nonlinearity_ratio(p), rel=1e-10)
    assert j.C == pytest.approx(oracle.damping(p), rel=1e-12)
    # damping_coefficient itself against the oracle, away from the preset's eta and masses
    rng = np.random.default_rng(5)
    for eta, m1, m2 in zip(rng.uniform(0.5, 1.0, 4), rng.uniform(0.01, 0.05, 4), rng.uniform(0.01, 0.05, 4)):
        q = {**p, "eta": eta, "m1": m1, "m2": m2}
        assert damping_coefficient(eta, oracle.k_eq(q), m1, m2) == pytest.approx(oracle.damping(q), rel=1e-12)
    assert damping_coefficient(1.0, j.k_eq, j.m1, j.m2) == 0.0  # eta = 1: no loss, no damper


@pytest.mark.parametrize("law", ["secant", "tangent"])
def test_crease_law_pieces(law: str) -> None:
    """k is continuous at the bounds; the tangent moment is the integral of k; energy' = moment."""
    c = Crease(k0=0.01, theta0=60 * DEG, theta_1=38 * DEG, theta_2=70 * DEG, law=law)
    for b in (c.theta_1, c.theta_2):
        assert float(c.stiffness(b - 1e-12)) == pytest.approx(float(c.stiffness(b + 1e-12)), rel=1e-9)
    th = np.linspace(1 * DEG, 89 * DEG, 37)
    if law == "tangent":
        for t in th:
            ref, _ = quad(lambda s: float(c.stiffness(s)), c.theta0, t, points=[c.theta_1, c.theta_2], limit=200)
            assert float(c.moment(t)) == pytest.approx(ref, rel=1e-11, abs=1e-16)
    else:
        assert np.allclose(c.moment(th), c.stiffness(th) * (th - c.theta0))
    h = 1e-6
    assert np.allclose((c.energy(th + h) - c.energy(th - h)) / (2 * h), c.moment(th), rtol=1e-7, atol=1e-12)
    assert np.allclose((c.moment(th + h) - c.moment(th - h)) / (2 * h), c.moment_slope(th), rtol=1e-6, atol=1e-12)
    # stiffening outside [theta_1, theta_2], sec^2 of the paper's arguments
    assert float(c.stiffness(20 * DEG)) == pytest.approx(0.01 / np.cos(np.pi * (-18 / 38) / 3.5) ** 2)
    assert float(c.stiffness(80 * DEG)) == pytest.approx(
        0.01 / np.cos(np.pi * (10 * DEG) / (2 * np.pi - 3.5 * 70 * DEG)) ** 2)


def test_vectorised_equals_scalar() -> None:
    d = preset_design("nonlinear")
    u = np.linspace(-0.03, 0.2, 11)
    assert np.array_equal(fm.force(d, u), np.array([float(fm.force(d, x)) for x in u]))
    assert fm.force(d, u.reshape(11, 1)).shape == (11, 1)
