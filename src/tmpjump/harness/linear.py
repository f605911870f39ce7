"""The TMPJumper FMUs against linearised transfer functions (python-control).

Two operating points (:mod:`tmpjump.simulation.linearize`): ``ground``, the static equilibrium under the
upper mass's weight, and ``flight``, the relative motion of the airborne masses about u = 0.

1. **The state-space model three ways** (ME FMUs): A, B, C, D from the analytic Jacobian of the
   Python model, from the FMU's directional derivatives (``fmi2GetDirectionalDerivative`` /
   ``fmi3GetDirectionalDerivative`` through fmpy), and from central finite differences of the
   FMU's own derivatives and outputs (``fmi*SetContinuousStates`` + ``GetDerivatives``).
2. **Small-signal responses** (every interface): the FMU is excited through fmpy with a small
   step and with sines of F_ext around the natural frequency. Its response minus that of an
   unperturbed run (the same FMU, the same start) is compared with ``control.step_response`` /
   ``control.forced_response`` in time, and its steady-state gain and phase (a least-squares fit
   over the last periods) with ``control.frequency_response``.
3. **Amplitude sweep**: the same at resonance with growing amplitude, where the linear model
   stops describing the nonlinear bellow (a figure, no check).

How the FMU is put at the operating point, through its interface only:

* ground: ``u0 = u_eq`` (the jumper starts at rest at the equilibrium), F_ext = 0;
* flight: a tiny gravity ``g = 0.001 m/s^2``, ``u0 = 0`` and a constant upward pull
  ``F_ext = -2 (m1 + m2) g``: the jumper lifts off within ~30 ms and then rises with acceleration
  g, its bellow resting at u_eq = -2 m1 g / k (about -0.3 um), i.e. about u = 0. In flight the
  relative motion does not depend on g, so the linear model is the ``flight`` model of the
  same jumper. (Why so small a g: near resonance the gain is sensitive to the natural frequency,
  d(phase) ~ 2 Q dk/k with Q ~ 24, and k changes by ~1e-4 over 3 um; at 0.3 um that bias is 3e-4 rad.)
  The step in flight pulls upward (a downward one would pull the rising jumper back to the ground).

What the FMU sees: a CS FMU (run by :func:`fmpy.simulate_fmu`) holds F_ext constant over each
communication step h (zero-order hold) and is sampled at the communication points. For such a
sampled-data interface the exact transfer function is the ZOH discretisation
``Gd = control.c2d(sys, h, 'zoh')``: the time response is compared with ``forced_response(Gd)``,
and the measured gain is mapped onto the continuous transfer function G by the exact factor
G(jw) / Gd(exp(jwh)) before it is compared with ``frequency_response(G)``. (That factor is about
1 / (sinc(w h/2) exp(-j w h/2)), the hold's response at the fundamental, plus the aliases of the
staircase's harmonics: 1.2 % at w = 232 rad/s with h = 5 ms.) An ME FMU is integrated by
:mod:`tmpjump.harness.me_driver` with the input signal itself (fmpy's CVode loop would hand it a
staircase on the solver's own steps), so its gain is compared with G directly.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from fmpy import simulate_fmu

from tmpjump.model.jumper import Jumper
from tmpjump.model.dynamics import FLIGHT, GROUND
from tmpjump.simulation.linearize import MODES, LinearModel, linearize
from tmpjump.model.presets import preset_jumper

from tmpjump.harness.checks import Check, at_most, not_measured
from tmpjump.harness.fmus import FMUInfo, HarnessError, xml_start_values
from tmpjump.harness.instance import Instance, open_instance
from tmpjump.harness.me_driver import simulate_me

GROUP = "linear"

MATRIX_TOLERANCE = 1e-6
"""Relative agreement of A, B, C, D between the three constructions (what the harness promises)."""
MATRIX_FLOOR = 1e-6
"""Entries below this fraction of a matrix's largest entry are compared against that scale."""
FD_STEP_STATE = 1e-6  # m and m/s
FD_STEP_INPUT = 1e-6  # N

