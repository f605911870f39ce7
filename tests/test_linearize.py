"""Linearisation at the ground and flight operating points (tmpjump.simulation.linearize, tmpjump linearize).

Expected values come from tests/oracle_model.py (an independent implementation of MODEL.md):
the Jacobian against central differences of the oracle's equations of motion, the equilibrium
against the oracle's force, the poles against the closed forms of a spring-mass-damper.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import oracle_model as oracle
from helpers import oracle_params
from tmpjump.cli import main
from tmpjump.simulation.linearize import NoEquilibriumError, linearize, operating_point
from tmpjump.model.presets import preset_jumper

PRESETS = ("nonlinear", "linear")


def _oracle_rhs(p: dict, x: np.ndarray, mode: str, F_ext: float) -> np.ndarray:
    """MODEL.md eqs. 10-15 written out with the oracle's force and damping (no tmpjump code)."""
    y1, v1, y2, v2 = x
    H0 = p["N"] * p["d"] * math.sin(p["theta_M0"])
    f = oracle.force(p, H0 - (y2 - y1)) - oracle.damping(p) * (v2 - v1)
    a2 = (f - F_ext) / p["m2"] - p["g"]
    if mode == "ground":
        return np.array([0.0, 0.0, v2, a2])
    return np.array([v1, -f / p["m1"] - p["g"], v2, a2])


def _central_jacobian(p: dict, x: np.ndarray, mode: str) -> tuple[np.ndarray, np.ndarray]:
    h = 1e-6
    A = np.column_stack([(_oracle_rhs(p, x + h * e, mode, 0.0) - _oracle_rhs(p, x - h * e, mode, 0.0)) / (2 * h)
                         for e in np.eye(4)])
    B = ((_oracle_rhs(p, x, mode, h) - _oracle_rhs(p, x, mode, -h)) / (2 * h)).reshape(4, 1)
    return A, B


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("mode", ("ground", "flight"))
def test_matrices_match_finite_differences_of_the_oracle(preset: str, mode: str) -> None:
    jumper = preset_jumper(preset)
    model = linearize(jumper, mode)
    p = oracle_params(preset)
    A, B = _central_jacobian(p, model.operating_point.x, mode)
    scale = np.max(np.abs(A))
    # Central differences with h = 1e-6 m: truncation ~h^2 F'''/F' < 1e-9, round-off ~1e-9 of max|A|.
    assert np.max(np.abs(model.A - A)) <= 1e-6 * scale
    assert np.allclose(model.B, B, rtol=1e-9, atol=0.0)
    # Outputs y2 and u = H0 - (y2 - y1): exact rows.
    assert np.array_equal(model.C, [[0, 0, 1, 0], [1, 0, -1, 0]])
    assert np.array_equal(model.D, [[0], [0]])
    assert model.state_names == ("y1", "v1", "y2", "v2")
    assert model.input_names == ("F_ext",) and model.output_names == ("y2", "u")


@pytest.mark.parametrize("preset", PRESETS)
def test_ground_point_is_the_static_equilibrium(preset: str) -> None:
    jumper = preset_jumper(preset)
    point = operating_point(jumper, 0)
    p = oracle_params(preset)
    assert oracle.force(p, point.u) == pytest.approx(p["m2"] * p["g"], rel=1e-10)
    assert 0.0 < point.u < jumper.u_max
    assert np.allclose(point.x_dot, 0.0, atol=1e-12)  # at rest: nothing moves
    assert point.x[0] == 0.0 and point.x[2] == pytest.approx(p["N"] * p["d"] * math.sin(p["theta_M0"]) - point.u)


@pytest.mark.parametrize("preset", PRESETS)
def test_poles_are_those_of_the_spring_mass_damper(preset: str) -> None:
    jumper = preset_jumper(preset)
    p = oracle_params(preset)
    C = oracle.damping(p)
    for mode, mass, u in (("ground", jumper.m2, operating_point(jumper, 0).u),
                          ("flight", jumper.m1 * jumper.m2 / (jumper.m1 + jumper.m2), 0.0)):
        h = 1e-7
        k = (oracle.force(p, u + h) - oracle.force(p, u - h)) / (2 * h)  # the oracle's tangent stiffness
        # m x'' + C x' + k x = 0 (x = u in flight with the reduced mass, x = y2 on the ground)
        expected = np.roots([mass, C, k])
        model = linearize(jumper, mode)
        oscillatory = sorted((q for q in model.poles if abs(q) > 1.0), key=lambda q: q.imag)
        assert np.allclose(oscillatory, sorted(expected, key=lambda q: q.imag), rtol=1e-7)
        assert sum(1 for q in model.poles if q == 0) == 2  # y1, v1 at rest / the centre of mass
        omega_n, zeta = model.oscillator
        assert omega_n == pytest.approx(math.sqrt(k / mass), rel=1e-7)
        assert zeta == pytest.approx(C / (2 * math.sqrt(k * mass)), rel=1e-7)


def test_flight_point_falls_freely_with_the_bellow_at_rest() -> None:
    jumper = preset_jumper("nonlinear")
    point = operating_point(jumper, 1)
    assert point.u == 0.0 and point.x[1] == point.x[3] == 0.0
    assert np.allclose(point.x_dot, [0.0, -jumper.g, 0.0, -jumper.g], atol=1e-12)


def test_no_equilibrium_is_a_clear_error() -> None:
    # A bellow far too soft for the upper mass: F(u_max) < m2 g.
    jumper = preset_jumper("nonlinear", m2_g=1000.0)
    with pytest.raises(NoEquilibriumError, match="m2 g"):
        linearize(jumper, "ground")
    with pytest.raises(ValueError, match="mode"):
        linearize(jumper, "orbit")


def test_cli_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["linearize", "--preset", "linear", "--mode", "flight", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"A", "B", "C", "D", "states", "inputs", "outputs", "poles", "operating_point"}
    model = linearize(preset_jumper("linear"), "flight")
    assert np.allclose(out["A"], model.A) and out["states"] == ["y1", "v1", "y2", "v2"]
    assert all(len(p) == 2 for p in out["poles"])  # [re, im]
    assert out["operating_point"]["mode"] == "flight" and out["operating_point"]["u_m"] == 0.0


def test_cli_text_and_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["linearize", "--mode", "ground"]) == 0
    text = capsys.readouterr().out
    assert "poles" in text and "A =" in text and "omega_n" in text
    assert main(["linearize", "--m2-g", "1000"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and len(err.strip().splitlines()) == 1
