"""The batch engine: the paper's release jump for many designs at once, vectorised over designs.

One NumPy integrator advances n jumpers together. Each jumper ("lane") has its own time, step
size, mode and events:

* Dormand-Prince 8(5,3) (DOP853, the coefficients of :mod:`scipy.integrate`), with the error
  norm and the step-size control of scipy's ``DOP853``, applied per lane;
* lift-off (the lift-off indicator of :class:`~tmpjump.model.dynamics.JumperSystem` falls to 0),
  landing (y1 falls to 0), the apexes of the lower mass (v1 falls to 0) and the fold limits
  (theta_M reaching 90 deg or 0 deg) located per lane on DOP853's 7th-order dense interpolant,
  by a vectorised bracketing root finder;
* a step that crosses a kink of the force (a crease entering or leaving its linear range, where
  the crease law is only C1) is redone so that it ends at the kink: the 8th-order method keeps
  its order, and airtime and clearance converge about a hundred times faster with rtol;
* a lane ends at its first landing (done), at a fold limit, or when it cannot lift off (failed,
  with the reason as text). Finished lanes leave the batch so that the tail stays cheap; the
  events that only end a lane or record a value are located at the end, many lanes at a time.

The vector field is :meth:`JumperSystem.derivatives` of the reference, evaluated for all lanes
in one call on a :class:`~tmpjump.model.design_batch.JumperBatch`; the force is
:func:`tmpjump.model.bellow_force.force` on a :class:`~tmpjump.model.design_batch.DesignBatch`. Nothing of the
physics is written here.

The per-lane arithmetic is element-wise only (no BLAS reductions), so a lane's result does
not depend on which other lanes share its batch in any way that could change a bit: the same
chunk of designs gives the same numbers in any process.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.integrate._ivp import dop853_coefficients as dop853  # the published DOP853 tableau

from tmpjump.model.jumper import Jumper
from tmpjump.model.design_batch import DesignBatch, JumperBatch, group_by_options
from tmpjump.model.dynamics import _DOMAIN_MARGIN, FLIGHT, GROUND, JumperSystem, LinearForceLaw
from tmpjump.errors import FoldLimitError, InvalidParameterError
from tmpjump.model.bellow_force import breakpoint_angles, force, stored_energy, tangent_stiffness
from tmpjump.model.kinematics import compression_at

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

# -- the DOP853 tableau (Hairer, Norsett & Wanner, as in scipy.integrate.DOP853) -------------
_N_STAGES = dop853.N_STAGES  # 12
_A = dop853.A
_B = dop853.B
_C = dop853.C
_E3 = dop853.E3
_E5 = dop853.E5
_D = dop853.D
_ERROR_EXPONENT = -1.0 / 8.0  # error estimator of order 7
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0


def _nonzero(row: np.ndarray) -> tuple[tuple[int, float], ...]:
    return tuple((j, float(a)) for j, a in enumerate(row) if a != 0.0)


_A_ROWS = tuple(_nonzero(_A[s, :s]) for s in range(_A.shape[0]))
_B_ROW = _nonzero(_B)
_E3_ROW = _nonzero(_E3)
_E5_ROW = _nonzero(_E5)
_D_ROWS = tuple(_nonzero(row) for row in _D)

RUNNING, DONE, FAILED = 0, 1, 2

ENGINES: tuple[str, ...] = ("numpy", "c")
"""The batch engines: this module's NumPy integrator, or the C library (tmpjump.simulation.batch_native)."""


@dataclass(frozen=True)
class BatchOptions:
    """Settings of the batch integrator.

    Parameters
    ----------
    rtol, atol : float
        Relative and absolute tolerance of each lane's local error (atol in m and m/s), the
        error norm of scipy's DOP853. With the defaults, airtime and clearance agree with the
        reference solver to a few 1e-8 relative on random designs of the study's bounds
        (tests/test_batch.py, benchmarks/bench_batch.py).
    t_end : float
        A lane that has not landed by this time fails, s (the reference's default).
    max_steps : int
        A lane that needs more accepted and rejected steps than this fails.
    """

    rtol: float = 1e-9
    atol: float = 1e-12
    t_end: float = 10.0
    max_steps: int = 100_000
    stop_at_kinks: bool = True
    """End a step at each crossing of a kink of the crease law (see the module notes)."""
    engine: str = "numpy"
    """``"numpy"``: the vectorised integrator of this module; ``"c"``: the native C release jump of
    :mod:`tmpjump.simulation.batch_native` (needs gcc and the source checkout; faster, see bench_batch.py)."""

    def __post_init__(self) -> None:
        for name in ("rtol", "atol"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 < value < 1):
                raise InvalidParameterError(name, value, f"0 < {name} < 1")
        if not (math.isfinite(self.t_end) and self.t_end > 0):
            raise InvalidParameterError("t_end", self.t_end, "a finite time > 0 s")
        if not (isinstance(self.max_steps, int) and self.max_steps > 0):
            raise InvalidParameterError("max_steps", self.max_steps, "a positive integer")
        if self.engine not in ENGINES:
            raise InvalidParameterError("engine", self.engine, "one of " + ", ".join(repr(e) for e in ENGINES))