GAIN_TOLERANCE = 0.01  # relative
PHASE_TOLERANCE = 0.01  # rad (0.57 deg)
TIME_TOLERANCE = 0.01  # max |dy_FMU - dy_TF| / max |dy_TF|
DRIFT_TOLERANCE = 1e-9  # m: an unperturbed FMU at the ground equilibrium stays there

RESPONSE_AMPLITUDE = 1e-5
"""Size of the small-signal response, m: the excitation amplitude at each frequency is chosen so that
the linear model predicts |du| = 1e-5 m (1 % of the ground equilibrium's compression of 1.5 mm)."""
FLIGHT_GRAVITY = 1e-3  # m/s^2
FLIGHT_LEAD_TIME = 0.3  # s before the perturbation starts in flight (lift-off happens at ~10 ms)
GROUND_LEAD_TIME = 0.05  # s
SETTLE_TIME_CONSTANTS = 8.0  # the transient decays to exp(-8) = 3e-4 before the fit window
FIT_PERIODS = 20
STEP_DURATION_TIME_CONSTANTS = 3.0

CS_STEP = 5e-3  # s, communication step of the CS excitation runs (ZOH; accounted for exactly)
ME_OUTPUT_INTERVAL = 1e-3  # s, also the spacing of the ME input table

FREQUENCY_RATIOS: tuple[float, ...] = (0.5, 0.8, 0.95, 1.0, 1.05, 1.25, 2.0)
QUICK_FREQUENCY_RATIOS: tuple[float, ...] = (1.0,)
SWEEP_RESPONSE_AMPLITUDES: tuple[float, ...] = (1e-6, 1e-5, 1e-4, 3e-4, 1e-3, 2e-3)  # m, ground, at resonance
QUICK_SWEEP_RESPONSE_AMPLITUDES: tuple[float, ...] = (1e-5, 2e-3)

OUTPUTS: tuple[str, ...] = ("y2", "u")


# -- operating points as FMU set-ups ---------------------------------------------------------------
@dataclass(frozen=True)
class Scenario:
    """An operating point as the FMU sees it: start values, the nominal input, the linear model."""

    mode: str
    jumper: Jumper
    model: LinearModel
    start_values: dict[str, float]
    F_nominal: float  # N
    lead_time: float  # s, the perturbation starts here

    @property
    def omega_n(self) -> float:
        return self.model.oscillator[0]

    @property
    def decay_rate(self) -> float:
        """-Re of the oscillatory poles, 1/s."""
        w, z = self.model.oscillator
        return w * z

    def system(self) -> Any:
        return self.model.to_control()


def scenario(mode: str) -> Scenario:
    """The set-up of ``mode`` for the FMUs' default design (the nonlinear preset)."""
    base = preset_jumper("nonlinear")
    if mode == "ground":
        model = linearize(base, GROUND)
        return Scenario(mode, base, model, {"u0": model.operating_point.u}, 0.0, GROUND_LEAD_TIME)
    if mode == "flight":
        jumper = dataclasses.replace(base, g=FLIGHT_GRAVITY)
        model = linearize(jumper, FLIGHT)
        pull = -2.0 * (jumper.m1 + jumper.m2) * FLIGHT_GRAVITY
        return Scenario(mode, jumper, model, {"g": FLIGHT_GRAVITY, "u0": 0.0}, pull, FLIGHT_LEAD_TIME)
    raise HarnessError(f"unknown operating point {mode!r}: one of {', '.join(MODES)}")


# -- 1. matrices three ways ------------------------------------------------------------------------
@dataclass
class Matrices:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def items(self) -> list[tuple[str, np.ndarray]]:
        return [("A", self.A), ("B", self.B), ("C", self.C), ("D", self.D)]


def matrix_error(M: np.ndarray, reference: np.ndarray) -> float:
    """max |M - M_ref| / max(|M_ref|, MATRIX_FLOOR * max|M_ref|), entrywise."""
    scale = max(float(np.max(np.abs(reference))), 1e-300) * MATRIX_FLOOR
    return float(np.max(np.abs(M - reference) / np.maximum(np.abs(reference), scale)))


def _put_at(inst: Instance, x: np.ndarray, u: np.ndarray, inputs: Sequence[str]) -> None:
    if len(inputs):
        inst.set(inputs, u)
    inst.set_states(x)


