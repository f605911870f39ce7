"""The C physics (fmu_src/c) against the Python reference, through the ctypes-bound physics library.

The Python package is the oracle of the C code (ARCHITECTURE.md: the physics exists twice and
cross-validation holds the two together): force, tangent stiffness and stored energy at 10,000
random (design, u) points inside the paper's parameter bounds, the jumper's vector field, its
Jacobian and event indicators at random states, and the whole release jump of the C integrator
against :func:`tmpjump.simulation.solver.release_jump`. A second, independent check of the C force uses
tests/oracle_model.py (the paper's literal acos form), and the analytic stiffness and Jacobian are
checked against finite differences of the C functions themselves.

Measured on the development machine (x86_64, gcc 12, numpy 2.4): C and Python force, stiffness and
energy agree to within 4 ulps at all 10,000 points (measured: bit-identical).
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

import oracle_model as oracle
from tmpjump.model import bellow_force as py_force
from tmpjump.model import kinematics
from tmpjump.model.design import TMPDesign
from tmpjump.model.jumper import Jumper
from tmpjump.model.dynamics import FLIGHT, GROUND, JumperSystem
from tmpjump.model.presets import preset_design, preset_jumper
from tmpjump.simulation.solver import release_jump

DP = ctypes.POINTER(ctypes.c_double)
CREASE_LAWS = ("secant", "tangent")
LIFTOFF = ("contact-force", "spring-only")
# Indices of tmp_batch.h's result vector.
AIRTIME, CLEARANCE, T_LIFTOFF, T_LANDING, F_MAX, STORED_ENERGY, R_N, K_EQ, C, H0 = range(10)
APEX_OFFSET = 1e-9  # tmp_physics.h TMP_APEX_OFFSET: the apex indicator is v1 + this


def ptr(a: np.ndarray):
    return a.ctypes.data_as(DP)


def params(lib, jumper: Jumper) -> np.ndarray:
    """The C parameter vector of a jumper, in the order the library declares."""
    values = jumper.to_dict()
    values["crease_law"] = CREASE_LAWS.index(values["crease_law"])
    values["liftoff"] = LIFTOFF.index(values["liftoff"])
    names = lib.tmp_param_names().decode().split(",")
    return np.array([float(values[name]) for name in names])


def random_jumpers(count: int, seed: int) -> list[Jumper]:
    """Designs inside the paper's parametric bounds (6 <= N <= 10, 20-40 mm, 30-70 deg), both laws."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        design = TMPDesign(
            N=int(rng.integers(6, 11)), alpha=math.radians(rng.uniform(30, 70)),
            c=rng.uniform(0.020, 0.040), d=rng.uniform(0.020, 0.040),
            l=rng.uniform(0.020, 0.040), m=rng.uniform(0.020, 0.040),
            kM_hat=float(rng.choice([0.0186, 0.0946])), kS_hat=float(rng.choice([0.0186, 0.0946])),
            crease_law=CREASE_LAWS[i % 2])
        out.append(Jumper(design, eta=rng.uniform(0.8, 1.0), m1=rng.uniform(0.01, 0.03),
                          m2=rng.uniform(0.01, 0.03), u_max=rng.uniform(0.2, 0.8) * design.full_fold_compression,
                          liftoff=LIFTOFF[(i // 2) % 2]))
    return out


def bellow_curve(lib, jumper: Jumper, u: np.ndarray) -> tuple[np.ndarray, ...]:
    n = u.size
    F, k, U, th = (np.empty(n) for _ in range(4))
    status = (ctypes.c_int * n)()
    msg = ctypes.create_string_buffer(300)
    assert lib.tmp_bellow_curve(ptr(params(lib, jumper)), n, ptr(u), ptr(F), ptr(k), ptr(U), ptr(th), status,
                                msg, 300) == 0, msg.value
    return F, k, U, th, np.array(status)


def jumper_field(lib, jumper: Jumper, mode: int, F_ext: float, x: np.ndarray):
    dx, A, B, z = np.empty(4), np.empty(16), np.empty(4), np.empty(5)
    msg = ctypes.create_string_buffer(300)
    assert lib.tmp_jumper_field(ptr(params(lib, jumper)), mode, F_ext, ptr(np.ascontiguousarray(x)), ptr(dx),
                                ptr(A), ptr(B), ptr(z), msg, 300) == 0, msg.value
    return dx, A.reshape(4, 4), B, z


def c_release_jump(lib, jumper: Jumper, linear: bool = False, rtol: float = 0.0) -> tuple[int, np.ndarray, str]:
    out = np.empty(12)
    msg = ctypes.create_string_buffer(400)
    status = lib.tmp_release_jump(ptr(params(lib, jumper)), int(linear), rtol, 0.0, 0.0, ptr(out), msg, 400)
    return status, out, msg.value.decode()


@pytest.fixture(scope="module")
def sample() -> list[tuple[Jumper, np.ndarray]]:
    """2,000 random jumpers with 5 random compressions each: 10,000 (design, u) points."""
    rng = np.random.default_rng(20240611)
    out = []
    for j in random_jumpers(2000, seed=7):
        lo, hi = j.design.full_stretch_compression, j.design.full_fold_compression
        out.append((j, rng.uniform(lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo), 5)))
    return out


def test_parameter_order_is_the_models(native_physics_library) -> None:
    names = native_physics_library.tmp_param_names().decode().split(",")
    assert names == ["N", "alpha", "c", "d", "l", "m", "kM_hat", "kS_hat", "theta_M0", "theta_1", "theta_2",
                     "main_fold_coefficient", "crease_law", "eta", "m1", "m2", "u_max", "g", "liftoff"]
    results = native_physics_library.tmp_result_names().decode().split(",")
    assert results[:4] == ["airtime", "clearance", "t_liftoff", "t_landing"] and len(results) == 12


def ulps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| in units in the last place of b (the spacing of doubles at |b|)."""
    return np.abs(a - b) / np.spacing(np.abs(b))


def rounding_bounds(design, u: np.ndarray) -> dict[str, np.ndarray]:
    """How far two correct evaluations of theta_M, F, k_t and U may differ at ``u`` by rounding alone.

    Both sides run the same algebra, but the maths library's tan/atan/asin may round differently
    (the C library vs NumPy's ufuncs, whose SIMD kernels are chosen by processor): a few ulps in the
    fold angles. That moves each value by 4 ulps of itself plus its slope times the compression that
    a 4-ulp change of theta_M stands for. The energy is also a difference of two crease-energy
    antiderivatives (crease.Crease.energy), so near its zero it carries 4 ulps of the design's energy
    scale (the largest U over the reachable range) as an absolute term. Each bound is built from
    the Python reference alone (slopes by central differences), never from the C values.
    """
    lo, hi = design.full_stretch_compression, design.full_fold_compression
    h = 1e-7 * (hi - lo)
    theta = kinematics.theta_M(design, u)
    dtheta_du = (kinematics.theta_M(design, u + h) - kinematics.theta_M(design, u - h)) / (2 * h)
    dk_du = (py_force.tangent_stiffness(design, u + h) - py_force.tangent_stiffness(design, u - h)) / (2 * h)
    du = 4 * np.spacing(np.abs(theta)) / np.abs(dtheta_du)
    span = np.linspace(lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo), 9)
    energy_scale = float(np.max(np.abs(py_force.stored_energy(design, span))))
    own = {"F": py_force.force(design, u), "k_t": py_force.tangent_stiffness(design, u),
           "energy": py_force.stored_energy(design, u), "theta_M": theta}
    slope = {"F": own["k_t"], "k_t": dk_du, "energy": own["F"], "theta_M": dtheta_du}
    return {key: 4 * np.spacing(np.abs(own[key])) + np.abs(slope[key]) * du
            + (4 * np.spacing(energy_scale) if key == "energy" else 0.0) for key in own}


def test_force_stiffness_energy_match_python_at_10000_random_points(native_physics_library, sample) -> None:
    # The C and the Python physics perform the same operations (the same closed-form algebra for
    # the fold angles, MODEL.md's formulas, the same order): they may differ only where a maths
    # library function rounds differently, as bounded by rounding_bounds. A planted change of a
    # formula moves a value by far more (a relative 1e-12 is already ~1e3 of these bounds).
    worst = {"F": 0.0, "k_t": 0.0, "energy": 0.0, "theta_M": 0.0}
    for jumper, u in sample:
        F, k, U, th, status = bellow_curve(native_physics_library, jumper, u)
        assert np.all(status == 0)
        d = jumper.design
        bounds = rounding_bounds(d, u)
        for key, c_value, py_value in (("F", F, py_force.force(d, u)), ("k_t", k, py_force.tangent_stiffness(d, u)),
                                       ("energy", U, py_force.stored_energy(d, u)),
                                       ("theta_M", th, kinematics.theta_M(d, u))):
            worst[key] = max(worst[key], float(np.max(np.abs(c_value - py_value) / bounds[key])))
    print("max difference C vs Python over 10,000 points, in units of the rounding bound:", worst)
    assert max(worst.values()) <= 1.0


def test_force_agrees_with_the_independent_oracle(native_physics_library, sample) -> None:
    # The oracle uses the paper's literal acos form of eq. 4, which loses digits as theta_M -> 0
    # (MODEL.md): the comparison stays below 90 % of the way to the fully folded state, where both
    # forms agree to 1e-12 (measured worst 2e-14; next to full folding the acos form is off by up to 3e-9).
    worst = 0.0
    for jumper, u in sample[:80]:
        lo, hi = jumper.design.full_stretch_compression, jumper.design.full_fold_compression
        u = u[u < lo + 0.9 * (hi - lo)]
        F, *_ = bellow_curve(native_physics_library, jumper, u)
        expected = np.array([oracle.force(jumper.design.to_dict(), float(x)) for x in u])
        worst = max(worst, float(np.max(np.abs(F - expected) / np.abs(expected), initial=0.0)))
    assert worst < 1e-12


def test_tangent_stiffness_is_the_derivative_of_the_force(native_physics_library, sample) -> None:
    for jumper, u in sample[:200]:
        span = jumper.design.full_fold_compression - jumper.design.full_stretch_compression
        h = 1e-6 * span
        inside = u[(u - h > jumper.design.full_stretch_compression + 1e-3 * span)
                   & (u + h < jumper.design.full_fold_compression - 1e-3 * span)]
        if inside.size == 0:
            continue
        _, k, *_ = bellow_curve(native_physics_library, jumper, inside)
        F_plus, *_ = bellow_curve(native_physics_library, jumper, inside + h)
        F_minus, *_ = bellow_curve(native_physics_library, jumper, inside - h)
        fd = (F_plus - F_minus) / (2 * h)
        # central differences: truncation ~ h^2 F''' and round-off ~ eps F / h; the sec^2 kinks of the
        # crease law (breakpoints) are avoided by the tolerance only where a point sits within h of one
        close = np.isclose(k, fd, rtol=1e-5, atol=1e-6 * np.max(np.abs(fd)))
        assert np.mean(close) > 0.95 and np.all(np.isclose(k, fd, rtol=5e-2, atol=1e-3 * np.max(np.abs(fd))))


def test_jumper_field_jacobian_and_indicators_match_python(native_physics_library) -> None:
    rng = np.random.default_rng(3)
    for jumper in random_jumpers(40, seed=11):
        system = JumperSystem(jumper)
        for _ in range(5):
            u = rng.uniform(0.5 * jumper.design.full_stretch_compression, 0.9 * jumper.u_max)
            y1 = rng.uniform(0.0, 0.3)
            x = np.array([y1, rng.normal(0, 2), y1 + jumper.H0 - u, rng.normal(0, 2)])
            F_ext = rng.uniform(-1, 3)
            for mode in (GROUND, FLIGHT):
                dx, A, B, z = jumper_field(native_physics_library, jumper, mode, F_ext, x)
                np.testing.assert_allclose(dx, system.derivatives(x, mode, F_ext), rtol=1e-12, atol=1e-12)
                np.testing.assert_allclose(A, system.jacobian(x, mode), rtol=1e-12, atol=1e-12)
                np.testing.assert_allclose(B, system.input_jacobian(mode), rtol=1e-15)
                if mode == GROUND:
                    assert z[0] == pytest.approx(system.liftoff_indicator(x), rel=1e-12, abs=1e-14)
                else:
                    assert (z[1], z[2]) == (x[0], x[1] + APEX_OFFSET)
                span = jumper.design.full_fold_compression - jumper.design.full_stretch_compression
                assert z[3] == pytest.approx(u - jumper.design.full_stretch_compression - 1e-12 * span, abs=1e-14)
                assert z[4] == pytest.approx(jumper.design.full_fold_compression - 1e-12 * span - u, abs=1e-14)


def test_a_non_finite_state_gives_a_non_finite_field(native_physics_library) -> None:
    # The C integrator checks finiteness once per attempt (tmp_ode.h), which holds only if no
    # non-finite state can give a finite derivative: the spring force of a non-finite compression
    # must be NaN (the clamp into the admissible range would make an infinite one finite).
    jumper = preset_jumper("nonlinear")
    for bad in (math.nan, math.inf, -math.inf):
        for at in (0, 2):  # a position: the compression is not finite
            for mode in (GROUND, FLIGHT):
                x = np.array([0.0, 0.0, jumper.H0 - 0.5 * jumper.u_max, 0.0])
                x[at] = bad
                dx, *_ = jumper_field(native_physics_library, jumper, mode, 0.0, x)
                assert not np.isfinite(dx[3]), (bad, at, mode, dx)


def test_jacobian_matches_finite_differences_of_the_c_field(native_physics_library) -> None:
    jumper = preset_jumper("nonlinear")
    x = np.array([0.05, 0.7, 0.05 + jumper.H0 - 0.04, -1.1])
    for mode in (GROUND, FLIGHT):
        _, A, B, _ = jumper_field(native_physics_library, jumper, mode, 0.3, x)
        fd = np.empty((4, 4))
        for c in range(4):
            h = 1e-6
            e = np.zeros(4)
            e[c] = h
            fd[:, c] = (jumper_field(native_physics_library, jumper, mode, 0.3, x + e)[0]
                        - jumper_field(native_physics_library, jumper, mode, 0.3, x - e)[0]) / (2 * h)
        np.testing.assert_allclose(A, fd, rtol=1e-6, atol=1e-6)
        fd_B = (jumper_field(native_physics_library, jumper, mode, 0.3 + 1e-4, x)[0]
                - jumper_field(native_physics_library, jumper, mode, 0.3 - 1e-4, x)[0]) / 2e-4
        np.testing.assert_allclose(B, fd_B, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("preset", ["nonlinear", "linear"])
def test_c_release_jump_matches_the_reference(native_physics_library, native_jump_references, preset) -> None:
    ref = native_jump_references[preset]
    status, out, msg = c_release_jump(native_physics_library, preset_jumper(preset))
    assert status == 0, msg
    for index, expected in ((AIRTIME, ref.airtime), (CLEARANCE, ref.clearance), (T_LIFTOFF, ref.t_liftoff),
                            (T_LANDING, ref.t_landing)):
        assert out[index] == pytest.approx(expected, rel=1e-6)
    for index, expected in ((F_MAX, ref.F_max), (STORED_ENERGY, ref.stored_energy), (R_N, ref.R_n),
                            (K_EQ, ref.k_eq), (C, ref.C), (H0, ref.H0)):
        assert out[index] == pytest.approx(expected, rel=1e-12)


def test_c_release_jump_of_the_equivalent_linear_jumper(native_physics_library) -> None:
    jumper = preset_jumper("nonlinear")
    ref = release_jump(jumper, linear=True)
    status, out, msg = c_release_jump(native_physics_library, jumper, linear=True)
    assert status == 0, msg
    assert out[AIRTIME] == pytest.approx(ref.airtime, rel=1e-6)
    assert out[CLEARANCE] == pytest.approx(ref.clearance, rel=1e-6)
    assert out[R_N] == pytest.approx(1.0, rel=1e-14)


@pytest.mark.parametrize("option", [{"main_fold_coefficient": 8.0}, {"crease_law": "tangent"}])
def test_c_release_jump_when_the_landing_starts_the_next_flight_at_once(native_physics_library, option) -> None:
    """With these options the bellow still pulls at landing, so a new flight starts at the landing
    instant; the release jump must report the completed first flight (a regression: it reported the
    new flight's clearance, 1e-12 m, and its lift-off time)."""
    jumper = preset_jumper("nonlinear", design=preset_jumper("nonlinear").design.replace(**option))
    for linear in (False, True):
        ref = release_jump(jumper, linear=linear)
        status, out, msg = c_release_jump(native_physics_library, jumper, linear=linear)
        assert status == 0, msg
        for index, expected in ((AIRTIME, ref.airtime), (CLEARANCE, ref.clearance),
                                (T_LIFTOFF, ref.t_liftoff), (T_LANDING, ref.t_landing)):
            assert out[index] == pytest.approx(expected, rel=1e-6), (option, linear, index)


def test_c_integrator_converges_as_the_tolerance_tightens(native_physics_library, native_jump_references) -> None:
    ref = native_jump_references["nonlinear"]
    errors = []
    for rtol in (1e-5, 1e-7, 1e-9):
        status, out, _ = c_release_jump(native_physics_library, preset_jumper("nonlinear"), rtol=rtol)
        assert status == 0
        errors.append(abs(out[AIRTIME] - ref.airtime) / ref.airtime)
    assert errors[0] > errors[1] > errors[2] and errors[2] < 1e-7


def test_batch_equals_single_calls_and_keeps_failures_per_row(native_physics_library) -> None:
    lib = native_physics_library
    jumpers = random_jumpers(6, seed=5)
    rows = [params(lib, j) for j in jumpers]
    bad = rows[0].copy()
    bad[1] = 2.0  # alpha = 2 rad > 90 deg
    rows.insert(2, bad)
    P = np.ascontiguousarray(rows)
    R = np.empty((len(rows), 12))
    status = (ctypes.c_int * len(rows))()
    failures = lib.tmp_release_jump_batch(len(rows), ptr(P), 0, 0.0, 0.0, 0.0, ptr(R), status)
    status = np.array(status)
    assert status[2] == 1 and np.all(np.isnan(R[2]))
    assert failures == int(np.sum(status != 0))
    for i, row in enumerate(rows):
        if status[i] == 0:
            single = np.empty(12)
            assert lib.tmp_release_jump(ptr(row), 0, 0.0, 0.0, 0.0, ptr(single), None, 0) == 0
            np.testing.assert_array_equal(R[i], single)


@pytest.mark.parametrize("change, name", [({"alpha": 2.0}, "alpha"), ({"N": 2.5}, "N"), ({"u_max": 0.5}, "u_max"),
                                          ({"eta": 0.0}, "eta"), ({"theta_2": 0.5}, "theta_2"),
                                          ({"crease_law": 3}, "crease_law"), ({"m1": float("nan")}, "m1")])
def test_invalid_parameters_are_rejected_by_name(native_physics_library, change, name) -> None:
    lib = native_physics_library
    p = params(lib, preset_jumper("nonlinear"))
    names = lib.tmp_param_names().decode().split(",")
    for key, value in change.items():
        p[names.index(key)] = value
    msg = ctypes.create_string_buffer(300)
    assert lib.tmp_params_check(ptr(p), msg, 300) == 1
    assert msg.value.decode().startswith(f"invalid {name} = ")


def test_fold_limit_ends_the_c_release_jump_like_the_reference(native_physics_library) -> None:
    # theta_M0 = 75 deg: the released bellow overshoots to full stretch (reference: t = 0.0274908 s)
    jumper = preset_jumper("nonlinear", design=preset_design("nonlinear", theta_M0_deg=75))
    from tmpjump.errors import FoldLimitError

    with pytest.raises(FoldLimitError) as info:
        release_jump(jumper)
    status, out, msg = c_release_jump(native_physics_library, jumper)
    assert status == 3 and np.all(np.isnan(out))
    t = float(msg.split("t = ")[1].split(" s")[0])
    assert t == pytest.approx(info.value.time, rel=1e-6)
    assert "full stretch" in msg


def test_compressions_outside_the_reachable_range_are_flagged(native_physics_library) -> None:
    jumper = preset_jumper("nonlinear")
    lo, hi = jumper.design.full_stretch_compression, jumper.design.full_fold_compression
    u = np.array([lo - 1e-3, 0.01, hi + 1e-3, float("nan")])
    F, k, U, th, status = bellow_curve(native_physics_library, jumper, u)
    assert list(status) == [2, 0, 2, 4]
    assert np.isfinite(F[1]) and np.isnan(F[[0, 2, 3]]).all()