@dataclass(frozen=True, eq=False)
class BatchTMPForceLaw:
    """The TMP bellows of a :class:`DesignBatch` as a force law, vectorised over the lanes.

    Like :class:`~tmpjump.model.dynamics.TMPForceLaw`, a trial state outside the reachable range is
    evaluated at the nearest admissible compression; the fold-limit events end such a lane.
    """

    design: DesignBatch
    name: str = "tmp"

    @property
    def u_lower(self) -> FloatArray:
        return self.design.full_stretch_compression

    @property
    def u_upper(self) -> FloatArray:
        return self.design.full_fold_compression

    def admissible(self, u: FloatArray) -> FloatArray:
        """``u`` moved just inside the reachable range (the margin of TMPForceLaw)."""
        span = self.u_upper - self.u_lower
        return np.clip(u, self.u_lower + _DOMAIN_MARGIN * span, self.u_upper - _DOMAIN_MARGIN * span)

    def force(self, u: FloatArray) -> FloatArray:
        return force(self.design, self.admissible(u))

    def stiffness(self, u: FloatArray) -> FloatArray:
        return tangent_stiffness(self.design, self.admissible(u))

    def energy(self, u: FloatArray) -> FloatArray:
        return stored_energy(self.design, self.admissible(u))

    def take(self, index: IntArray) -> "BatchTMPForceLaw":
        return BatchTMPForceLaw(self.design.take(index), self.name)


def _take_system(system: JumperSystem, index: IntArray) -> JumperSystem:
    """The sub-system of the lanes at ``index``."""
    law = system.law
    sub_law = law.take(index) if isinstance(law, BatchTMPForceLaw) else LinearForceLaw(law.k[index])
    return JumperSystem(system.jumper.take(index), sub_law)


@dataclass
class BatchJumps:
    """Release-jump results of n lanes (SI; NaN where a lane failed, with ``error`` set).

    Attributes
    ----------
    airtime, clearance, t_liftoff, t_landing : ndarray
        As :class:`~tmpjump.simulation.solver.JumpResult`, s and m.
    error : list of str
        Empty for a lane that landed, else why it failed.
    steps : ndarray of int
        Accepted plus rejected steps of each lane.
    """

    airtime: FloatArray
    clearance: FloatArray
    t_liftoff: FloatArray
    t_landing: FloatArray
    error: list[str]
    steps: IntArray

    @classmethod
    def empty(cls, n: int) -> "BatchJumps":
        nan = np.full(n, np.nan)
        return cls(nan.copy(), nan.copy(), nan.copy(), nan.copy(), [""] * n, np.zeros(n, dtype=np.intp))

    @property
    def ok(self) -> NDArray[np.bool_]:
        """True where the lane landed."""
        return np.array([not e for e in self.error])


def _combine(K: np.ndarray, row: tuple[tuple[int, float], ...]) -> FloatArray:
    """sum_j a_j K[j] over the nonzero coefficients, element-wise (no BLAS: bit-reproducible)."""
    (j0, a0), *rest = row
    out = a0 * K[j0]
    for j, a in rest:
        out = out + a * K[j]
    return out


def _rms(v: FloatArray) -> FloatArray:
    """Root mean square over the 4 state components, per lane."""
    return np.sqrt(np.sum(v * v, axis=0) / v.shape[0])


class _Steps:
    """Accepted steps with events, for a set of entries (one lane and one step each).

    Holds what DOP853's dense output needs (scipy's ``Dop853DenseOutput``): the state before
    and after the step, the 13 stages, the step size, the mode, and the global lane index.
    """

    def __init__(self, lane: IntArray, t_old: FloatArray, h: FloatArray, mode: IntArray, x_old: FloatArray,
                 x_new: FloatArray, K: np.ndarray, flags: dict[str, NDArray[np.bool_]]) -> None:
        self.lane, self.t_old, self.h, self.mode = lane, t_old, h, mode
        self.x_old, self.x_new, self.K, self.flags = x_old, x_new, K, flags

    def __len__(self) -> int:
        return int(self.lane.size)

    @staticmethod
    def concatenate(parts: list["_Steps"]) -> "_Steps":
        cat = np.concatenate
        return _Steps(cat([p.lane for p in parts]), cat([p.t_old for p in parts]), cat([p.h for p in parts]),
                      cat([p.mode for p in parts]), cat([p.x_old for p in parts], axis=1),
                      cat([p.x_new for p in parts], axis=1), cat([p.K for p in parts], axis=2),
                      {k: cat([p.flags[k] for p in parts]) for k in parts[0].flags})