def directional_matrices(inst: Instance, x: np.ndarray, u: float | Sequence[float] | np.ndarray,
                         inputs: Sequence[str] = ("F_ext",), outputs: Sequence[str] = OUTPUTS) -> Matrices:
    """[A B; C D] column by column from the FMU's directional derivatives at (x, u).

    ``u`` holds the values of the Real ``inputs`` (a float for one input); the rows of C and D
    are the Real ``outputs``. Defaults: the TMPJumper's input F_ext and outputs y2, u.
    """
    u_values = np.atleast_1d(np.asarray(u, dtype=float))
    _put_at(inst, x, u_values, inputs)
    unknowns = inst.derivative_refs + inst.refs(outputs)
    n = inst.n_states
    AC = np.column_stack([inst.directional_derivative(unknowns, [vr], [1.0]) for vr in inst.state_refs])
    if len(inputs):
        BD = np.column_stack([inst.directional_derivative(unknowns, [vr], [1.0]) for vr in inst.refs(inputs)])
    else:
        BD = np.zeros((len(unknowns), 0))
    return Matrices(AC[:n], BD[:n], AC[n:], BD[n:])


def _evaluate(inst: Instance, x: np.ndarray, u: np.ndarray, inputs: Sequence[str],
              outputs: Sequence[str]) -> np.ndarray:
    _put_at(inst, x, u, inputs)
    return np.concatenate([inst.derivatives(), inst.get(outputs)])


def finite_difference_matrices(inst: Instance, x: np.ndarray, u: float | Sequence[float] | np.ndarray,
                               inputs: Sequence[str] = ("F_ext",), outputs: Sequence[str] = OUTPUTS,
                               state_steps: float | Sequence[float] | np.ndarray = FD_STEP_STATE,
                               input_steps: float | Sequence[float] | np.ndarray = FD_STEP_INPUT) -> Matrices:
    """[A B; C D] by central differences of the FMU's derivatives and outputs.

    ``state_steps`` and ``input_steps`` are the perturbations, one per state / input (or one
    for all), in the variables' units.
    """
    u0 = np.atleast_1d(np.asarray(u, dtype=float))
    n, m = inst.n_states, len(inputs)
    hx = np.broadcast_to(np.asarray(state_steps, dtype=float), (n,))
    hu = np.broadcast_to(np.asarray(input_steps, dtype=float), (m,))
    cols = []
    for j in range(n):
        e = np.zeros(n)
        e[j] = hx[j]
        cols.append((_evaluate(inst, x + e, u0, inputs, outputs) - _evaluate(inst, x - e, u0, inputs, outputs))
                    / (2 * hx[j]))
    AC = np.column_stack(cols)
    bd = []
    for j in range(m):
        e = np.zeros(m)
        e[j] = hu[j]
        bd.append((_evaluate(inst, x, u0 + e, inputs, outputs) - _evaluate(inst, x, u0 - e, inputs, outputs))
                  / (2 * hu[j]))
    BD = np.column_stack(bd) if bd else np.zeros((AC.shape[0], 0))
    _put_at(inst, x, u0, inputs)
    return Matrices(AC[:n], BD[:n], AC[n:], BD[n:])


def lift_off(inst: Instance, jumper: Jumper) -> None:
    """Put an ME instance in flight through its interface, as an importer's integrator would.

    The states are set to a stretched bellow on the ground, where the ground reaction is negative
    (the bellow pulls m1 up harder than its weight); the event iteration that follows is what an
    importer runs after it located that sign change: the FMU switches to flight.
    """
    stretch = 0.3 * jumper.design.full_stretch_compression  # 30 % of the way to full stretch (u < 0)
    inst.set_states(np.array([0.0, 0.0, jumper.H0 - stretch, 0.0]))
    inst.event_update()
    if not bool(inst.fmu.getBoolean(inst.refs(("airborne",)))[0]):
        raise HarnessError(f"{inst.info.label}: the jumper did not lift off with the bellow stretched by "
                           f"{-stretch * 1e3:.3g} mm (its ground reaction is negative there)")


