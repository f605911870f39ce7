"""An anchor for bench_batch.py: the same release jump (DOP853 with kink stops) written in numba.

What a user could write in an afternoon instead of calling our C engine: the secant crease law and
the contact-force lift-off of MODEL.md (the study designs of bench_batch use only these), the
force with the same algebra as the C and Python physics, DOP853 with Hairer's error norm and the
standard step control, attempts cut at the kinks of the crease law, lift-off, apexes and landing
located by bisection on the 7th-order dense output. Benchmark-only (``pip install .[bench]``);
never imported by the package. The derived constants of each design (k_eq, C, the kinks, the
resting sub-fold angle) come from tmpjump itself, so only the integration is numba's.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from tmpjump.model.bellow_force import SUB_FOLD_COEFFICIENT, breakpoint_angles
from tmpjump.model.dynamics import DOMAIN_MARGIN
from tmpjump.model.kinematics import compression_at, theta_S0
from tmpjump.simulation import dop853

# the tableau as dense arrays (16 x 16 couplings, 13 error weights, 4 x 16 dense rows)
_A = np.zeros((16, 16))
for _s, _row in enumerate(dop853.COUPLINGS):
    for _j, _a in _row:
        _A[_s, _j] = _a
_C = np.array(dop853.NODES)
_E5 = np.zeros(13)
for _j, _a in dop853.ERROR_5_ROW:
    _E5[_j] = _a
_E3 = np.zeros(13)
for _j, _a in dop853.ERROR_3_ROW:
    _E3[_j] = _a
_D = np.zeros((4, 16))
for _r, _row in enumerate(dop853.DENSE):
    for _j, _a in _row:
        _D[_r, _j] = _a

# parameter vector layout
(N, D, COS_A, SIN_A, SIN0, AM, KM0, THM0, KS0, THS0, TH1, TH2, A1, A2, M1, M2, CD, H0, UMAX, G, KEQ, ULO, UHI,
 LINEAR, K0, K1, K2, K3, SIZE) = range(29)


def parameters(jumper, linear: bool) -> np.ndarray:
    """The numba kernel's parameter vector of a jumper (secant law, contact-force lift-off)."""
    d = jumper.design
    assert d.crease_law == "secant" and jumper.liftoff == "contact-force"
    p = np.zeros(SIZE)
    p[N], p[D], p[COS_A], p[SIN_A], p[SIN0] = d.N, d.d, math.cos(d.alpha), math.sin(d.alpha), math.sin(d.theta_M0)
    p[AM], p[KM0], p[THM0], p[KS0], p[THS0] = d.main_fold_coefficient, d.kM0, d.theta_M0, d.kS0, theta_S0(d)
    p[TH1], p[TH2] = d.theta_1, d.theta_2
    p[A1], p[A2] = math.pi / (3.5 * d.theta_1), math.pi / (2.0 * math.pi - 3.5 * d.theta_2)
    p[M1], p[M2], p[CD], p[H0], p[UMAX], p[G], p[KEQ] = (jumper.m1, jumper.m2, jumper.C, jumper.H0, jumper.u_max,
                                                        jumper.g, jumper.k_eq)
    span = d.full_fold_compression - d.full_stretch_compression
    p[ULO] = d.full_stretch_compression + DOMAIN_MARGIN * span
    p[UHI] = d.full_fold_compression - DOMAIN_MARGIN * span
    p[LINEAR] = 1.0 if linear else 0.0
    p[K0:K3 + 1] = [float(compression_at(d, th)) for th in breakpoint_angles(d)]
    return p


@njit(cache=True)
def _moment(k0, th0, th, t1, t2, a1, a2):
    if th < t1:
        t = math.tan(a1 * (th - t1))
        return k0 * (1.0 + t * t) * (th - th0)
    if th > t2:
        t = math.tan(a2 * (th - t2))
        return k0 * (1.0 + t * t) * (th - th0)
    return k0 * (th - th0)