class _DenseOutput:
    """DOP853's 7th-order interpolant over the steps of some entries (3 extra stages, as scipy)."""

    def __init__(self, system: JumperSystem, steps: _Steps) -> None:
        x0, h, mode = steps.x_old, steps.h, steps.mode
        Ks = np.empty((_A.shape[0],) + x0.shape)
        Ks[: _N_STAGES + 1] = steps.K
        for s in range(_N_STAGES + 1, _A.shape[0]):
            Ks[s] = system.derivatives(x0 + h * _combine(Ks, _A_ROWS[s]), mode)
        f_old, f_new = Ks[0], Ks[_N_STAGES]
        delta = steps.x_new - x0
        coeffs = [delta, h * f_old - delta, 2.0 * delta - h * (f_new + f_old)]
        coeffs += [h * _combine(Ks, row) for row in _D_ROWS]
        self.F = np.array(coeffs)  # (7, 4, k)
        self.x_old = x0

    def __call__(self, theta: FloatArray, which: IntArray, component: int | None = None) -> FloatArray:
        """States (4, len(which)), or one component, at the step fractions ``theta`` of entries ``which``."""
        if component is None:
            F, y0 = self.F[:, :, which], self.x_old[:, which]
        else:
            F, y0 = self.F[:, component, which], self.x_old[component, which]
        y = np.zeros_like(y0)
        for i in range(F.shape[0] - 1, -1, -1):  # scipy's nested evaluation, highest power first
            y = (y + F[i]) * (theta if (F.shape[0] - 1 - i) % 2 == 0 else 1.0 - theta)
        return y + y0


def _find_roots(g, g0: FloatArray, g1: FloatArray, *, tol: float = 1e-13, iterations: int = 80) -> FloatArray:
    """Step fractions theta in (0, 1] where each entry's ``g`` falls through zero (Illinois method).

    ``g(theta, which)`` evaluates the event function of the entries ``which`` at their step
    fractions ``theta``; ``g0 >= 0 >= g1`` are its values at the ends of the step. The result
    is the end of the final bracket on the side where g <= 0 (just after the crossing), so the
    state handed to the next mode is on the far side of the switching surface.
    """
    out = np.ones(g0.size)
    live = np.flatnonzero((g0 > 0.0) & (g1 < 0.0))
    a, b = np.zeros(live.size), np.ones(live.size)
    ga, gb = g0[live].astype(float), g1[live].astype(float)
    last = np.zeros(live.size, dtype=np.int8)  # which end was replaced last: +1 b, -1 a
    for _ in range(iterations):
        if live.size == 0:
            break
        theta = b - gb * (b - a) / (gb - ga)
        theta = np.where((theta > a) & (theta < b), theta, 0.5 * (a + b))
        gt = g(theta, live)
        below = gt <= 0.0
        replaced = np.where(below, 1, -1).astype(np.int8)
        twice = replaced == last
        a, ga = np.where(below, a, theta), np.where(below, np.where(twice, 0.5 * ga, ga), gt)
        b, gb = np.where(below, theta, b), np.where(below, gt, np.where(twice, 0.5 * gb, gb))
        last = replaced
        done = (b - a <= tol) | (gt == 0.0)
        out[live[done]] = b[done]
        keep = ~done
        live, a, b, ga, gb, last = live[keep], a[keep], b[keep], ga[keep], gb[keep], last[keep]
    out[live] = b
    return out


def _locate(system: JumperSystem, steps: _Steps) -> dict[str, FloatArray]:
    """Step fraction of each flagged event of each entry (inf where not flagged).

    Events (all falling through zero, as in solver.simulate): ``stretch`` u - u_lower,
    ``folded`` u_upper - u, ``liftoff`` the lift-off indicator, ``landing`` y1, ``apex`` v1.
    """
    dense = _DenseOutput(system, steps)
    n = len(steps)

    def on(which: IntArray) -> JumperSystem:
        return system if which.size == n else _take_system(system, which)

    law = system.law
    functions = {
        "landing": lambda y, w: y,
        "apex": lambda y, w: y,
        "liftoff": lambda y, w: on(w).liftoff_indicator(y),
    }
    component = {"landing": 0, "apex": 1}
    if isinstance(law, BatchTMPForceLaw):
        lo, hi = law.u_lower, law.u_upper
        functions["stretch"] = lambda y, w: on(w).compression(y) - lo[w]
        functions["folded"] = lambda y, w: hi[w] - on(w).compression(y)
    out = {}
    for kind, flag in steps.flags.items():
        theta = np.full(n, np.inf)
        sel = np.flatnonzero(flag)
        if sel.size and kind in functions:
            fun, comp = functions[kind], component.get(kind)

            def state(x: FloatArray, comp=comp) -> FloatArray:
                return x if comp is None else x[comp]

            g0 = fun(state(steps.x_old[:, sel]), sel)
            g1 = fun(state(steps.x_new[:, sel]), sel)
            theta[sel] = _find_roots(lambda th, w, fun=fun, comp=comp: fun(dense(th, sel[w], comp), sel[w]), g0, g1)
        out[kind] = theta
    out["_dense"] = dense  # type: ignore[assignment]
    return out