@dataclass
class MatrixComparison:
    mode: str
    analytic: Matrices
    directional: Matrices | None = None
    finite_difference: Matrices | None = None
    error: str | None = None


def compare_matrices(info: FMUInfo, mode: str) -> MatrixComparison:
    """The three state-space models of the ME FMU at the ``mode`` operating point."""
    jumper = preset_jumper("nonlinear")
    model = linearize(jumper, mode)
    point = model.operating_point
    cmp = MatrixComparison(mode, Matrices(model.A, model.B, model.C, model.D))
    start = {"u0": point.u} if mode == "ground" else {}
    try:
        with open_instance(info, "ME", start, apply_defaults=True) as inst:
            if mode == "flight":
                lift_off(inst, jumper)
            cmp.directional = directional_matrices(inst, point.x, point.F_ext)
            cmp.finite_difference = finite_difference_matrices(inst, point.x, point.F_ext)
    except Exception as exc:  # noqa: BLE001 - an FMU failing is a finding
        cmp.error = f"{type(exc).__name__}: {exc}"
    return cmp


def matrix_checks(info: FMUInfo, cmp: MatrixComparison) -> list[Check]:
    names = [f"{cmp.mode}: {M} from {src} vs analytic Jacobian, max rel. error"
             for src in ("directional derivatives", "finite differences") for M in "ABCD"]
    if cmp.directional is None or cmp.finite_difference is None:
        return not_measured(info.label, GROUP, names, MATRIX_TOLERANCE, f"the probe failed: {cmp.error}")
    checks = []
    k = 0
    for src in (cmp.directional, cmp.finite_difference):
        for (name, M), (_, ref) in zip(src.items(), cmp.analytic.items()):
            checks.append(at_most(info.label, GROUP, names[k], matrix_error(M, ref), MATRIX_TOLERANCE, "",
                                  f"max |{name}| = {np.max(np.abs(ref)):.6g}"))
            k += 1
    return checks


# -- 2. small-signal responses ---------------------------------------------------------------------
@dataclass(frozen=True)
class Excitation:
    """A perturbation of F_ext added at ``lead_time``: a step or a sine (amplitude in N)."""

    kind: str  # "step" or "sine"
    amplitude: float
    omega: float = 0.0  # rad/s

    def __call__(self, tau: np.ndarray) -> np.ndarray:
        """The perturbation at times tau after its start (zero before)."""
        on = tau >= 0.0
        if self.kind == "step":
            return np.where(on, self.amplitude, 0.0)
        return np.where(on, self.amplitude * np.sin(self.omega * np.maximum(tau, 0.0)), 0.0)


@dataclass
class Response:
    """One perturbed run minus the nominal run, and the linear model's prediction."""

    mode: str
    interface: str
    excitation: Excitation
    t: np.ndarray = field(default_factory=lambda: np.empty(0))  # s, from the perturbation's start
    fmu: np.ndarray = field(default_factory=lambda: np.empty((2, 0)))  # dy2, du (m)
    linear: np.ndarray = field(default_factory=lambda: np.empty((2, 0)))
    G_fmu: np.ndarray | None = None  # measured complex gain per output (sines), mapped onto G, m/N
    G_tf: np.ndarray | None = None  # the continuous transfer function G(jw), m/N
    error: str | None = None

    @property
    def time_error(self) -> float:
        """max |dy_FMU - dy_TF| / max |dy_TF| over both outputs."""
        return float(max(np.max(np.abs(self.fmu[i] - self.linear[i])) / np.max(np.abs(self.linear[i]))
                         for i in range(len(OUTPUTS))))

    @property
    def gain_error(self) -> float:
        assert self.G_fmu is not None and self.G_tf is not None
        return float(np.max(np.abs(np.abs(self.G_fmu) / np.abs(self.G_tf) - 1.0)))

    @property
    def phase_error(self) -> float:
        assert self.G_fmu is not None and self.G_tf is not None
        return float(np.max(np.abs(np.angle(self.G_fmu / self.G_tf))))

    @property
    def complex_error(self) -> float:
        """max |G_FMU / G_TF - 1| (bounds both the gain and the phase error)."""
        assert self.G_fmu is not None and self.G_tf is not None
        return float(np.max(np.abs(self.G_fmu / self.G_tf - 1.0)))


