"""The NumPy batch engine: the paper's release jump for many designs at once, vectorised over designs.

One NumPy integrator advances n jumpers together. Each jumper ("lane") has its own time, step
size, mode and events:

* DOP853 (:mod:`tmpjump.simulation.dop853`) with its error norm and the step-size control of
  the C integrator (Gustafsson's predictive factor), applied per lane;
* lift-off (the lift-off indicator of :class:`~tmpjump.model.dynamics.JumperSystem` falls to 0),
  landing (y1 falls to 0), the apexes of the lower mass (v1 falls to 0) and the fold limits
  (theta_M reaching 90 deg or 0 deg) located per lane on DOP853's 7th-order dense interpolant,
  by a vectorised bracketing root finder;
* an attempted step that crosses a kink of the force (a crease entering or leaving its linear
  range, where the crease law is only C1) is redone so that it ends at the kink: the 8th-order
  method keeps its order, and airtime and clearance converge about a hundred times faster;
* a lane ends at its first landing (done), at a fold limit, or when it cannot lift off (failed,
  with the reason as text). Finished lanes leave the batch so that the tail stays cheap; the
  events that only end a lane or record a value are located at the end, many lanes at a time.

The vector field is :meth:`JumperSystem.derivatives` of the reference with the same
:class:`~tmpjump.model.dynamics.TMPForceLaw`, evaluated for all lanes in one call on a
:class:`~tmpjump.model.design_batch.JumperBatch`. Nothing of the physics is written here.

The per-lane arithmetic is element-wise only (no BLAS reductions), so a lane's result does
not depend on which other lanes share its batch: the same designs give the same numbers in any
chunk and any process.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from tmpjump.errors import FoldLimitError
from tmpjump.model.bellow_force import breakpoint_angles
from tmpjump.model.design_batch import JumperBatch
from tmpjump.model.dynamics import FLIGHT, GROUND, JumperSystem, LinearForceLaw, TMPForceLaw
from tmpjump.model.kinematics import compression_at
from tmpjump.simulation import dop853
from tmpjump.simulation.batch_options import BatchOptions
from tmpjump.simulation.batch_results import BatchJumps

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

RUNNING, DONE, FAILED = 0, 1, 2
_MAX_CUTS = 4  # kink cuts of one step at most (as tmp_ode.c)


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
    """DOP853's 7th-order interpolant over the steps of some entries (3 extra stages per step)."""

    def __init__(self, system: JumperSystem, steps: _Steps) -> None:
        x0, h, mode = steps.x_old, steps.h, steps.mode
        K = np.empty((dop853.N_STAGES_EXTENDED,) + x0.shape)
        K[: dop853.N_STAGES + 1] = steps.K
        dop853.stage_states(lambda y: system.derivatives(y, mode), K, x0, h,
                            range(dop853.N_STAGES + 1, dop853.N_STAGES_EXTENDED))
        self.F = dop853.dense_coefficients(K, x0, steps.x_new, h)  # (7, 4, k)
        self.x_old = x0

    def __call__(self, theta: FloatArray, which: IntArray, component: int | None = None) -> FloatArray:
        """States (4, len(which)), or one component, at the step fractions ``theta`` of entries ``which``."""
        if component is None:
            return dop853.dense_value(self.F[:, :, which], self.x_old[:, which], theta)
        return dop853.dense_value(self.F[:, component, which], self.x_old[component, which], theta)


def _locate(system: JumperSystem, steps: _Steps) -> dict[str, FloatArray]:
    """Step fraction of each flagged event of each entry (inf where not flagged).

    Events (all falling through zero, as in solver.simulate): ``stretch`` u - u_lower,
    ``folded`` u_upper - u, ``liftoff`` the lift-off indicator, ``landing`` y1, ``apex`` v1.
    """
    dense = _DenseOutput(system, steps)
    n = len(steps)

    def on(which: IntArray) -> JumperSystem:
        return system if which.size == n else system.take(which)

    law = system.law
    functions = {
        "landing": lambda y, w: y,
        "apex": lambda y, w: y,
        "liftoff": lambda y, w: on(w).liftoff_indicator(y),
    }
    component = {"landing": 0, "apex": 1}
    if isinstance(law, TMPForceLaw):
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
            theta[sel] = dop853.find_roots(lambda th, w, fun=fun, comp=comp: fun(dense(th, sel[w], comp), sel[w]), g0, g1)
        out[kind] = theta
    out["_dense"] = dense  # type: ignore[assignment]
    return out