@njit(cache=True)
def _spring(p, u):
    if p[LINEAR] > 0.0:
        return p[KEQ] * u
    u = min(max(u, p[ULO]), p[UHI])
    s = p[SIN0] - u / (p[N] * p[D])
    c = math.sqrt((1.0 - s) * (1.0 + s))
    thM = math.asin(s)
    thS = math.atan(p[COS_A] * s / c)
    q = p[SIN_A] * s
    slope = p[COS_A] / (1.0 - q * q)
    lever = -1.0 / (p[D] * c)
    mM = _moment(p[KM0], p[THM0], thM, p[TH1], p[TH2], p[A1], p[A2])
    mS = _moment(p[KS0], p[THS0], thS, p[TH1], p[TH2], p[A1], p[A2])
    return lever * p[AM] * (p[N] - 1.0) / p[N] * mM + lever * SUB_FOLD_COEFFICIENT * slope * mS


@njit(cache=True)
def _rhs(p, flight, x, out):
    f = _spring(p, p[H0] - (x[2] - x[0])) - p[CD] * (x[3] - x[1])
    out[0] = x[1] if flight else 0.0
    out[1] = (-f / p[M1] - p[G]) if flight else 0.0
    out[2] = x[3]
    out[3] = f / p[M2] - p[G]
    return f


@njit(cache=True)
def _dense(F, x0, theta, out):
    for i in range(4):
        y = 0.0
        for k in range(6, -1, -1):
            y = (y + F[k, i]) * (theta if k % 2 == 0 else 1.0 - theta)
        out[i] = x0[i] + y


@njit(cache=True)
def _event(p, flight, kind, x):
    """Event functions falling through zero: 0 lift-off (ground reaction), 1 landing (y1), 2 apex (v1)."""
    if kind == 0:
        return p[M1] * p[G] + _spring(p, p[H0] - (x[2] - x[0])) - p[CD] * (x[3] - x[1])
    return x[0] if kind == 1 else x[1]