def _input_table(scn: Scenario, exc: Excitation | None, t_end: float, dt: float) -> np.ndarray:
    t = np.arange(0.0, t_end + 0.5 * dt, dt)
    F = np.full(t.size, scn.F_nominal)
    if exc is not None:
        F = F + exc(t - scn.lead_time)
        if exc.kind == "step":  # an exact discontinuity: fmpy treats a repeated time as an input event
            i = int(np.searchsorted(t, scn.lead_time))
            t = np.insert(t, i, scn.lead_time)
            F = np.insert(F, i, scn.F_nominal)
    table = np.zeros(t.size, dtype=[("time", float), ("F_ext", float)])
    table["time"], table["F_ext"] = t, F
    return table


def run_fmu(info: FMUInfo, interface: str, scn: Scenario, exc: Excitation | None, t_end: float) -> np.ndarray:
    """Time, y2 and u (shape (3, n)) of one run at the regular output points.

    CS: :func:`fmpy.simulate_fmu` with the input table on the communication grid (held over
    each step). ME: :func:`tmpjump.harness.me_driver.simulate_me`, which hands the FMU the input signal
    itself in every derivative evaluation.
    """
    names = list(OUTPUTS) + ["airborne"]
    if interface == "CS":
        result = simulate_fmu(
            str(info.unzipdir), model_description=info.description, start_time=0.0, stop_time=t_end,
            fmi_type="CoSimulation", output_interval=CS_STEP,
            start_values={**xml_start_values(info), **scn.start_values},
            input=_input_table(scn, exc, t_end, CS_STEP), output=names,
            record_events=False)
        rows = np.vstack([result["time"]] + [result[n] for n in names]).astype(float)
    else:
        F_ext = _scalar_input(scn, exc)
        rows = simulate_me(info, dict(scn.start_values), F_ext, t_end, ME_OUTPUT_INTERVAL, names,
                           breakpoints=(scn.lead_time,))
    t, airborne = rows[0], rows[-1].astype(bool)
    after = t >= scn.lead_time
    if scn.mode == "ground" and np.any(airborne):
        raise HarnessError(f"the jumper lifted off at t = {t[np.argmax(airborne)]:.4g} s during a ground test")
    if scn.mode == "flight" and not np.all(airborne[after]):
        raise HarnessError("the jumper was not airborne throughout the flight test "
                           f"(on the ground at t = {t[after][np.argmin(airborne[after])]:.4g} s)")
    return rows[:-1]


def _scalar_input(scn: Scenario, exc: Excitation | None) -> Callable[[float], float]:
    """F_ext(t) as a plain scalar function (the ME integrator calls it in every evaluation)."""
    F0, t0 = scn.F_nominal, scn.lead_time
    if exc is None:
        return lambda t: F0
    a, w = exc.amplitude, exc.omega
    if exc.kind == "step":
        return lambda t: F0 + (a if t >= t0 else 0.0)
    return lambda t: F0 + (a * math.sin(w * (t - t0)) if t >= t0 else 0.0)


def _sampled_system(scn: Scenario, interface: str) -> Any:
    """The transfer function the FMU's interface realises: ZOH-sampled for CS, continuous for ME."""
    import control

    sys = scn.system()
    return control.c2d(sys, CS_STEP, "zoh") if interface == "CS" else sys


def _frequency_response(sys: Any, omega: float) -> np.ndarray:
    """Complex gain of each output at omega (rad/s)."""
    import control

    return np.squeeze(control.frequency_response(sys, [omega]).complex).reshape(-1)


ME_PREDICTION_REFINEMENT = 20
"""The ME prediction is computed on a grid this much finer than the output grid: forced_response
interpolates the input linearly, an error of (w dt)^2 / 8 (3e-6 at 2 w_n with 50 us)."""