def _kink_compressions(law) -> FloatArray | None:
    """Compressions (kinks, lanes) where a crease of each TMP lane enters or leaves its linear
    range (NaN where a design has fewer); None for a smooth (linear) law."""
    if not isinstance(law, BatchTMPForceLaw):
        return None
    batch = law.design
    rows = []
    for i in range(len(batch)):
        design = batch.design(i)
        rows.append([float(compression_at(design, th)) for th in breakpoint_angles(design)])
    out = np.full((max(1, max(len(r) for r in rows)), len(rows)), np.nan)
    for i, r in enumerate(rows):
        out[: len(r), i] = r
    return out


class _Integrator:
    """The vectorised release-jump integration of one :class:`JumperBatch` and one force law.

    Lift-off is handled at once (it changes the dynamics); the other events (apexes, landing,
    fold limits) only end a lane or record a value, so their steps are kept and located
    together, many lanes per call, when the run ends.
    """

    def __init__(self, system: JumperSystem, options: BatchOptions) -> None:
        self.opt = options
        stop_at_kinks = options.stop_at_kinks
        n = len(system.jumper)
        self.result = BatchJumps.empty(n)
        self.system0 = system  # every lane, for locating the kept events
        self.system = system  # the live lanes
        self.lane = np.arange(n)  # global index of each live lane
        self.t = np.zeros(n)
        self.x = np.asarray(system.release_state(), dtype=float).reshape(4, n).copy()
        self.mode = np.full(n, GROUND, dtype=np.intp)
        self.rejected = np.zeros(n, dtype=bool)
        self.at_kink = np.zeros(n, dtype=bool)
        self.steps = np.zeros(n, dtype=np.intp)
        self.status = np.full(n, RUNNING)
        self.top_steps = np.zeros(n)  # highest y1 at step points, by global lane (clearance w/o apex)
        self.kinks = _kink_compressions(system.law) if stop_at_kinks else None
        self.kept: list[_Steps] = []
        # The release: a lane whose indicator is already <= 0 takes off at t = 0 (as simulate()).
        airborne = np.flatnonzero(system.liftoff_indicator(self.x) <= 0.0)
        self._take_off(airborne, self.t[airborne], self.x[:, airborne])
        self.f = system.derivatives(self.x, self.mode)
        self.h = self._initial_step()

    def _initial_step(self) -> FloatArray:
        """scipy's select_initial_step, per lane (error estimator of order 7)."""
        x, f, opt = self.x, self.f, self.opt
        scale = opt.atol + np.abs(x) * opt.rtol
        d0, d1 = _rms(x / scale), _rms(f / scale)
        h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6, 0.01 * d0 / np.where(d1 > 0, d1, 1.0))
        h0 = np.minimum(h0, opt.t_end)
        f1 = self.system.derivatives(x + h0 * f, self.mode)
        d2 = _rms((f1 - f) / scale) / h0
        big = np.maximum(d1, d2)
        h1 = np.where((d1 <= 1e-15) & (d2 <= 1e-15), np.maximum(1e-6, h0 * 1e-3),
                      (0.01 / np.where(big > 0, big, 1.0)) ** (1.0 / 8.0))
        return np.minimum(np.minimum(100 * h0, h1), opt.t_end)

    def _take_off(self, idx: IntArray, t_event: FloatArray, x_event: FloatArray) -> None:
        """Live lanes ``idx`` leave the ground at ``t_event`` from the states ``x_event``."""
        if idx.size == 0:
            return
        self.x[:, idx] = x_event
        self.x[0:2, idx] = 0.0  # m1 at rest on the ground, as solver._take_off
        self.t[idx] = t_event
        self.mode[idx] = FLIGHT
        self.result.t_liftoff[self.lane[idx]] = t_event

    def _fail(self, idx: IntArray, reasons: Sequence[str]) -> None:
        """Live lanes ``idx`` end with these reasons."""
        for i, why in zip(idx, reasons):
            self.result.error[self.lane[i]] = why
        self.status[idx] = FAILED

    def _no_liftoff_reason(self, i: int) -> str:
        m1g = float(self.system.jumper.m1[i] * self.system.jumper.g[i])
        return ("no lift-off: the bellow's pull never exceeded the lower mass's weight "
                f"m1 g = {m1g:.6g} N (compress more, or lighten m1)")

    def _late_reason(self, i: int) -> str:
        if self.mode[i] == FLIGHT:
            return (f"lifted off at {self.result.t_liftoff[self.lane[i]]:.6g} s but did not land "
                    f"within {self.opt.t_end} s")
        return f"no lift-off within {self.opt.t_end} s"

    # -- one attempted step of every live lane -----------------------------------------------
    def step(self) -> None:
        opt = self.opt
        min_step = 10.0 * np.abs(np.nextafter(self.t, np.inf) - self.t)
        tiny = self.h < min_step
        if np.any(tiny):
            bad = np.flatnonzero(tiny)
            self._fail(bad, [f"integrator step size underflow at t = {self.t[i]:.6g} s" for i in bad])
        h = np.maximum(np.minimum(self.h, opt.t_end - self.t), min_step)
        x, mode, system = self.x, self.mode, self.system
        K = np.empty((_N_STAGES + 1,) + x.shape)
        K[0] = self.f
        for s in range(1, _N_STAGES):
            K[s] = system.derivatives(x + h * _combine(K, _A_ROWS[s]), mode)
        x_new = x + h * _combine(K, _B_ROW)
        K[_N_STAGES] = system.derivatives(x_new, mode)
        # scipy DOP853's error norm and step-size control, per lane.
        scale = opt.atol + np.maximum(np.abs(x), np.abs(x_new)) * opt.rtol
        e5 = np.sum((_combine(K, _E5_ROW) / scale) ** 2, axis=0)
        e3 = np.sum((_combine(K, _E3_ROW) / scale) ** 2, axis=0)
        denom = e5 + 0.01 * e3
        with np.errstate(invalid="ignore", divide="ignore"):
            err = np.where(denom > 0, h * e5 / np.sqrt(denom * 4), 0.0)
            factor = _SAFETY * err**_ERROR_EXPONENT
        accept = (err < 1.0) & (self.status == RUNNING)
        grow = np.where(err == 0.0, _MAX_FACTOR, np.minimum(_MAX_FACTOR, factor))
        grow = np.where(self.rejected, np.minimum(1.0, grow), grow)
        h_next = np.where(accept, h * grow, h * np.maximum(_MIN_FACTOR, factor))
        kink = self._kink_fraction(accept & ~self.at_kink, K, h, x_new)
        stop = np.isfinite(kink)
        accept &= ~stop
        self.h = np.where(stop, kink * h, h_next)
        self.rejected = ~accept & ~stop
        # One retry per kink: the step after a retry is taken as the error control allows.
        self.at_kink = stop | (self.at_kink & ~accept)
        self.steps += 1
        idx = np.flatnonzero(accept)
        if idx.size:
            self._accept(idx, K, h, x_new)
        running = self.status == RUNNING
        too_long = running & (self.steps >= opt.max_steps)
        if np.any(too_long):
            bad = np.flatnonzero(too_long)
            self._fail(bad, [f"more than {opt.max_steps} integrator steps by t = {self.t[i]:.6g} s" for i in bad])
        late = (self.status == RUNNING) & (self.t >= opt.t_end)
        if np.any(late):
            bad = np.flatnonzero(late)
            self._fail(bad, [self._late_reason(i) for i in bad])

    def _kink_fraction(self, accept: NDArray[np.bool_], K: np.ndarray, h: FloatArray,
                       x_new: FloatArray) -> FloatArray:
        """Where an accepted step crosses a kink of the force, the fraction of it to retry with.

        The crease law is only C1 where a crease enters or leaves its linear range, so the
        8th-order method loses its order across those compressions (and the error estimate
        its reliability). A step that crosses one is redone so that it ends there: every step
        then integrates a smooth force. The crossing is estimated on the cubic Hermite
        interpolant of u; inf where the step is kept as it is.
        """
        out = np.full(h.size, np.inf)
        if self.kinks is None:
            return out
        u0, u1 = self.system.compression(self.x), self.system.compression(x_new)
        s0, s1 = u0 - self.kinks, u1 - self.kinks  # (kinks, lanes)
        crossing = (s0 * s1 < 0.0) & accept
        lanes = np.flatnonzero(np.any(crossing, axis=0))
        if lanes.size == 0:
            return out
        # h du/dt at both ends; u = H0 - (y2 - y1), so du/dt = y1' - y2'
        hd0 = h[lanes] * (K[0][0, lanes] - K[0][2, lanes])
        hd1 = h[lanes] * (K[_N_STAGES][0, lanes] - K[_N_STAGES][2, lanes])
        a0, a1 = s0[:, lanes], s1[:, lanes]
        theta = np.clip(a0 / np.where(crossing[:, lanes], a0 - a1, 1.0), 0.0, 1.0)
        for _ in range(4):  # Newton on the Hermite cubic p(theta) - u_kink
            t2, t3 = theta * theta, theta * theta * theta
            p = (2 * t3 - 3 * t2 + 1) * a0 + (t3 - 2 * t2 + theta) * hd0 + (3 * t2 - 2 * t3) * a1 + (t3 - t2) * hd1
            dp = (6 * t2 - 6 * theta) * (a0 - a1) + (3 * t2 - 4 * theta + 1) * hd0 + (3 * t2 - 2 * theta) * hd1
            theta = np.clip(theta - p / np.where(dp != 0.0, dp, 1.0), 0.0, 1.0)
        first = np.min(np.where(crossing[:, lanes], theta, np.inf), axis=0)
        # Already at the kink (the retried step ended just short of it) or at the end: keep.
        redo = (first > 1e-6) & (first < 1.0 - 1e-6)
        out[lanes[redo]] = first[redo]
        return out

    def _accept(self, idx: IntArray, K: np.ndarray, h: FloatArray, x_new: FloatArray) -> None:
        """Detect the events of the accepted lanes ``idx`` and move them on."""
        system, x_old, law = self.system, self.x, self.system.law
        ground = self.mode[idx] == GROUND
        flight = ~ground
        no = np.zeros(idx.size, dtype=bool)
        stretch = folded = no
        if isinstance(law, BatchTMPForceLaw):  # the fold limits (terminal, like simulate's)
            u_new = system.compression(x_new)[idx]
            stretch = u_new <= law.u_lower[idx]
            folded = u_new >= law.u_upper[idx]
        liftoff = no
        if np.any(ground):  # one force evaluation of every live lane; the grounded ones count
            liftoff = ground & (system.liftoff_indicator(x_new)[idx] <= 0.0)
        y_old, y_new = x_old[0, idx], x_new[0, idx]
        landing = flight & (y_new <= 0.0) & (y_old >= 0.0) & ((y_new < 0.0) | (y_old > 0.0))
        apex = flight & (x_old[1, idx] > 0.0) & (x_new[1, idx] <= 0.0)
        # On the ground, an apex of the upper mass before any lift-off means that the jumper never
        # lifts off: with F_ext = 0 and F increasing in u, the damped 1-DOF ground motion only
        # shrinks in the phase plane, so the ground reaction stays above its value on the first
        # upward swing, where it stayed positive. (The reference would integrate on to t_end.)
        stuck = ground & ~liftoff & ~stretch & ~folded & (x_old[3, idx] > 0.0) & (x_new[3, idx] <= 0.0)
        ends = stretch | folded | landing
        lanes = self.lane[idx]
        self.top_steps[lanes] = np.where(flight, np.maximum(self.top_steps[lanes], y_new), self.top_steps[lanes])
        # Keep the steps of the events that do not change the dynamics (located at the end).
        keep = (ends | apex) & ~liftoff
        if np.any(keep):
            k = idx[keep]
            self.kept.append(_Steps(self.lane[k], self.t[k].copy(), h[k].copy(), self.mode[k].copy(),
                                    x_old[:, k].copy(), x_new[:, k].copy(), K[:, :, k].copy(),
                                    {"stretch": stretch[keep], "folded": folded[keep],
                                     "landing": landing[keep], "apex": apex[keep]}))
            self.status[idx[keep & ends]] = DONE  # finished: the kept step tells how
        if np.any(stuck):
            self._fail(idx[stuck], [self._no_liftoff_reason(i) for i in idx[stuck]])
        # Move on the lanes that continue.
        go = idx[~ends & ~liftoff & ~stuck]
        self.x[:, go] = x_new[:, go]
        self.t[go] = self.t[go] + h[go]
        self.f[:, go] = K[_N_STAGES][:, go]
        if np.any(liftoff):
            self._lift_off(idx[liftoff], K, h, x_new, stretch[liftoff], folded[liftoff])

    def _lift_off(self, li: IntArray, K: np.ndarray, h: FloatArray, x_new: FloatArray,
                  stretch: NDArray[np.bool_], folded: NDArray[np.bool_]) -> None:
        """Locate the lift-off of lanes ``li`` (and a fold limit in the same step) and act on it."""
        sub = _take_system(self.system, li)
        steps = _Steps(self.lane[li], self.t[li], h[li], self.mode[li], self.x[:, li], x_new[:, li], K[:, :, li],
                       {"liftoff": np.ones(li.size, dtype=bool), "stretch": stretch, "folded": folded})
        theta = _locate(sub, steps)
        limit = np.minimum(theta["stretch"], theta["folded"])
        fold_first = limit < theta["liftoff"]
        if np.any(fold_first):
            where = np.flatnonzero(fold_first)
            self._fail(li[where], [self._fold_reason(sub, steps, theta, w) for w in where])
        ok = np.flatnonzero(~fold_first)
        if ok.size:
            th = theta["liftoff"][ok]
            x_ev = theta["_dense"](th, ok)
            lanes = li[ok]
            self._take_off(lanes, steps.t_old[ok] + th * steps.h[ok], x_ev)
            self.f[:, lanes] = _take_system(self.system, lanes).derivatives(self.x[:, lanes], self.mode[lanes])
            # A lane whose lift-off came with a rejected-looking tail keeps its proposed step size.

    @staticmethod
    def _fold_reason(system: JumperSystem, steps: _Steps, theta: dict, w: int) -> str:
        stretch = theta["stretch"][w] <= theta["folded"][w]
        th = float(min(theta["stretch"][w], theta["folded"][w]))
        x = theta["_dense"](np.array([th]), np.array([w]))
        u = float(_take_system(system, np.array([w])).compression(x)[0])
        limit = "full stretch (theta_M = 90 deg)" if stretch else "fully folded (theta_M = 0 deg)"
        return str(FoldLimitError(float(steps.t_old[w] + th * steps.h[w]), limit, u))

    # -- the kept events, located together ----------------------------------------------------
    def _resolve_kept(self) -> None:
        if not self.kept:
            return
        steps = _Steps.concatenate(self.kept)
        self.kept = []
        system = _take_system(self.system0, steps.lane)
        theta = _locate(system, steps)
        dense = theta["_dense"]
        ends = np.minimum.reduce([theta["stretch"], theta["folded"], theta["landing"]])
        res = self.result
        # Landing and fold limits.
        landed = np.isfinite(theta["landing"]) & (theta["landing"] <= np.minimum(theta["stretch"], theta["folded"]))
        folded = np.isfinite(ends) & ~landed
        for w in np.flatnonzero(folded):
            res.error[steps.lane[w]] = self._fold_reason(system, steps, theta, w)
        t_end_of = {}
        for w in np.flatnonzero(np.isfinite(ends)):
            t_end_of[int(steps.lane[w])] = (float(steps.t_old[w]), float(ends[w]))
        lw = np.flatnonzero(landed)
        lanes = steps.lane[lw]
        res.t_landing[lanes] = steps.t_old[lw] + theta["landing"][lw] * steps.h[lw]
        res.airtime[lanes] = res.t_landing[lanes] - res.t_liftoff[lanes]
        # Apexes up to the end of a lane's flight count towards its clearance.
        top = np.full(self.result.airtime.size, -np.inf)
        aw = np.flatnonzero(np.isfinite(theta["apex"]))
        if aw.size:
            y_apex = dense(theta["apex"][aw], aw, 0)
            for w, y in zip(aw, y_apex):
                lane = int(steps.lane[w])
                last = t_end_of.get(lane)
                if last is not None and last[0] == steps.t_old[w] and theta["apex"][w] > last[1]:
                    continue  # an apex after the landing in the same step
                top[lane] = max(top[lane], y)
        res.clearance[lanes] = np.where(np.isfinite(top[lanes]), top[lanes],
                                        np.maximum(self.top_steps[lanes], 0.0))

    # -- the loop ------------------------------------------------------------------------------
    def _compact(self, progress: Callable[[int], None] | None = None) -> None:
        """Record the finished lanes' step counts and drop them from the live arrays."""
        finished = self.status != RUNNING
        if not np.any(finished):
            return
        if progress is not None:
            progress(int(np.count_nonzero(finished)))
        self.result.steps[self.lane[finished]] = self.steps[finished]
        keep = np.flatnonzero(~finished)
        for name in ("t", "mode", "rejected", "at_kink", "steps", "status", "h", "lane"):
            setattr(self, name, getattr(self, name)[keep])
        self.x = self.x[:, keep]
        self.f = self.f[:, keep]
        if self.kinks is not None:
            self.kinks = self.kinks[:, keep]
        if keep.size:
            self.system = _take_system(self.system, keep)

    def run(self, progress: Callable[[int], None] | None = None) -> BatchJumps:
        """Integrate until every lane has ended; ``progress`` gets the number of lanes that end."""
        self._compact(progress)
        while self.status.size:
            self.step()
            self._compact(progress)
        self._resolve_kept()
        return self.result


