"""Every quantity of the C physics against the independent oracle directly (tests/oracle_model.py).

tests/test_native_physics.py holds the C code to the Python package, which was ported to match it
operation by operation; a mistake made in both would pass there. Here the C library
(``libtmpphysics.so`` through its ctypes binding, black-box: parameter vectors in, numbers out) meets
the oracle, which has its own formulas (eq. 4 in the literal acos form, the sub-fold factor as
printed, the energy by quadrature of the force, the jump in (u, du/dt) or [y1, v1, y2, v2] by
DOP853): the force, the tangent stiffness (against Richardson-extrapolated central differences of
the oracle's force), the stored energy, theta_M, H0, k_eq, C, R_n, the jumper's vector field and
its Jacobian (against the equations of MODEL.md evaluated with the oracle's force), and the
release jump.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

import oracle_model as om

DP = ctypes.POINTER(ctypes.c_double)
CODES = {"crease_law": {"secant": 0.0, "tangent": 1.0}, "liftoff": {"contact-force": 0.0, "spring-only": 1.0}}
GROUND, FLIGHT = 0, 1


def ptr(a: np.ndarray):
    return a.ctypes.data_as(DP)


def vector(lib, p: dict) -> np.ndarray:
    """The C parameter vector of an oracle parameter dict, in the order the library declares."""
    q = {**om.DEFAULTS, **p}
    values = {k: CODES[k][q[k]] if k in CODES else float(q[k]) for k in lib.tmp_param_names().decode().split(",")}
    return np.array(list(values.values()))


def random_jumpers(count: int, seed: int) -> list[dict]:
    """Oracle parameter dicts inside the parametric study's bounds, over both laws and criteria."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        p = dict(N=int(rng.integers(6, 11)), alpha=math.radians(rng.uniform(30, 70)),
                 c=rng.uniform(0.020, 0.040), d=rng.uniform(0.020, 0.040), l=rng.uniform(0.020, 0.040),
                 m=rng.uniform(0.020, 0.040), kM_hat=float(rng.choice([0.0186, 0.0946])) * rng.uniform(0.5, 2),
                 kS_hat=float(rng.choice([0.0186, 0.0946])) * rng.uniform(0.5, 2),
                 theta_M0=math.radians(rng.uniform(45, 75)), main_fold_coefficient=float(rng.choice([8.0, 32.0])),
                 crease_law=("secant", "tangent")[i % 2], eta=rng.uniform(0.6, 1.0), m1=rng.uniform(0.01, 0.03),
                 m2=rng.uniform(0.01, 0.03), liftoff=("contact-force", "spring-only")[(i // 2) % 2])
        H0 = p["N"] * p["d"] * math.sin(p["theta_M0"])
        p["u_max"] = rng.uniform(0.2, 0.6) * H0
        out.append(p)
    return out


def curve(lib, p: dict, u: np.ndarray) -> tuple[np.ndarray, ...]:
    n = u.size
    F, k, U, th = (np.empty(n) for _ in range(4))
    status = (ctypes.c_int * n)()
    msg = ctypes.create_string_buffer(300)
    assert lib.tmp_bellow_curve(ptr(vector(lib, p)), n, ptr(np.ascontiguousarray(u)), ptr(F), ptr(k), ptr(U),
                                ptr(th), status, msg, 300) == 0, msg.value
    assert list(status) == [0] * n
    return F, k, U, th


def oracle_stiffness(p: dict, u: float, h: float) -> float:
    """dF/du by Richardson extrapolation of central differences of the oracle's force (error ~h^4)."""
    d1 = (om.force(p, u + h) - om.force(p, u - h)) / (2 * h)
    d2 = (om.force(p, u + 2 * h) - om.force(p, u - 2 * h)) / (4 * h)
    return (4 * d1 - d2) / 3


def interior_points(p: dict, count: int, rng) -> np.ndarray:
    """Compressions away from full stretch and full folding (the oracle's acos form of eq. 4 loses
    digits near full folding, MODEL.md) and away from the crease-law kinks (where F is only C1)."""
    Nd, s0 = p["N"] * p["d"], math.sin(p["theta_M0"])
    lo, hi = -Nd * (1 - s0), Nd * s0
    u = rng.uniform(lo + 0.05 * (hi - lo), lo + 0.85 * (hi - lo), 4 * count)
    kinks = np.array(om._u_breakpoints({**om.DEFAULTS, **p}))
    if kinks.size == 0:
        return u[:count]
    far = np.all(np.abs(u[:, None] - kinks[None, :]) > 1e-3 * (hi - lo), axis=1)
    return u[far][:count]


@pytest.fixture(scope="module")
def jumpers() -> list[dict]:
    return [om.PRESETS["nonlinear"], om.PRESETS["linear"], om.PRESETS["parametric-base"]] + random_jumpers(12, 5)


def test_force_stiffness_energy_and_theta_M_against_the_oracle(native_physics_library, jumpers):
    rng = np.random.default_rng(17)
    worst = dict(F=0.0, k_t=0.0, U=0.0, theta_M=0.0)
    for p in jumpers:
        u = interior_points(p, 6, rng)
        F, k, U, th = curve(native_physics_library, p, u)
        span = p["N"] * p["d"]
        scale_F = max(abs(om.force(p, x)) for x in u)
        for i, x in enumerate(u):
            worst["F"] = max(worst["F"], abs(F[i] - om.force(p, x)) / scale_F)
            worst["theta_M"] = max(worst["theta_M"], abs(th[i] - om.theta_M(p, x)))
            k_ref = oracle_stiffness(p, x, 1e-4 * span)
            worst["k_t"] = max(worst["k_t"], abs(k[i] - k_ref) / max(abs(k_ref), 1e-3 * scale_F / span))
            U_ref = om.energy(p, x)
            worst["U"] = max(worst["U"], abs(U[i] - U_ref) / max(abs(U_ref), 1e-6 * scale_F * span))
    print("worst C vs oracle:", worst)
    # measured: F 7e-15, theta_M 0 rad, k_t 6e-11 (the finite differences' own error), U 5e-12
    assert worst["F"] < 1e-12 and worst["theta_M"] < 1e-13
    assert worst["k_t"] < 1e-7
    assert worst["U"] < 1e-10


def test_the_energy_is_also_the_crease_energy_sum_of_the_oracle(native_physics_library):
    """MODEL.md: U(u) = A_M (N-1) int M_M + A_S N int M_S, a second independent form of the energy."""
    for p in (om.PRESETS["nonlinear"], {**om.PRESETS["linear"], "crease_law": "tangent"}):
        u = np.linspace(-0.02, 0.11, 7)
        _, _, U, _ = curve(native_physics_library, p, u)
        expected = np.array([om.crease_energy(p, float(x)) for x in u])
        np.testing.assert_allclose(U, expected, rtol=1e-10, atol=1e-15)


def release(lib, p: dict, linear: bool = False, rtol: float = 1e-12) -> np.ndarray:
    out = np.empty(12)
    msg = ctypes.create_string_buffer(400)
    status = lib.tmp_release_jump(ptr(vector(lib, p)), int(linear), rtol, 1e-14, 0.0, ptr(out), msg, 400)
    assert status == 0, msg.value
    names = lib.tmp_result_names().decode().split(",")
    return dict(zip(names, out))


@pytest.mark.parametrize("name, changes", [
    ("nonlinear", {}), ("linear", {}), ("nonlinear", {"main_fold_coefficient": 8.0}),
    ("linear", {"liftoff": "spring-only", "eta": 0.7}),
    ("parametric-base", {"u_max": 0.07}),
])
def test_release_jump_and_its_metrics_against_the_oracle(native_physics_library, name, changes):
    p = {**om.PRESETS[name], **changes}
    for linear in (False, True):
        got = release(native_physics_library, p, linear)
        expected = om.jump(p, linear=linear)
        # DP5(4) at rtol 1e-12 against DOP853 at 1e-12 (measured worst 3e-10 relative; the tangent
        # crease law is left to the force and energy tests: the oracle's jump takes 3 s with it)
        for key in ("airtime", "clearance", "t_liftoff", "t_landing"):
            assert got[key] == pytest.approx(expected[key], rel=2e-9), (key, linear)
        for key in ("F_max", "k_eq", "C", "H0"):
            assert got[key] == pytest.approx(expected[key], rel=1e-12), (key, linear)
        for key in ("stored_energy", "R_n"):
            assert got[key] == pytest.approx(expected[key], rel=1e-10), (key, linear)
    assert got["C"] == pytest.approx(om.damping(p), rel=1e-12)
    assert release(native_physics_library, p)["R_n"] == pytest.approx(om.nonlinearity_ratio(p), rel=1e-10)


def oracle_field(p: dict, mode: int, F_ext: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """dx/dt and the lift-off indicator from MODEL.md "Jump dynamics" with the oracle's F and C."""
    q = {**om.DEFAULTS, **p}
    y1, v1, y2, v2 = x
    H0 = q["N"] * q["d"] * math.sin(q["theta_M0"])
    F = om.force(q, H0 - (y2 - y1))
    f = F - om.damping(q) * (v2 - v1)
    a2 = (f - F_ext) / q["m2"] - q["g"]
    dx = np.array([0.0, 0.0, v2, a2]) if mode == GROUND else np.array([v1, (-f - q["m1"] * q["g"]) / q["m1"], v2, a2])
    R = q["m1"] * q["g"] + (F if q["liftoff"] == "spring-only" else f)
    return dx, R


def test_vector_field_jacobian_and_lift_off_indicator_against_the_oracle(native_physics_library, jumpers):
    lib = native_physics_library
    rng = np.random.default_rng(23)
    for p in jumpers[:8]:
        H0 = p["N"] * p["d"] * math.sin(p["theta_M0"])
        for _ in range(3):
            u = float(interior_points(p, 1, rng)[0])
            y1 = rng.uniform(0.0, 0.2)
            x = np.array([y1, rng.normal(0, 2), y1 + H0 - u, rng.normal(0, 2)])
            F_ext = rng.uniform(-1, 3)
            for mode in (GROUND, FLIGHT):
                dx, A, B, z = (np.empty(4), np.empty(16), np.empty(4), np.empty(5))
                msg = ctypes.create_string_buffer(300)
                assert lib.tmp_jumper_field(ptr(vector(lib, p)), mode, F_ext, ptr(x), ptr(dx), ptr(A), ptr(B),
                                            ptr(z), msg, 300) == 0, msg.value
                ref, R = oracle_field(p, mode, F_ext, x)
                np.testing.assert_allclose(dx, ref, rtol=1e-11, atol=1e-11)
                if mode == GROUND:
                    assert z[0] == pytest.approx(R, rel=1e-11, abs=1e-13)
                # the Jacobian against central differences of the oracle's field
                fd = np.empty((4, 4))
                for c in range(4):
                    e = np.zeros(4)
                    e[c] = 1e-6
                    fd[:, c] = (oracle_field(p, mode, F_ext, x + e)[0] - oracle_field(p, mode, F_ext, x - e)[0]) / 2e-6
                np.testing.assert_allclose(A.reshape(4, 4), fd, rtol=1e-5, atol=1e-5 * np.max(np.abs(fd)))
                fd_B = (oracle_field(p, mode, F_ext + 1e-3, x)[0] - oracle_field(p, mode, F_ext - 1e-3, x)[0]) / 2e-3
                np.testing.assert_allclose(B, fd_B, rtol=1e-9, atol=1e-12)