def _linear_prediction(scn: Scenario, interface: str, exc: Excitation, tau: np.ndarray) -> np.ndarray:
    """dy2, du of the linear model for the input the FMU saw, at times tau >= 0 after the start."""
    import control

    sys = scn.system()
    if exc.kind == "step":  # an exact step for both interfaces (the CS step starts on a grid point)
        return exc.amplitude * control.step_response(sys, timepts=tau).outputs[:, 0, :]
    if interface == "CS":
        return control.forced_response(_sampled_system(scn, interface), timepts=tau, inputs=exc(tau)).outputs
    fine = np.linspace(tau[0], tau[-1], (tau.size - 1) * ME_PREDICTION_REFINEMENT + 1)
    y = control.forced_response(sys, timepts=fine, inputs=exc(fine)).outputs
    return y[:, ::ME_PREDICTION_REFINEMENT]


def fit_sine(tau: np.ndarray, y: np.ndarray, omega: float, window: float) -> complex:
    """Complex amplitude c of y ~ Im(c exp(j w tau)) + a + b tau over the last ``window`` seconds.

    The constant and the ramp absorb an offset and, in flight, the centre of mass's drift.
    """
    sel = tau >= tau[-1] - window
    ts = tau[sel]
    X = np.column_stack([np.sin(omega * ts), np.cos(omega * ts), np.ones_like(ts), ts - ts[0]])
    coef, *_ = np.linalg.lstsq(X, y[sel], rcond=None)
    return complex(coef[0], coef[1])


def response_amplitude_force(scn: Scenario, omega: float, target: float = RESPONSE_AMPLITUDE) -> float:
    """F_ext amplitude (N) for which the linear model predicts |du| = target at omega (0: static)."""
    import control

    # The static gain of u is the limit w -> 0 (A itself is singular: y1, v1 on the ground and the
    # centre of mass in flight are integrators that u does not see); 1e-6 w_n is close enough to
    # choose an amplitude.
    w = omega if omega > 0.0 else 1e-6 * scn.omega_n
    gain = abs(complex(np.squeeze(control.frequency_response(scn.system(), [w]).complex[1])))
    return target / gain


def measure_response(info: FMUInfo, interface: str, scn: Scenario, exc: Excitation, duration: float,
                     nominal: dict[float, np.ndarray]) -> Response:
    """Run the perturbed FMU for ``duration`` s after the perturbation's start, subtract the nominal
    run (cached by duration), compare with the TF."""
    resp = Response(scn.mode, interface, exc)
    t_end = round((scn.lead_time + duration) / CS_STEP) * CS_STEP
    try:
        if t_end not in nominal:
            nominal[t_end] = run_fmu(info, interface, scn, None, t_end)
        base = nominal[t_end]
        pert = run_fmu(info, interface, scn, exc, t_end)
    except Exception as exc_:  # noqa: BLE001 - an FMU failing is a finding
        resp.error = f"{type(exc_).__name__}: {exc_}"
        return resp
    after = base[0] >= scn.lead_time - 1e-9
    # The regular output grid, without fmpy's accumulated rounding (c2d needs exact multiples of h).
    tau = np.arange(int(np.count_nonzero(after))) * (CS_STEP if interface == "CS" else ME_OUTPUT_INTERVAL)
    if tau.size < 2 or not np.all(np.isfinite(base)) or not np.all(np.isfinite(pert)):
        # e.g. a non-finite start value: the FMU refused its steps and returned a few NaN rows
        resp.error = (f"the FMU gave no finite response after the perturbation's start (t = {scn.lead_time:.4g} s): "
                      f"{base.shape[1]} output rows up to t = {base[0][-1]:.4g} s")
        return resp
    resp.t = tau
    resp.fmu = (pert[1:] - base[1:])[:, after]
    resp.linear = _linear_prediction(scn, interface, exc, tau)
    if exc.kind == "sine":
        window = FIT_PERIODS * 2 * math.pi / exc.omega
        measured = np.array([fit_sine(tau, resp.fmu[i], exc.omega, window) / exc.amplitude
                             for i in range(len(OUTPUTS))])
        resp.G_tf = _frequency_response(scn.system(), exc.omega)
        resp.G_fmu = measured * resp.G_tf / _frequency_response(_sampled_system(scn, interface), exc.omega)
    return resp


