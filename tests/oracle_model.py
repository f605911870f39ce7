"""Independent oracle implementation of the TMP jumper model (``docs/MODEL.md``).

This module is a *second* implementation of the model, written on purpose in a
different style from the obvious vectorised one so that a mistake shared with
the main implementation is unlikely:

* scalar ``math`` functions everywhere (no numpy vectorisation in the physics);
* ``theta_S`` from the paper's literal eq. (4), the ``acos`` form
  ``theta_S = acos(sin(theta_G/2) / sin(alpha))`` with eq. (3)
  ``theta_G = 2 atan(tan(alpha) cos(theta_M))`` (not the ``tan`` shortcut);
* the sub-fold factor of eq. (1) literally as printed,
  ``cos^3(theta_G/2) sin(theta_M) / (cos(alpha) sin(theta_S))``;
* the ``tangent`` crease moment by numerical quadrature of ``k(s)``;
* the stored energy ``U(u)`` by numerical quadrature of ``F`` over ``[0, u]``;
* the jump by ``scipy.integrate.solve_ivp`` (DOP853) with hand-written event
  functions for lift-off, apexes of the lower mass and landing;
* any number of flights (``free_run``) in other coordinates than the package's
  ``[y1, v1, y2, v2]``: the compression ``u`` and its rate ``w = du/dt`` only, with the
  centre of mass in free fall written in closed form while airborne, and the landing and
  lift-off jumps of ``w`` derived from momentum (MODEL.md "After a landing").

Everything is SI (m, kg, s, N, rad).  Only ``math``, ``numpy`` (for arrays of
inputs and nothing in the physics) and ``scipy`` are used; nothing is imported
from the project under test.

Public API
----------
``PRESETS``, ``theta_M``, ``theta_G``, ``theta_S``, ``force``, ``force_parts``,
``energy``, ``k_eq``, ``nonlinearity_ratio``, ``damping``,
``u_max_from_folding_ratio``, ``fold_lengths``, ``jump``, ``free_run``, ``ground_reaction``.
(``crease_energy`` and ``crease_stiffness``/``crease_moment`` are extra helpers.)

Conventions (MODEL.md "Units and conventions"): ``u`` is the compression of
the bellow (u > 0 shortens it); ``F(u) > 0`` pushes the two end masses apart.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import integrate

__all__ = [
    "PRESETS",
    "DEFAULTS",
    "theta_M",
    "theta_G",
    "theta_S",
    "force",
    "force_parts",
    "energy",
    "crease_energy",
    "crease_stiffness",
    "crease_moment",
    "k_eq",
    "nonlinearity_ratio",
    "damping",
    "u_max_from_folding_ratio",
    "fold_lengths",
    "jump",
    "free_run",
    "ground_reaction",
    "grazing_margin",
]

_DEG = math.pi / 180.0

# Optional keys and their defaults (MODEL.md "Design parameters", "Force", "Jump dynamics").
DEFAULTS = {
    "theta_M0": 60.0 * _DEG,
    "theta_1": 38.0 * _DEG,
    "theta_2": 70.0 * _DEG,
    "main_fold_coefficient": 32.0,
    "crease_law": "secant",
    "g": 9.81,
    "liftoff": "contact-force",
}

# A_S (sub-fold coefficient of eq. 1), fixed at the printed 32 by MODEL.md.
_SUB_FOLD_COEFFICIENT = 32.0


def _with_defaults(p: dict) -> dict:
    q = dict(DEFAULTS)
    q.update(p)
    return q


def u_max_from_folding_ratio(p: dict, R_F: float) -> float:
    """u_max for a folding ratio R_F (MODEL.md "Energy metrics", paper eq. 7).

    R_F = (90 deg - theta_Mf)/90 deg  =>  theta_Mf = (1 - R_F) * 90 deg, and
    u_max = N d (sin theta_M0 - sin theta_Mf).
    """
    q = _with_defaults(p)
    theta_Mf = (1.0 - R_F) * (math.pi / 2.0)
    return q["N"] * q["d"] * (math.sin(q["theta_M0"]) - math.sin(theta_Mf))


def _preset(N, alpha_deg, c, d, l, m, kM_hat, kS_hat, eta=None, m1=None, m2=None, u_max=None):
    p = dict(DEFAULTS)
    p.update(
        N=N,
        alpha=alpha_deg * _DEG,
        c=c * 1e-3,
        d=d * 1e-3,
        l=l * 1e-3,
        m=m * 1e-3,
        kM_hat=kM_hat,
        kS_hat=kS_hat,
    )
    if eta is not None:
        p["eta"] = eta
    if m1 is not None:
        p["m1"] = m1 * 1e-3
    if m2 is not None:
        p["m2"] = m2 * 1e-3
    if u_max is not None:
        p["u_max"] = u_max
    return p


# MODEL.md "Presets" table (converted to SI here, at the edge).
PRESETS: dict[str, dict] = {
    "nonlinear": _preset(8, 30.0, 21.1, 34.2, 39.9, 23.2, 0.0186, 0.0946, 0.89, 17.7, 17.6, 0.110),
    "linear": _preset(8, 50.0, 34.0, 21.6, 31.7, 39.1, 0.0946, 0.0186, 0.85, 17.9, 17.9, 0.110),
    "baseline": _preset(8, 40.0, 30.0, 30.0, 30.0, 30.0, 0.005, 0.005),
    "parametric-base": _preset(8, 50.0, 30.0, 30.0, 30.0, 30.0, 0.0186, 0.0946, 0.89, 17.7, 17.6),
}
PRESETS["parametric-base"]["u_max"] = u_max_from_folding_ratio(PRESETS["parametric-base"], 0.75)


# --------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------
def _finite(name, v):
    try:
        fv = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"parameter {name} = {v!r} is not a number") from None
    if not math.isfinite(fv):
        raise ValueError(f"parameter {name} = {v!r} must be finite")
    return fv


def _check_design(q: dict) -> None:
    """Reject invalid designs (MODEL.md "Limits")."""
    for key in ("N", "alpha", "c", "d", "l", "m", "kM_hat", "kS_hat", "theta_M0", "theta_1",
                "theta_2", "main_fold_coefficient"):
        if key not in q:
            raise ValueError(f"missing parameter {key}")
        _finite(key, q[key])
    if q["N"] < 1:
        raise ValueError(f"parameter N = {q['N']} must be >= 1")
    if not (0.0 < q["alpha"] < math.pi / 2):
        raise ValueError(f"parameter alpha = {q['alpha']} rad must be in (0, pi/2)")
    if not (0.0 < q["theta_M0"] < math.pi / 2):
        raise ValueError(f"parameter theta_M0 = {q['theta_M0']} rad must be in (0, pi/2)")
    for key in ("c", "d", "l", "m", "kM_hat", "kS_hat", "theta_1", "theta_2"):
        if q[key] <= 0.0:
            raise ValueError(f"parameter {key} = {q[key]} must be > 0")
    if q["crease_law"] not in ("secant", "tangent"):
        raise ValueError(f"parameter crease_law = {q['crease_law']!r} must be 'secant' or 'tangent'")


def _check_jump(q: dict) -> None:
    for key in ("eta", "m1", "m2", "u_max", "g"):
        if key not in q:
            raise ValueError(f"missing parameter {key} (needed for a jump)")
        _finite(key, q[key])
    if not (0.0 < q["eta"] <= 1.0):
        raise ValueError(f"parameter eta = {q['eta']} must be in (0, 1]")
    for key in ("m1", "m2"):
        if q[key] <= 0.0:
            raise ValueError(f"parameter {key} = {q[key]} must be > 0")
    lo, hi = _reachable_range(q)
    if not (lo < q["u_max"] < hi) or q["u_max"] <= 0.0:
        raise ValueError(f"parameter u_max = {q['u_max']} m must be in (0, {hi}) "
                         f"(reachable range ({lo}, {hi}))")
    if q["liftoff"] not in ("contact-force", "spring-only"):
        raise ValueError(f"parameter liftoff = {q['liftoff']!r} must be 'contact-force' or 'spring-only'")


def _reachable_range(q):
    """u in (-N d (1 - sin theta_M0), N d sin theta_M0) (MODEL.md "Kinematics")."""
    Nd = q["N"] * q["d"]
    return -Nd * (1.0 - math.sin(q["theta_M0"])), Nd * math.sin(q["theta_M0"])


def _vectorise(fun):
    """Allow array-like u by mapping the scalar function (the physics stays scalar)."""

    def wrapper(p, u, *args, **kwargs):
        if np.ndim(u) == 0:
            return fun(p, float(u), *args, **kwargs)
        flat = [fun(p, float(ui), *args, **kwargs) for ui in np.asarray(u, dtype=float).ravel()]
        if flat and isinstance(flat[0], tuple):
            return tuple(np.array(col).reshape(np.shape(u)) for col in zip(*flat))
        return np.array(flat).reshape(np.shape(u))

    wrapper.__name__ = fun.__name__
    wrapper.__doc__ = fun.__doc__
    return wrapper


# --------------------------------------------------------------------------------------
# Kinematics (paper eqs. 2-4)
# --------------------------------------------------------------------------------------
def _sin_theta_M(q, u):
    """Eq. (2) read with Delta y = u: sin(theta_M) = sin(theta_M0) - u/(N d)."""
    return math.sin(q["theta_M0"]) - u / (q["N"] * q["d"])


def _theta_M_strict(q, u):
    s = _sin_theta_M(q, u)
    if not (0.0 < s < 1.0):
        lo, hi = _reachable_range(q)
        raise ValueError(f"u = {u} m is outside the reachable range ({lo}, {hi}) m "
                         f"(theta_M must stay in (0, 90) deg)")
    return math.asin(s)


def _theta_G_of_M(q, tM):
    """Eq. (3): theta_G = 2 atan(tan(alpha) cos(theta_M))."""
    return 2.0 * math.atan(math.tan(q["alpha"]) * math.cos(tM))


def _theta_S_of_M(q, tM):
    """Eq. (4), literal acos form: theta_S = acos(sin(theta_G/2) / sin(alpha))."""
    tG = _theta_G_of_M(q, tM)
    arg = math.sin(0.5 * tG) / math.sin(q["alpha"])
    arg = min(1.0, max(-1.0, arg))  # rounding guard only
    return math.acos(arg)


@_vectorise
def theta_M(p: dict, u: float) -> float:
    """Main-fold angle (MODEL.md "Kinematics", paper eq. 2): asin(sin theta_M0 - u/(N d))."""
    q = _with_defaults(p)
    return _theta_M_strict(q, u)


@_vectorise
def theta_G(p: dict, u: float) -> float:
    """Angle theta_G (paper eq. 3): 2 atan(tan(alpha) cos(theta_M(u)))."""
    q = _with_defaults(p)
    return _theta_G_of_M(q, _theta_M_strict(q, u))


@_vectorise
def theta_S(p: dict, u: float) -> float:
    """Sub-fold angle (paper eq. 4, literal): acos(sin(theta_G/2)/sin(alpha))."""
    q = _with_defaults(p)
    return _theta_S_of_M(q, _theta_M_strict(q, u))


def fold_lengths(p: dict) -> tuple[float, float]:
    """Main- and sub-fold crease lengths (MODEL.md "Design parameters"): (l+m+c, d/sin(alpha))."""
    q = _with_defaults(p)
    return q["l"] + q["m"] + q["c"], q["d"] / math.sin(q["alpha"])


# --------------------------------------------------------------------------------------
# Crease law (paper eqs. modkM / modkS, MODEL.md "Crease law")
# --------------------------------------------------------------------------------------
def crease_stiffness(q: dict, k0: float, theta: float) -> float:
    """k(theta): k0 sec^2(pi(theta-theta1)/(3.5 theta1)) below theta1, k0 between,
    k0 sec^2(pi(theta-theta2)/(2 pi - 3.5 theta2)) above theta2 (MODEL.md "Crease law")."""
    t1 = q["theta_1"]
    t2 = q["theta_2"]
    if theta < t1:
        x = math.pi * (theta - t1) / (3.5 * t1)
        return k0 / (math.cos(x) ** 2)
    if theta > t2:
        x = math.pi * (theta - t2) / (2.0 * math.pi - 3.5 * t2)
        return k0 / (math.cos(x) ** 2)
    return k0


def _quad(fun, a, b, breakpoints=()):
    """High-accuracy quadrature of fun over [a, b] (a > b allowed) splitting at breakpoints."""
    if a == b:
        return 0.0
    sign = 1.0
    lo, hi = a, b
    if lo > hi:
        lo, hi, sign = hi, lo, -1.0
    pts = sorted(x for x in breakpoints if lo < x < hi)
    edges = [lo] + pts + [hi]
    total = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        for x0, x1 in zip(edges[:-1], edges[1:]):
            val, _err = integrate.quad(fun, x0, x1, epsabs=0.0, epsrel=1e-13, limit=200)
            total += val
    return sign * total


def crease_moment(q: dict, k0: float, theta0: float, theta: float) -> float:
    """Crease moment (MODEL.md "Crease law").

    secant : M = k(theta) (theta - theta0)               (as printed)
    tangent: M = integral_{theta0}^{theta} k(s) ds        (by scipy quad, not closed form)
    """
    if q["crease_law"] == "secant":
        return crease_stiffness(q, k0, theta) * (theta - theta0)
    return _quad(lambda s: crease_stiffness(q, k0, s), theta0, theta,
                 (q["theta_1"], q["theta_2"]))


# --------------------------------------------------------------------------------------
# Force (paper eq. 1)
# --------------------------------------------------------------------------------------
def _force_parts_of_M(q, tM):
    """Both terms of eq. (1) at main-fold angle tM, literal printed form."""
    N = q["N"]
    d = q["d"]
    alpha = q["alpha"]
    A_M = q["main_fold_coefficient"]
    A_S = q.get("sub_fold_coefficient", _SUB_FOLD_COEFFICIENT)
    main_len, sub_len = fold_lengths(q)
    kM0 = q["kM_hat"] * main_len
    kS0 = q["kS_hat"] * sub_len
    tM0 = q["theta_M0"]
    tS0 = _theta_S_of_M(q, tM0)  # sub-folds rest where the kinematics put them
    tG = _theta_G_of_M(q, tM)
    tS = _theta_S_of_M(q, tM)
    M_M = crease_moment(q, kM0, tM0, tM)
    M_S = crease_moment(q, kS0, tS0, tS)
    # sub-fold factor exactly as printed: cos^3(theta_G/2) sin(theta_M) / (cos(alpha) sin(theta_S))
    factor = (math.cos(0.5 * tG) ** 3) * math.sin(tM) / (math.cos(alpha) * math.sin(tS))
    pre = -1.0 / (d * math.cos(tM))
    main = pre * A_M * (N - 1) / N * M_M
    sub = pre * A_S * factor * M_S
    return main, sub


@_vectorise
def force_parts(p: dict, u: float) -> tuple[float, float]:
    """(main, sub) contributions to F(u) of eq. (1) (MODEL.md "Force"), in N:
    main = -A_M (N-1)/N M_M / (d cos theta_M),
    sub  = -A_S cos^3(theta_G/2) sin(theta_M)/(cos(alpha) sin(theta_S)) M_S / (d cos theta_M)."""
    q = _with_defaults(p)
    _check_design(q)
    return _force_parts_of_M(q, _theta_M_strict(q, u))


@_vectorise
def force(p: dict, u: float) -> float:
    """Bellow reaction force F(u) of eq. (1) (MODEL.md "Force"), N, > 0 pushes the masses apart."""
    main, sub = force_parts(p, u)
    return main + sub


def _force_fast(q, u):
    """F(u) without validation (q already checked); used inside the ODE right-hand side."""
    main, sub = _force_parts_of_M(q, math.asin(_sin_theta_M(q, u)))
    return main + sub


# --------------------------------------------------------------------------------------
# Energy metrics
# --------------------------------------------------------------------------------------
def _u_breakpoints(q):
    """Compressions at which theta_M or theta_S crosses theta_1 / theta_2 (crease-law kinks)."""
    Nd = q["N"] * q["d"]
    s0 = math.sin(q["theta_M0"])
    out = []
    for th in (q["theta_1"], q["theta_2"]):
        if 0.0 < th < math.pi / 2:
            out.append(Nd * (s0 - math.sin(th)))  # theta_M = th
            # theta_S = th  <=>  tan(theta_M) = tan(th)/cos(alpha)
            tM = math.atan(math.tan(th) / math.cos(q["alpha"]))
            out.append(Nd * (s0 - math.sin(tM)))
    return out


@_vectorise
def energy(p: dict, u: float) -> float:
    """Stored energy U(u) = integral_0^u F(u') du' (MODEL.md "Energy metrics"), J.

    scipy quad with epsabs=0, epsrel=1e-13, split at the compressions where a crease
    angle crosses theta_1 or theta_2.
    """
    q = _with_defaults(p)
    _check_design(q)
    _theta_M_strict(q, u)  # range check
    return _quad(lambda x: _force_fast(q, x), 0.0, u, _u_breakpoints(q))


@_vectorise
def crease_energy(p: dict, u: float) -> float:
    """U(u) as crease energies (MODEL.md "Energy metrics"):
    A_M (N-1) int_{theta_M0}^{theta_M} M_M dtheta + A_S N int_{theta_S0}^{theta_S} M_S dtheta.
    An independent cross-check of ``energy``."""
    q = _with_defaults(p)
    _check_design(q)
    tM = _theta_M_strict(q, u)
    main_len, sub_len = fold_lengths(q)
    kM0 = q["kM_hat"] * main_len
    kS0 = q["kS_hat"] * sub_len
    tM0 = q["theta_M0"]
    tS0 = _theta_S_of_M(q, tM0)
    tS = _theta_S_of_M(q, tM)
    bps = (q["theta_1"], q["theta_2"])
    EM = _quad(lambda t: crease_moment(q, kM0, tM0, t), tM0, tM, bps)
    ES = _quad(lambda t: crease_moment(q, kS0, tS0, t), tS0, tS, bps)
    A_M = q["main_fold_coefficient"]
    A_S = q.get("sub_fold_coefficient", _SUB_FOLD_COEFFICIENT)
    return A_M * (q["N"] - 1) * EM + A_S * q["N"] * ES


def k_eq(p: dict) -> float:
    """Equivalent linear stiffness k_eq = F(u_max)/u_max (MODEL.md "Energy metrics"), N/m."""
    return force(p, p["u_max"]) / p["u_max"]


def nonlinearity_ratio(p: dict) -> float:
    """R_n = U(u_max) / (0.5 F(u_max) u_max) (MODEL.md "Energy metrics")."""
    u = p["u_max"]
    return energy(p, u) / (0.5 * force(p, u) * u)


def damping(p: dict) -> float:
    """Damper coefficient C (paper eqs. 12-13, MODEL.md "Damping from eta"), N s/m:
    zeta = 0.25 (1-eta)/pi, omega_n = sqrt(k_eq (m1+m2)/(m1 m2)), C = 2 (m1+m2) zeta omega_n."""
    q = _with_defaults(p)
    m1, m2 = q["m1"], q["m2"]
    zeta = 0.25 * (1.0 - q["eta"]) / math.pi
    omega_n = math.sqrt(k_eq(q) * (m1 + m2) / (m1 * m2))
    return 2.0 * (m1 + m2) * zeta * omega_n


# --------------------------------------------------------------------------------------
# Jump dynamics (paper eqs. 10-15, MODEL.md "Jump dynamics")
# --------------------------------------------------------------------------------------
def _event(fun, terminal, direction):
    fun.terminal = terminal
    fun.direction = direction
    return fun


def jump(p: dict, linear: bool = False, t_max: float = 20.0, return_solution: bool = False) -> dict:
    """Simulate the standard release jump (MODEL.md "Jump dynamics").

    Start at rest on the ground with u = u_max (y1 = 0, y2 = H0 - u_max), F_ext = 0.
    Ground phase: m1 at rest, m2 v2' = F(u) - C v2 - m2 g, until lift-off:
      'contact-force' (default): R = m1 g + F(u) - C (v2 - v1) falls to 0;
      'spring-only'            : m1 g + F(u) falls to 0.
    Flight: m1 v1' = -f - m1 g, m2 v2' = f - m2 g with f = F(u) - C (v2 - v1),
    until landing (y1 returns to 0 with v1 < 0).
    Clearance = largest local maximum of y1 in flight; airtime = t_landing - t_liftoff.

    linear=True replaces F(u) by k_eq u (same masses, same C).  For it, stored_energy is
    0.5 k_eq u_max^2 and R_n = 1; otherwise they are U(u_max) and the TMP's R_n.
    F_max is the force at maximum compression, F(u_max) (= k_eq u_max in both cases).

    Returns dict: airtime, clearance, t_liftoff, t_landing, F_max, stored_energy, R_n,
    k_eq, C, H0 (and 'solution' with the two OdeResult objects if return_solution).
    """
    q = _with_defaults(p)
    _check_design(q)
    _check_jump(q)
    m1, m2, g = q["m1"], q["m2"], q["g"]
    u_max = q["u_max"]
    Nd = q["N"] * q["d"]
    H0 = Nd * math.sin(q["theta_M0"])

    F_umax = force(q, u_max)
    keq = F_umax / u_max
    C = damping(q)
    if linear:
        def spring(u):
            return keq * u
        stored = 0.5 * keq * u_max * u_max
        Rn = 1.0
    else:
        # the lower clamp 1e-6, not 1e-12: at theta_M = 1e-12 rad, theta_G rounds to 2 alpha and
        # the printed sub-fold factor divides by sin(theta_S) = 0 (a trial stage of the first
        # flight step of a lane released near full stretch overshoots to the folded side)
        s_lo, s_hi = 1e-6, 1.0 - 1e-12

        def spring(u):
            # clamp trial states into the asin domain; the limit events stop a real excursion
            s = _sin_theta_M(q, u)
            s = min(s_hi, max(s_lo, s))
            main, sub = _force_parts_of_M(q, math.asin(s))
            return main + sub
        stored = energy(q, u_max)
        Rn = stored / (0.5 * F_umax * u_max)

    # limit events: theta_M -> 90 deg (full stretch) or -> 0 deg (fully folded, u -> H0)
    def limit_events(u_of_y):
        ev_stretch = _event(lambda t, y: 1.0 - _sin_theta_M(q, u_of_y(y)) - 1e-12, True, -1)
        ev_fold = _event(lambda t, y: _sin_theta_M(q, u_of_y(y)) - 1e-12, True, -1)
        return [ev_stretch, ev_fold]

    def check_limits(sol, n_regular):
        for i, name in ((n_regular, "theta_M reached 90 deg (full stretch)"),
                        (n_regular + 1, "theta_M reached 0 deg (fully folded)")):
            if len(sol.t_events[i]):
                raise RuntimeError(f"{name} at t = {sol.t_events[i][0]:.9g} s: the model ends there")

    opts = dict(method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True)
    use_limits = not linear

    # ---- ground phase: state (y2, v2); y1 = v1 = 0 ----
    def u_ground(y):
        return H0 - y[0]

    def rhs_ground(t, y):
        y2, v2 = y
        f = spring(H0 - y2) - C * v2
        return [v2, (f - m2 * g) / m2]

    if q["liftoff"] == "contact-force":
        ev_lift = _event(lambda t, y: m1 * g + spring(H0 - y[0]) - C * y[1], True, -1)
    else:
        ev_lift = _event(lambda t, y: m1 * g + spring(H0 - y[0]), True, -1)
    ev_ground = [ev_lift] + (limit_events(u_ground) if use_limits else [])
    sol_g = integrate.solve_ivp(rhs_ground, (0.0, t_max), [H0 - u_max, 0.0], events=ev_ground, **opts)
    if use_limits:
        check_limits(sol_g, 1)
    if not len(sol_g.t_events[0]):
        raise RuntimeError(f"no lift-off before t = {t_max} s")
    t_lo = float(sol_g.t_events[0][0])
    y2_lo, v2_lo = (float(v) for v in sol_g.y_events[0][0])

    # ---- flight phase: state (y1, v1, y2, v2) ----
    def u_flight(y):
        return H0 - (y[2] - y[0])

    def rhs_flight(t, y):
        y1, v1, y2, v2 = y
        f = spring(H0 - (y2 - y1)) - C * (v2 - v1)
        return [v1, (-f - m1 * g) / m1, v2, (f - m2 * g) / m2]

    ev_land = _event(lambda t, y: y[0], True, -1)      # y1 back to 0 from above
    ev_apex = _event(lambda t, y: y[1], False, -1)     # v1: + -> -, a local max of y1
    ev_flight = [ev_land, ev_apex] + (limit_events(u_flight) if use_limits else [])
    sol_f = integrate.solve_ivp(rhs_flight, (t_lo, t_lo + t_max), [0.0, 0.0, y2_lo, v2_lo],
                                events=ev_flight, **opts)
    if use_limits:
        check_limits(sol_f, 2)
    if not len(sol_f.t_events[0]):
        raise RuntimeError(f"no landing before t = {t_lo + t_max} s")
    t_land = float(sol_f.t_events[0][0])
    v1_land = float(sol_f.y_events[0][0][1])
    if not v1_land < 0.0:
        raise RuntimeError(f"landing event at t = {t_land} s with v1 = {v1_land} >= 0")
    apex_heights = [float(yv[0]) for yv in sol_f.y_events[1]]
    if not apex_heights:
        raise RuntimeError("no local maximum of y1 found in flight")
    clearance = max(apex_heights)
    if not (clearance > 0.0 and t_land - t_lo > 1e-9):
        raise RuntimeError(f"spurious flight (lift-off at t = {t_lo} s, landing at t = {t_land} s, "
                           f"clearance {clearance} m): the lower mass never really left the ground")

    out = {
        "airtime": t_land - t_lo,
        "clearance": clearance,
        "t_liftoff": t_lo,
        "t_landing": t_land,
        "F_max": F_umax,
        "stored_energy": stored,
        "R_n": Rn,
        "k_eq": keq,
        "C": C,
        "H0": H0,
    }
    if return_solution:
        out["solution"] = (sol_g, sol_f)
    return out


# --------------------------------------------------------------------------------------
# Any number of flights (MODEL.md "Jump dynamics" and "After a landing")
# --------------------------------------------------------------------------------------
# The package integrates [y1, v1, y2, v2] in both modes.  Here the state is z = [u, w] with
# w = du/dt, in both modes:
#   ground (y1 = v1 = 0, y2 = H0 - u, v2 = -w):  m2 w' = m2 g - F(u) - C w
#   flight: the centre of mass falls freely, y_c(t) = y_c0 + v_c0 tau - g tau^2 / 2 (closed
#   form), and the relative motion is  mu w' = -(F(u) + C w),  mu = m1 m2 / (m1 + m2);
#   y1 = y_c - (m2/M)(H0 - u),  v1 = v_c + (m2/M) w,  v2 = v_c - (m1/M) w.
# Lift-off (v1 = 0): y_c0 = (m2/M)(H0 - u), v_c0 = -(m2/M) w.  Landing (v1 := 0, v2 kept):
# w := -v2 = -v_c + (m1/M) w.

FREE_RUN_HOLD_OFF = 1e-6
"""s: for this long after a lift-off the landing indicator is y1 + (hold - tau) * 1 m/s, so that
rounding noise of y1 ~ 1e-17 m right at the lift-off cannot look like a landing (a real flight
is then ~1e-15 m high and climbing); continuous at the end of the hold.  The apex indicator v1
is held positive the same way (v1 = 0 at the lift-off, up to rounding)."""


def _spring_law(q: dict, linear: bool):
    """F(u) of the run, N: the bellow (trial states clamped into the asin domain; the limit events
    stop a real excursion) or the equivalent linear spring k_eq u."""
    u_max = q["u_max"]
    keq = force(q, u_max) / u_max
    if linear:
        return keq, (lambda u: keq * u)
    s_lo, s_hi = 1e-12, 1.0 - 1e-12

    def spring(u):
        s = min(s_hi, max(s_lo, _sin_theta_M(q, u)))
        main, sub = _force_parts_of_M(q, math.asin(s))
        return main + sub
    return keq, spring


def ground_reaction(p: dict, u: float, w: float, linear: bool = False) -> float:
    """Ground reaction on m1 resting on the ground, R = m1 g + F(u) + C w, N (MODEL.md "Jump
    dynamics": R = m1 g + f with f = F(u) - C (v2 - v1) and v2 - v1 = -w), at compression u (m)
    and compression rate w = du/dt (m/s).  A positive R presses m1 on the ground."""
    q = _with_defaults(p)
    _check_design(q)
    _check_jump(q)
    _keq, spring = _spring_law(q, linear)
    return q["m1"] * q["g"] + spring(u) + damping(q) * w


def free_run(p: dict, u0: float | None = None, t_end: float = 3.0, linear: bool = False,
             rtol: float = 1e-12, atol: float = 1e-14, max_flights: int = 1000) -> dict:
    """Simulate the jumper for any number of flights, from rest on the ground at compression u0.

    MODEL.md "Jump dynamics" and "After a landing": the ground phase runs until the lift-off
    indicator (the ground reaction R, or m1 g + F(u) with liftoff 'spring-only') falls to 0; the
    flight runs until y1 returns to 0 with v1 < 0, where m1 lands perfectly inelastically; if the
    indicator is <= 0 at the landing instant the next flight starts at once.  F_ext = 0.

    Parameters
    ----------
    p : dict
        Design and jumper (the keys of PRESETS).
    u0 : float, optional
        Initial compression, m (default u_max).  The jumper starts at rest with m1 on the ground.
    t_end : float
        End of the run, s.
    linear : bool
        Use the equivalent linear spring k_eq u (same masses, same C).
    rtol, atol : float
        Tolerances of DOP853 (atol in m and m/s).
    max_flights : int
        More flights than this raise RuntimeError (a chattering contact).

    Returns
    -------
    dict
        ``flights``: a list of dicts ``t_liftoff``, ``t_landing`` (None if still airborne at
        t_end), ``airtime``, ``clearance`` (largest local maximum of y1, m), ``immediate`` (True
        if it lifted off at the landing instant of the previous flight), ``R_landing`` (the
        ground reaction just after its landing, N), ``indicator_landing``;
        ``ground_phases``: a list of dicts ``t_start``, ``t_end``, ``lifted_off`` and
        ``R_min`` (the smallest interior local minimum of R on the phase, N; NaN if none);
        ``final_mode`` ('ground' or 'flight'); ``sample``: a function of times (s) giving
        the state [y1, v1, y2, v2] (4, n) after any event at that time; ``H0``, ``k_eq``, ``C``.
    """
    q = _with_defaults(p)
    _check_design(q)
    _check_jump(q)
    m1, m2, g = q["m1"], q["m2"], q["g"]
    M = m1 + m2
    mu = m1 * m2 / M
    H0 = q["N"] * q["d"] * math.sin(q["theta_M0"])
    u0 = q["u_max"] if u0 is None else float(u0)
    lo, hi = _reachable_range(q)
    if not (lo < u0 < hi):
        raise ValueError(f"u0 = {u0} m must be in the reachable range ({lo}, {hi}) m")
    keq, spring = _spring_law(q, linear)
    C = damping(q)
    contact = q["liftoff"] == "contact-force"

    def reaction(u, w):
        return m1 * g + spring(u) + C * w

    def indicator(u, w):
        return reaction(u, w) if contact else m1 * g + spring(u)

    def rhs_ground(t, z):
        return [z[1], (m2 * g - spring(z[0]) - C * z[1]) / m2]

    def rhs_flight(t, z):
        return [z[1], -(spring(z[0]) + C * z[1]) / mu]

    limits = [] if linear else [
        _event(lambda t, z: 1.0 - _sin_theta_M(q, z[0]) - 1e-12, True, -1),  # theta_M -> 90 deg
        _event(lambda t, z: _sin_theta_M(q, z[0]) - 1e-12, True, -1),        # theta_M -> 0 deg
    ]

    def check_limits(sol, first):
        for i, name in ((first, "theta_M reached 90 deg (full stretch)"),
                        (first + 1, "theta_M reached 0 deg (fully folded)")):
            if i < len(sol.t_events) and len(sol.t_events[i]):
                raise RuntimeError(f"{name} at t = {sol.t_events[i][0]:.9g} s: the model ends there")

    opts = dict(method="DOP853", rtol=rtol, atol=atol, dense_output=True)
    flights: list[dict] = []
    ground_phases: list[dict] = []
    segments: list[tuple] = []  # (mode, t0, t1, dense, y_c0, v_c0)
    t, z = 0.0, [u0, 0.0]
    mode = "flight" if indicator(u0, 0.0) <= 0.0 else "ground"
    if mode == "flight":
        flights.append(dict(t_liftoff=0.0, t_landing=None, airtime=None, clearance=0.0, immediate=False,
                            R_landing=None, indicator_landing=None))
    while t < t_end:
        if len(flights) > max_flights:
            raise RuntimeError(f"more than {max_flights} flights by t = {t} s (a chattering contact)")
        if mode == "ground":
            ev_lift = _event(lambda tt, zz: indicator(zz[0], zz[1]), True, -1)
            sol = integrate.solve_ivp(rhs_ground, (t, t_end), z, events=[ev_lift] + limits, **opts)
            if sol.status < 0:
                raise RuntimeError(f"integrator failed at t = {sol.t[-1]}: {sol.message}")
            check_limits(sol, 1)
            lifted = bool(len(sol.t_events[0]))
            t1 = float(sol.t_events[0][0]) if lifted else float(sol.t[-1])
            segments.append(("ground", t, t1, sol.sol, 0.0, 0.0))
            ground_phases.append(dict(t_start=t, t_end=t1, lifted_off=lifted,
                                      R_min=_interior_minimum(lambda tt: reaction(*sol.sol(tt)), t, t1)))
            if not lifted:
                t = t1
                z = list(sol.y[:, -1])
                break
            t, z = t1, [float(v) for v in sol.y_events[0][0]]
            flights.append(dict(t_liftoff=t, t_landing=None, airtime=None, clearance=0.0, immediate=False,
                                R_landing=None, indicator_landing=None))
            mode = "flight"
            continue

        # ---- flight ----
        t0 = t
        yc0 = (m2 / M) * (H0 - z[0])
        vc0 = -(m2 / M) * z[1]

        def y1_of(tt, zz, t0=t0, yc0=yc0, vc0=vc0):
            tau = tt - t0
            return yc0 + vc0 * tau - 0.5 * g * tau * tau - (m2 / M) * (H0 - zz[0])

        def v1_of(tt, zz, t0=t0, vc0=vc0):
            return vc0 - g * (tt - t0) + (m2 / M) * zz[1]

        def landing(tt, zz, t0=t0):
            return y1_of(tt, zz) + max(0.0, FREE_RUN_HOLD_OFF - (tt - t0)) * 1.0

        def apex(tt, zz, t0=t0):  # v1 starts at 0 (up to rounding): held positive like y1
            return v1_of(tt, zz) + max(0.0, FREE_RUN_HOLD_OFF - (tt - t0)) * 1.0

        ev_land = _event(landing, True, -1)
        ev_apex = _event(apex, False, -1)
        sol = integrate.solve_ivp(rhs_flight, (t0, t_end), z, events=[ev_land, ev_apex] + limits, **opts)
        if sol.status < 0:
            raise RuntimeError(f"integrator failed at t = {sol.t[-1]}: {sol.message}")
        check_limits(sol, 2)
        landed = bool(len(sol.t_events[0]))
        t1 = float(sol.t_events[0][0]) if landed else float(sol.t[-1])
        segments.append(("flight", t0, t1, sol.sol, yc0, vc0))
        flight = flights[-1]
        apexes = [y1_of(te, ye) for te, ye in zip(sol.t_events[1], sol.y_events[1]) if te > t0]
        if not landed:
            flight["clearance"] = max(apexes + [max(y1_of(tt, yy) for tt, yy in zip(sol.t, sol.y.T))])
            t, z = t1, list(sol.y[:, -1])
            break
        u_l, w_l = (float(v) for v in sol.y_events[0][0])
        v1_land = v1_of(t1, (u_l, w_l))
        if not v1_land < 0.0:
            raise RuntimeError(f"landing at t = {t1} s with v1 = {v1_land} >= 0")
        if not apexes:
            raise RuntimeError(f"flight from {t0} s to {t1} s without a local maximum of y1")
        v_c = vc0 - g * (t1 - t0)
        w_new = -v_c + (m1 / M) * w_l  # v1 := 0, v2 = v_c - (m1/M) w kept
        flight.update(t_landing=t1, airtime=t1 - flight["t_liftoff"], clearance=max(apexes),
                      R_landing=reaction(u_l, w_new), indicator_landing=indicator(u_l, w_new))
        t, z = t1, [u_l, w_new]
        if flight["indicator_landing"] <= 0.0:  # a zero-length ground phase: the next flight at once
            flights.append(dict(t_liftoff=t, t_landing=None, airtime=None, clearance=0.0, immediate=True,
                                R_landing=None, indicator_landing=None))
            mode = "flight"
        else:
            mode = "ground"

    def sample(times):
        ts = np.atleast_1d(np.asarray(times, dtype=float))
        x = np.full((4, ts.size), np.nan)
        for seg_mode, a, b, dense, yc0, vc0 in segments:
            inside = (ts >= a) & (ts <= b + 1e-12)  # (1e-12 s: a sample time rounded past the end)
            for i in np.flatnonzero(inside):
                u, w = (float(v) for v in dense(min(ts[i], b)))
                if seg_mode == "ground":
                    x[:, i] = (0.0, 0.0, H0 - u, -w)
                else:
                    tau = ts[i] - a
                    yc, vc = yc0 + vc0 * tau - 0.5 * g * tau * tau, vc0 - g * tau
                    x[:, i] = (yc - (m2 / M) * (H0 - u), vc + (m2 / M) * w,
                               yc + (m1 / M) * (H0 - u), vc - (m1 / M) * w)
        return x

    return dict(flights=flights, ground_phases=ground_phases, final_mode=mode, sample=sample,
                H0=H0, k_eq=keq, C=C)


def _interior_minimum(fun, a: float, b: float, points_per_second: float = 2000.0) -> float:
    """The smallest interior local minimum of fun on [a, b] (NaN if none), sampled and refined
    by a bounded scalar search around the sampled minimum."""
    from scipy.optimize import minimize_scalar

    n = max(50, int((b - a) * points_per_second))
    ts = np.linspace(a, b, n)
    vals = np.array([float(fun(x)) for x in ts])
    inner = [i for i in range(1, n - 1) if vals[i] <= vals[i - 1] and vals[i] <= vals[i + 1]]
    if not inner:
        return math.nan
    best = math.inf
    for i in inner:
        res = minimize_scalar(lambda x: float(fun(x)), bounds=(ts[i - 1], ts[i + 1]), method="bounded",
                              options={"xatol": 1e-12})
        best = min(best, float(res.fun), float(vals[i]))
    return best


def grazing_margin(run: dict) -> float:
    """How far, in N, the run stays from a grazing contact: the smallest |R| at a local minimum
    of a ground phase and at a landing instant.  Only a run with a margin well above the
    solvers' error decides its number of flights robustly."""
    values = [abs(g["R_min"]) for g in run["ground_phases"] if not math.isnan(g["R_min"])]
    values += [abs(f["indicator_landing"]) for f in run["flights"] if f["indicator_landing"] is not None]
    return min(values, default=math.inf)



if __name__ == "__main__":  # pragma: no cover - quick look at the preset numbers
    for name in ("nonlinear", "linear"):
        pp = PRESETS[name]
        print(name, "F(110mm) =", force(pp, 0.110), "U =", energy(pp, 0.110),
              "R_n =", nonlinearity_ratio(pp))
        for lin in (False, True):
            r = jump(pp, linear=lin)
            print("   linear" if lin else "   TMP   ", "airtime =", r["airtime"],
                  "clearance =", r["clearance"])