def release_jumps(jumpers: JumperBatch, *, linear: bool = False, options: BatchOptions = BatchOptions(),
                  progress: Callable[[int], None] | None = None) -> BatchJumps:
    """The release jump of every jumper of a batch (vectorised :func:`tmpjump.simulation.solver.release_jump`).

    Parameters
    ----------
    jumpers : JumperBatch
        n jumpers with one crease law and one lift-off criterion.
    linear : bool
        Jump with the equivalent linear springs (F = k_eq u, same masses and C) instead.
    options : BatchOptions
        Tolerances and limits.
    progress : callable, optional
        Called with the number of jumpers that just ended (landed or failed).

    Returns
    -------
    BatchJumps
        Airtime, clearance, lift-off and landing times per jumper; the reason where one failed.
    """
    if options.engine == "c":
        from tmpjump.simulation.batch_native import release_jumps_native

        out = release_jumps_native(jumpers, linear=linear, rtol=options.rtol, atol=options.atol, t_end=options.t_end)
        if progress is not None:
            progress(len(jumpers))
        return out
    law = LinearForceLaw(jumpers.k_eq) if linear else BatchTMPForceLaw(jumpers.design)
    return _Integrator(JumperSystem(jumpers, law), options).run(progress)


# -- designs in, metrics out ----------------------------------------------------------------------
@dataclass
class BatchEvaluation:
    """The release jump of n jumpers with their TMP bellows and with the equivalent linear springs.

    Arrays are SI and have one entry per jumper; ``error`` is empty where both jumps worked.
    """

    F_max: FloatArray
    stored_energy: FloatArray
    R_n: FloatArray
    k_eq: FloatArray
    C: FloatArray
    H0: FloatArray
    u_max: FloatArray
    tmp: BatchJumps
    linear: BatchJumps
    error: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.F_max.size)

    @property
    def airtime_ratio(self) -> FloatArray:
        """TMP airtime over the equivalent linear spring's."""
        return self.tmp.airtime / self.linear.airtime

    @property
    def clearance_ratio(self) -> FloatArray:
        """TMP clearance over the equivalent linear spring's."""
        return self.tmp.clearance / self.linear.clearance

    def metrics(self, i: int) -> dict[str, float | str]:
        """The results of jumper ``i`` (keys with units, like ``JumpResult.metrics``)."""
        return {
            "F_max_N": float(self.F_max[i]),
            "stored_energy_J": float(self.stored_energy[i]),
            "R_n": float(self.R_n[i]),
            "airtime_s": float(self.tmp.airtime[i]),
            "clearance_m": float(self.tmp.clearance[i]),
            "t_liftoff_s": float(self.tmp.t_liftoff[i]),
            "t_landing_s": float(self.tmp.t_landing[i]),
            "airtime_linear_s": float(self.linear.airtime[i]),
            "clearance_linear_m": float(self.linear.clearance[i]),
            "airtime_ratio": float(self.airtime_ratio[i]),
            "clearance_ratio": float(self.clearance_ratio[i]),
            "k_eq_N_per_m": float(self.k_eq[i]),
            "C_Ns_per_m": float(self.C[i]),
            "H0_m": float(self.H0[i]),
            "u_max_m": float(self.u_max[i]),
        }


    @staticmethod
    def concatenate(parts: Sequence["BatchEvaluation"]) -> "BatchEvaluation":
        """One evaluation of the jumpers of ``parts``, in order."""
        cat = np.concatenate

        def jumps(which: str) -> BatchJumps:
            runs = [getattr(p, which) for p in parts]
            return BatchJumps(*(cat([getattr(r, k) for r in runs]) for k in
                                ("airtime", "clearance", "t_liftoff", "t_landing")),
                              [e for r in runs for e in r.error], cat([r.steps for r in runs]))

        arrays = {k: cat([getattr(p, k) for p in parts])
                  for k in ("F_max", "stored_energy", "R_n", "k_eq", "C", "H0", "u_max")}
        return BatchEvaluation(**arrays, tmp=jumps("tmp"), linear=jumps("linear"),
                               error=[e for p in parts for e in p.error])