def response_checks(info: FMUInfo, resp: Response) -> list[Check]:
    exc = resp.excitation
    if exc.kind == "step":
        label = f"{resp.mode} {resp.interface}: step {exc.amplitude:.3g} N"
        names = [f"{label}: max |dy - dy_TF| / max |dy_TF|"]
        limits = [TIME_TOLERANCE]
    else:
        label = f"{resp.mode} {resp.interface}: sine w = {exc.omega:.4g} rad/s"
        names = [f"{label}: max |dy - dy_TF| / max |dy_TF|", f"{label}: gain rel. error",
                 f"{label}: phase error"]
        limits = [TIME_TOLERANCE, GAIN_TOLERANCE, PHASE_TOLERANCE]
    if resp.error is not None:
        return not_measured(info.label, GROUP, names, limits, f"the run failed: {resp.error}")
    detail = f"outputs {', '.join(OUTPUTS)}; amplitude {exc.amplitude:.3g} N"
    checks = [at_most(info.label, GROUP, names[0], resp.time_error, limits[0], "", detail)]
    if exc.kind == "sine":
        g = np.abs(resp.G_tf[1])  # type: ignore[index]
        checks.append(at_most(info.label, GROUP, names[1], resp.gain_error, limits[1], "",
                              f"|u/F_ext| = {g:.6g} m/N (TF)"))
        checks.append(at_most(info.label, GROUP, names[2], resp.phase_error, limits[2], "rad",
                              f"phase of u/F_ext {np.degrees(np.angle(resp.G_tf[1])):.3f} deg (TF)"))  # type: ignore[index]
    return checks


def drift_check(info: FMUInfo, interface: str, scn: Scenario, nominal: dict[float, np.ndarray]) -> list[Check]:
    """An unperturbed FMU started at the ground equilibrium stays there."""
    if scn.mode != "ground" or not nominal:
        return []
    base = nominal[max(nominal)]
    y2_eq = scn.model.operating_point.x[2]
    drift = float(np.max(np.abs(base[1] - y2_eq)))
    return [at_most(info.label, GROUP, f"ground {interface}: drift of y2 at rest at u_eq", drift, DRIFT_TOLERANCE,
                    "m", f"u_eq = {scn.model.operating_point.u * 1e3:.6g} mm, {base[0][-1]:.3g} s")]


@dataclass
class SmallSignal:
    """Every response of one FMU interface at one operating point."""

    mode: str
    interface: str
    scenario: Scenario
    step: Response | None = None
    sines: list[Response] = field(default_factory=list)
    sweep: list[Response] = field(default_factory=list)


def durations(scn: Scenario, ratios: tuple[float, ...]) -> tuple[float, float]:
    """Run lengths after the perturbation's start (s): the step's, and the sines' (one for all, so
    that they share one nominal run): settle, then FIT_PERIODS of the slowest sine."""
    tau_c = 1.0 / scn.decay_rate
    slowest = min(ratios + (1.0,)) * scn.omega_n
    return STEP_DURATION_TIME_CONSTANTS * tau_c, SETTLE_TIME_CONSTANTS * tau_c + FIT_PERIODS * 2 * math.pi / slowest


def small_signal(info: FMUInfo, interface: str, mode: str, ratios: tuple[float, ...],
                 sweep: tuple[float, ...]) -> tuple[list[Check], SmallSignal]:
    """Step, sines at ``ratios`` x w_n and (ground) the amplitude sweep at w_n of one interface."""
    scn = scenario(mode)
    out = SmallSignal(mode, interface, scn)
    nominal: dict[float, np.ndarray] = {}
    checks: list[Check] = []
    step_time, sine_time = durations(scn, ratios)
    sign = 1.0 if mode == "ground" else -1.0  # see the module docstring
    out.step = measure_response(info, interface, scn, Excitation("step", sign * response_amplitude_force(scn, 0.0)),
                                step_time, nominal)
    checks += response_checks(info, out.step)
    for r in ratios:
        w = r * scn.omega_n
        resp = measure_response(info, interface, scn, Excitation("sine", sign * response_amplitude_force(scn, w), w),
                                sine_time, nominal)
        out.sines.append(resp)
        checks += response_checks(info, resp)
    if mode == "ground" and sweep:
        w = scn.omega_n
        done = {r.excitation: r for r in out.sines}
        for target in sweep:
            exc = Excitation("sine", response_amplitude_force(scn, w, target), w)
            out.sweep.append(done[exc] if exc in done else
                             measure_response(info, interface, scn, exc, sine_time, nominal))
    checks += drift_check(info, interface, scn, nominal)
    return checks, out