@njit(cache=True)
def release_jump(p, rtol, atol, A, C, E5, E3, Dm):
    """Airtime and clearance of one release jump (NaN if it does not land by 10 s)."""
    K = np.zeros((16, 4))
    F = np.zeros((7, 4))
    x = np.array([0.0, 0.0, p[H0] - p[UMAX], 0.0])
    y, xn, xe, tmp = np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4)
    t, flight, t_lift, top = 0.0, False, 0.0, 0.0
    _rhs(p, flight, x, K[0])
    h, rejected, cut_once, h_uncut = 1e-4, False, False, 1e-4
    for _ in range(200000):
        if t > 10.0:
            break
        for s in range(1, 13):
            for i in range(4):
                acc = 0.0
                for j in range(s):
                    acc += A[s, j] * K[j, i]
                y[i] = x[i] + h * acc
            _rhs(p, flight, y, K[s])
        for i in range(4):
            xn[i] = y[i]
        # cut an attempt that crosses a kink (not for the linear spring), once per step
        if p[LINEAR] == 0.0 and not cut_once:
            u0, u1 = p[H0] - (x[2] - x[0]), p[H0] - (xn[2] - xn[0])
            best = 2.0
            for k in range(4):
                a0, a1 = u0 - p[K0 + k], u1 - p[K0 + k]
                if a0 * a1 < 0.0:  # the crossing on the cubic Hermite interpolant of u (Newton)
                    hd0, hd1 = h * (K[0, 0] - K[0, 2]), h * (K[12, 0] - K[12, 2])
                    th = a0 / (a0 - a1)
                    for _n in range(4):
                        t2 = th * th
                        t3 = t2 * th
                        pv = (2 * t3 - 3 * t2 + 1) * a0 + (t3 - 2 * t2 + th) * hd0 + (3 * t2 - 2 * t3) * a1 + (t3 - t2) * hd1
                        dp = (6 * t2 - 6 * th) * (a0 - a1) + (3 * t2 - 4 * th + 1) * hd0 + (3 * t2 - 2 * th) * hd1
                        if dp != 0.0:
                            th -= pv / dp
                        th = min(max(th, 0.0), 1.0)
                    if 1e-6 < th < 1.0 - 1e-6 and th < best:
                        best = th
            if best < 1.0:
                h_uncut = h
                h *= best
                cut_once = True
                continue
        e5, e3 = 0.0, 0.0
        for i in range(4):
            sc = atol + rtol * max(abs(x[i]), abs(xn[i]))
            a, b = 0.0, 0.0
            for j in range(13):
                a += E5[j] * K[j, i]
                b += E3[j] * K[j, i]
            e5 += (a / sc) ** 2
            e3 += (b / sc) ** 2
        err = 0.0 if e5 == 0.0 and e3 == 0.0 else h * e5 / math.sqrt((e5 + 0.01 * e3) * 4.0)
        if err >= 1.0:
            h *= max(0.2, 0.9 * err ** -0.125)
            rejected, cut_once = True, False
            continue
        fac = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** -0.125)
        if rejected:
            fac = min(1.0, fac)
        was_cut = cut_once
        rejected, cut_once = False, False
        # events: kinds that apply in this mode and change sign over the step
        first_kind, first_theta = -1, 2.0
        have_dense = False
        for kind in range(3):
            if (kind == 0) == flight:  # lift-off on the ground; landing and apex in flight
                continue
            g0, g1 = _event(p, flight, kind, x), _event(p, flight, kind, xn)
            if g0 > 0.0 and g1 <= 0.0:
                if not have_dense:
                    for s in range(13, 16):
                        for i in range(4):
                            acc = 0.0
                            for j in range(s):
                                acc += A[s, j] * K[j, i]
                            tmp[i] = x[i] + h * acc
                        _rhs(p, flight, tmp, K[s])
                    for i in range(4):
                        dlt = xn[i] - x[i]
                        F[0, i], F[1, i] = dlt, h * K[0, i] - dlt
                        F[2, i] = 2.0 * dlt - h * (K[12, i] + K[0, i])
                        for r in range(4):
                            acc = 0.0
                            for j in range(16):
                                acc += Dm[r, j] * K[j, i]
                            F[3 + r, i] = h * acc
                    have_dense = True
                lo, hi = 0.0, 1.0
                for _it in range(60):  # bisection to ~1e-18 of the step
                    mid = 0.5 * (lo + hi)
                    _dense(F, x, mid, tmp)
                    if _event(p, flight, kind, tmp) > 0.0:
                        lo = mid
                    else:
                        hi = mid
                if hi < first_theta:
                    first_kind, first_theta = kind, hi
        if first_kind == 2:  # an apex: record it, the state goes on unchanged
            _dense(F, x, first_theta, xe)
            top = max(top, xe[0])
            first_kind = -1
            g0 = _event(p, flight, 1, xe)
            g1 = _event(p, flight, 1, xn)
            if g0 > 0.0 and g1 <= 0.0:  # the landing later in the same step
                lo, hi = first_theta, 1.0
                for _it in range(60):
                    mid = 0.5 * (lo + hi)
                    _dense(F, x, mid, tmp)
                    if tmp[0] > 0.0:
                        lo = mid
                    else:
                        hi = mid
                first_kind, first_theta = 1, hi
        if first_kind == 0:  # lift-off: m1 leaves the ground at rest
            _dense(F, x, first_theta, xe)
            t += first_theta * h
            x[:] = xe
            x[0], x[1] = 1e-12, 0.0
            flight, t_lift = True, t
            _rhs(p, flight, x, K[0])
            continue
        if first_kind == 1:  # the first landing ends the jump
            return t + first_theta * h - t_lift, top
        t += h
        x[:] = xn
        K[0, :] = K[12, :]
        h = h_uncut if was_cut else h * fac  # after a cut: the size chosen before it
    return np.nan, np.nan


def release_jumps(jumpers, *, linear: bool, rtol: float, atol: float) -> np.ndarray:
    """(n, 2) airtime and clearance of each jumper."""
    out = np.empty((len(jumpers), 2))
    for i, j in enumerate(jumpers):
        out[i] = release_jump(parameters(j, linear), rtol, atol, _A, _C, _E5, _E3, _D)
    return out