def _kink_compressions(law) -> FloatArray | None:
    """Compressions (4 kinks, lanes) where a crease of each TMP lane enters or leaves its linear
    range; None for a smooth (linear) law."""
    if not isinstance(law, TMPForceLaw):
        return None
    design = law.design
    return np.array([compression_at(design, th) for th in breakpoint_angles(design)], dtype=float).reshape(4, -1)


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
        # kink cuts of the current step, and the step size chosen before the first cut
        self.cuts = np.zeros(n, dtype=np.intp)
        self.was_cut = np.zeros(n, dtype=bool)
        self.h_uncut = np.zeros(n)
        # error norm and size of each lane's last accepted step (Gustafsson's controller; 0: none)
        self.err_accepted = np.zeros(n)
        self.h_accepted = np.zeros(n)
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
        d0, d1 = dop853.rms(x / scale), dop853.rms(f / scale)
        h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6, 0.01 * d0 / np.where(d1 > 0, d1, 1.0))
        h0 = np.minimum(h0, opt.t_end)
        f1 = self.system.derivatives(x + h0 * f, self.mode)
        d2 = dop853.rms((f1 - f) / scale) / h0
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
        if tiny.any():
            bad = np.flatnonzero(tiny)
            self._fail(bad, [f"integrator step size underflow at t = {self.t[i]:.6g} s" for i in bad])
        h = np.maximum(np.minimum(self.h, opt.t_end - self.t), min_step)
        x, mode, system = self.x, self.mode, self.system
        K = np.empty((dop853.N_STAGES + 1,) + x.shape)
        K[0] = self.f
        dop853.stage_states(lambda y: system.derivatives(y, mode), K, x, h, range(1, dop853.N_STAGES))
        x_new = x + h * dop853.combine(K, dop853.B_WEIGHTS)
        K[dop853.N_STAGES] = system.derivatives(x_new, mode)
        running = self.status == RUNNING
        # An attempt that crosses a kink is redone to end there, before its error is judged (across
        # a kink the error estimate would reject it again and again); a few cuts per step at most.
        kink = self._kink_fraction(running & (self.cuts < _MAX_CUTS), K, h, x_new)
        cut = np.isfinite(kink)
        # DOP853's error norm; the step-size control of tmp_ode.c (Gustafsson's predictive factor).
        scale = opt.atol + np.maximum(np.abs(x), np.abs(x_new)) * opt.rtol
        err = dop853.error_norm(K, h, scale)
        accept = (err < 1.0) & running & ~cut
        factor = dop853.step_factor(err)
        seen = self.err_accepted > 0
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = err / np.where(seen, self.err_accepted, 1.0)
            predicted = factor * (h / np.where(seen, self.h_accepted, h)) / np.sqrt(np.sqrt(np.sqrt(ratio)))
        gustafsson = (err > 0) & seen & ~self.was_cut
        grow = np.where(err == 0.0, dop853.MAX_FACTOR, np.where(gustafsson, np.minimum(factor, predicted), factor))
        grow = np.minimum(np.maximum(grow, dop853.MIN_FACTOR), dop853.MAX_FACTOR)  # np.clip without its wrapper
        grow = np.where(self.rejected, np.minimum(1.0, grow), grow)
        # A step cut short at a kink says little about the step size: go on with the size chosen before the cut.
        h_accepted_next = np.where(self.was_cut, self.h_uncut, h * grow)
        h_next = np.where(accept, h_accepted_next, h * np.maximum(dop853.MIN_FACTOR, factor))
        self.h_uncut = np.where(cut & ~self.was_cut, h, self.h_uncut)
        self.h = np.where(cut, kink * h, h_next)
        keep_err = accept & (err > 0)
        self.err_accepted = np.where(keep_err, err, self.err_accepted)
        self.h_accepted = np.where(keep_err, h, self.h_accepted)
        self.cuts = np.where(cut, self.cuts + 1, np.where(accept, 0, self.cuts))
        # a cut lasts until the attempt is accepted or rejected by the error control
        self.was_cut = cut | (self.was_cut & ~running)
        self.rejected = np.where(cut, self.rejected, ~accept)
        self.steps += 1
        idx = np.flatnonzero(accept)
        if idx.size:
            self._accept(idx, K, h, x_new)
        running = self.status == RUNNING
        too_long = running & (self.steps >= opt.max_steps)
        if too_long.any():
            bad = np.flatnonzero(too_long)
            self._fail(bad, [f"more than {opt.max_steps} integrator steps by t = {self.t[i]:.6g} s" for i in bad])
        late = (self.status == RUNNING) & (self.t >= opt.t_end)
        if late.any():
            bad = np.flatnonzero(late)
            self._fail(bad, [self._late_reason(i) for i in bad])

    def _kink_fraction(self, accept: NDArray[np.bool_], K: np.ndarray, h: FloatArray,
                       x_new: FloatArray) -> FloatArray:
        """Where an attempted step crosses a kink of the force, the fraction of it to retry with.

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
        kink, lanes = np.nonzero(crossing)  # the crossings only, one entry each
        if lanes.size == 0:
            return out
        # The Hermite cubic of u - u_kink over the step, in powers of theta (Horner's form):
        # p = a0 + theta (b1 + theta (b2 + theta b3)) with p(0) = a0, p(1) = a1, p'(0) = h u'(0),
        # p'(1) = h u'(1); u = H0 - (y2 - y1), so du/dt = y1' - y2'.
        a0, a1 = s0[kink, lanes], s1[kink, lanes]
        b1 = h[lanes] * (K[0][0, lanes] - K[0][2, lanes])
        hd1 = h[lanes] * (K[dop853.N_STAGES][0, lanes] - K[dop853.N_STAGES][2, lanes])
        da = a1 - a0
        b2 = 3.0 * da - 2.0 * b1 - hd1
        b3 = b1 + hd1 - 2.0 * da
        c2, c3 = 2.0 * b2, 3.0 * b3
        theta = np.minimum(np.maximum(a0 / (a0 - a1), 0.0), 1.0)
        for _ in range(4):  # Newton on p(theta) = 0 from the secant's root
            p = a0 + theta * (b1 + theta * (b2 + theta * b3))
            dp = b1 + theta * (c2 + theta * c3)
            theta = np.minimum(np.maximum(theta - p / np.where(dp != 0.0, dp, 1.0), 0.0), 1.0)
        # A crossing at an end of the attempt (it starts or ends a hair away from that kink) is one
        # the step already stops at: the first crossing strictly inside counts.
        theta = np.where((theta > 1e-6) & (theta < 1.0 - 1e-6), theta, np.inf)
        np.minimum.at(out, lanes, theta)
        return out

    def _accept(self, idx: IntArray, K: np.ndarray, h: FloatArray, x_new: FloatArray) -> None:
        """Detect the events of the accepted lanes ``idx`` and move them on."""
        system, x_old, law = self.system, self.x, self.system.law
        ground = self.mode[idx] == GROUND
        flight = ~ground
        no = np.zeros(idx.size, dtype=bool)
        stretch = folded = no
        if isinstance(law, TMPForceLaw):  # the fold limits (terminal, like simulate's)
            u_new = system.compression(x_new)[idx]
            stretch = u_new <= law.u_lower[idx]
            folded = u_new >= law.u_upper[idx]
        liftoff = no
        if ground.any():  # one force evaluation of every live lane; the grounded ones count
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
        if keep.any():
            k = idx[keep]
            self.kept.append(_Steps(self.lane[k], self.t[k].copy(), h[k].copy(), self.mode[k].copy(),
                                    x_old[:, k].copy(), x_new[:, k].copy(), K[:, :, k].copy(),
                                    {"stretch": stretch[keep], "folded": folded[keep],
                                     "landing": landing[keep], "apex": apex[keep]}))
            self.status[idx[keep & ends]] = DONE  # finished: the kept step tells how
        if stuck.any():
            self._fail(idx[stuck], [self._no_liftoff_reason(i) for i in idx[stuck]])
        # Move on the lanes that continue.
        go = idx[~ends & ~liftoff & ~stuck]
        self.x[:, go] = x_new[:, go]
        self.t[go] = self.t[go] + h[go]
        self.f[:, go] = K[dop853.N_STAGES][:, go]
        if liftoff.any():
            self._lift_off(idx[liftoff], K, h, x_new, stretch[liftoff], folded[liftoff])

    def _lift_off(self, li: IntArray, K: np.ndarray, h: FloatArray, x_new: FloatArray,
                  stretch: NDArray[np.bool_], folded: NDArray[np.bool_]) -> None:
        """Locate the lift-off of lanes ``li`` (and a fold limit in the same step) and act on it."""
        sub = self.system.take(li)
        steps = _Steps(self.lane[li], self.t[li], h[li], self.mode[li], self.x[:, li], x_new[:, li], K[:, :, li],
                       {"liftoff": np.ones(li.size, dtype=bool), "stretch": stretch, "folded": folded})
        theta = _locate(sub, steps)
        limit = np.minimum(theta["stretch"], theta["folded"])
        fold_first = limit < theta["liftoff"]
        if fold_first.any():
            where = np.flatnonzero(fold_first)
            self._fail(li[where], [self._fold_reason(sub, steps, theta, w) for w in where])
        ok = np.flatnonzero(~fold_first)
        if ok.size:
            th = theta["liftoff"][ok]
            x_ev = theta["_dense"](th, ok)
            lanes = li[ok]
            self._take_off(lanes, steps.t_old[ok] + th * steps.h[ok], x_ev)
            self.f[:, lanes] = self.system.take(lanes).derivatives(self.x[:, lanes], self.mode[lanes])
            # A lane whose lift-off came with a rejected-looking tail keeps its proposed step size.

    @staticmethod
    def _fold_reason(system: JumperSystem, steps: _Steps, theta: dict, w: int) -> str:
        stretch = theta["stretch"][w] <= theta["folded"][w]
        th = float(min(theta["stretch"][w], theta["folded"][w]))
        x = theta["_dense"](np.array([th]), np.array([w]))
        u = float(system.take(np.array([w])).compression(x)[0])
        limit = "full stretch (theta_M = 90 deg)" if stretch else "fully folded (theta_M = 0 deg)"
        return str(FoldLimitError(float(steps.t_old[w] + th * steps.h[w]), limit, u))

    # -- the kept events, located together ----------------------------------------------------
    def _resolve_kept(self) -> None:
        if not self.kept:
            return
        steps = _Steps.concatenate(self.kept)
        self.kept = []
        system = self.system0.take(steps.lane)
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
        if not finished.any():
            return
        if progress is not None:
            progress(int(np.count_nonzero(finished)))
        self.result.steps[self.lane[finished]] = self.steps[finished]
        keep = np.flatnonzero(~finished)
        for name in ("t", "mode", "rejected", "cuts", "was_cut", "h_uncut", "err_accepted", "h_accepted", "steps",
                     "status", "h", "lane"):
            setattr(self, name, getattr(self, name)[keep])
        self.x = self.x[:, keep]
        self.f = self.f[:, keep]
        if self.kinks is not None:
            self.kinks = self.kinks[:, keep]
        if keep.size:
            self.system = self.system.take(keep)

    def run(self, progress: Callable[[int], None] | None = None) -> BatchJumps:
        """Integrate until every lane has ended; ``progress`` gets the number of lanes that end."""
        self._compact(progress)
        while self.status.size:
            self.step()
            self._compact(progress)
        self._resolve_kept()
        return self.result


def release_jumps_numpy(jumpers: JumperBatch, *, linear: bool = False, options: BatchOptions = BatchOptions(),
                        progress: Callable[[int], None] | None = None) -> BatchJumps:
    """The release jump of every jumper of a batch with the NumPy engine (see :func:`batch.release_jumps`)."""
    law = LinearForceLaw(jumpers.k_eq) if linear else TMPForceLaw(jumpers.design)
    return _Integrator(JumperSystem(jumpers, law), options).run(progress)