def validate_linear(info: FMUInfo, quick: bool = False) -> tuple[list[Check], dict[str, Any]]:
    """Every linear-model check of an FMU; the data behind the figures (TMPJumper)."""
    if info.model != "TMPJumper":
        return spring_damper_linear_checks(info), {}
    ratios = QUICK_FREQUENCY_RATIOS if quick else FREQUENCY_RATIOS
    sweep = QUICK_SWEEP_RESPONSE_AMPLITUDES if quick else SWEEP_RESPONSE_AMPLITUDES
    checks: list[Check] = []
    data: dict[str, Any] = {"matrices": [], "small_signal": []}
    if "ME" in info.interfaces:
        for mode in MODES:
            cmp = compare_matrices(info, mode)
            data["matrices"].append(cmp)
            checks += matrix_checks(info, cmp)
    for interface in info.interfaces:
        for mode in MODES:
            # The amplitude sweep (a figure, no checks) on the first interface only (ME if there is one).
            c, s = small_signal(info, interface, mode, ratios, sweep if interface == info.interfaces[0] else ())
            checks += c
            data["small_signal"].append(s)
    return checks, data


# -- TMPSpringDamper: the force element's own linearisation ---------------------------------------
SPRING_POINTS = 21  # compressions over the reachable range (the reference module's grid margin)


def spring_damper_linear_checks(info: FMUInfo) -> list[Check]:
    """dF/du and dF/du_dot of TMPSpringDamper from its directional derivatives (every interface
    that declares them) against the analytic tangent stiffness and C of the Python model."""
    from tmpjump.model.bellow_force import tangent_stiffness

    from tmpjump.harness.reference import FORCE_GRID_MARGIN

    jumper = preset_jumper("nonlinear")
    lo, hi = jumper.design.full_stretch_compression, jumper.design.full_fold_compression
    margin = FORCE_GRID_MARGIN * (hi - lo)
    u = np.linspace(lo + margin, hi - margin, SPRING_POINTS)
    k_ref = np.asarray(tangent_stiffness(jumper.design, u), dtype=float)
    checks = []
    for interface in info.interfaces:
        if not _provides_directional_derivatives(info, interface):
            continue
        name = f"{interface}: dF/du, dF/du_dot from directional derivatives vs tangent stiffness, C: max rel. error"
        try:
            with open_instance(info, interface, {}, apply_defaults=True) as inst:
                F, knowns = inst.refs(("F",)), inst.refs(("u", "u_dot"))
                err = 0.0
                for uk, kk in zip(u, k_ref):
                    inst.set(("u", "u_dot"), (uk, 0.0))
                    dF_du = inst.directional_derivative(F, knowns[:1], [1.0])[0]
                    dF_dv = inst.directional_derivative(F, knowns[1:], [1.0])[0]
                    err = max(err, abs(dF_du - kk) / abs(kk), abs(dF_dv - jumper.C) / jumper.C)
            checks.append(at_most(info.label, GROUP, name, err, MATRIX_TOLERANCE, "",
                                  f"{SPRING_POINTS} compressions from {u[0] * 1e3:.4g} to {u[-1] * 1e3:.4g} mm"))
        except Exception as exc:  # noqa: BLE001 - an FMU failing is a finding
            checks += not_measured(info.label, GROUP, [name], MATRIX_TOLERANCE, f"{type(exc).__name__}: {exc}")
    return checks


def _provides_directional_derivatives(info: FMUInfo, interface: str) -> bool:
    from xml.etree import ElementTree

    root = ElementTree.parse(info.unzipdir / "modelDescription.xml").getroot()
    element = root.find("ModelExchange" if interface == "ME" else "CoSimulation")
    attribute = "providesDirectionalDerivatives" if info.fmi_major >= 3 else "providesDirectionalDerivative"
    return element is not None and element.get(attribute, "false") == "true"