METRIC_KEYS: tuple[str, ...] = (
    "F_max_N", "stored_energy_J", "R_n", "airtime_s", "clearance_m", "t_liftoff_s", "t_landing_s",
    "airtime_linear_s", "clearance_linear_m", "airtime_ratio", "clearance_ratio", "k_eq_N_per_m",
    "C_Ns_per_m", "H0_m", "u_max_m")
"""The keys of :meth:`BatchEvaluation.metrics`, in order."""


def evaluate_jumpers(jumpers: Sequence[Jumper], options: BatchOptions = BatchOptions(),
                     *, linear: bool = True, progress: Callable[[float], None] | None = None) -> BatchEvaluation:
    """TMP and equivalent-linear release jumps of validated jumpers, in one batch per option set.

    Parameters
    ----------
    jumpers : sequence of Jumper
        Any mix of crease laws and lift-off criteria (split internally).
    options : BatchOptions
        Integrator settings.
    linear : bool
        Also jump with the equivalent linear springs (else their columns stay NaN).
    progress : callable, optional
        Called with the (fractional) number of designs done as their jumps end.
    """
    n = len(jumpers)
    share = 0.5 if linear else 1.0  # a design is done when its TMP and its linear jump are
    tick = None if progress is None else (lambda k: progress(share * k))
    if n == 0:
        raise InvalidParameterError("jumpers", "an empty list", "at least one jumper")
    nan = np.full(n, np.nan)
    out = BatchEvaluation(nan.copy(), nan.copy(), nan.copy(), nan.copy(), nan.copy(), nan.copy(), nan.copy(),
                          BatchJumps.empty(n), BatchJumps.empty(n), [""] * n)
    for idx in group_by_options(jumpers).values():
        batch = JumperBatch.from_jumpers([jumpers[i] for i in idx])
        for name in ("F_max", "stored_energy", "R_n", "k_eq", "C", "H0", "u_max"):
            getattr(out, name)[idx] = getattr(batch, name)
        runs = [(out.tmp, release_jumps(batch, options=options, progress=tick))]
        if linear:
            runs.append((out.linear, release_jumps(batch, linear=True, options=options, progress=tick)))
        for target, got in runs:
            for name in ("airtime", "clearance", "t_liftoff", "t_landing", "steps"):
                getattr(target, name)[idx] = getattr(got, name)
            for k, i in enumerate(idx):
                target.error[i] = got.error[k]
    for i in range(n):
        reasons = [f"{label}: {e}" for label, e in (("TMP jump", out.tmp.error[i]),
                                                    ("equivalent linear jump", out.linear.error[i])) if e]
        out.error[i] = "; ".join(reasons)
    return out
