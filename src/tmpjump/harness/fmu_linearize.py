"""Linearise any Model Exchange FMU (FMI 2 or FMI 3) into a named ``control.StateSpace``.

FMPy has no linearisation and python-control linearises only its own systems. This module puts
an ME FMU at an operating point through fmpy and builds

    dx/dt = A dx + B du,   dy = C dx + D du

for its continuous states x, chosen Real inputs u and Real outputs y, with the same tools the
harness uses for the TMPJumper (:mod:`tmpjump.harness.linear`): the FMU's directional derivatives
when it declares them (``providesDirectionalDerivative(s)``), else central differences of its
derivatives and outputs with steps scaled by the variables' nominal values. When both exist, the
difference between the two is reported (it measures the FD truncation and the FMU's own
consistency).

Operating points: the FMU as initialised (its start values, plus any the caller sets), the state
reached at a time T with the inputs held at their values (integrated by the harness's ME master,
:func:`tmpjump.harness.me_driver.integrate`), or a steady state f(x, u) = 0 found from the
initial state (scipy's least squares on nominal-scaled states).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from scipy.optimize import least_squares

from tmpjump.harness.fmus import FMUInfo, HarnessError, inspect_fmu
from tmpjump.harness.instance import Instance, open_instance
from tmpjump.harness.linear import Matrices, directional_matrices, finite_difference_matrices, matrix_error
from tmpjump.harness.me_driver import integrate

FD_RELATIVE_STEP = 6e-6
"""Central-difference step as a fraction of max(|value|, nominal): about eps^(1/3), which balances
the truncation error (~ h^2) against the rounding error (~ eps |f| / h) of a central difference."""
STEADY_STATE_TOLERANCE = 1e-9
"""A steady state: max |dx/dt| / nominal (1/s) at most this."""

_REAL_TYPES = ("Real", "Float64")


class LinearizeError(HarnessError):
    """The FMU cannot be linearised as asked (not ME, no states, an unknown variable, ...)."""


@dataclass
class FMULinearization:
    """The linear model of an FMU at one operating point.

    Attributes
    ----------
    A, B, C, D : ndarray
        The state-space matrices (SI of the variables: 1/s, unit of x per unit of u per s, ...).
    states, inputs, outputs : list of str
        Variable names of x (the states in the FMU's order), u and y.
    time : float
        Time of the operating point, s.
    x, u : ndarray
        States and inputs there.
    method : str
        ``"directional derivatives"`` or ``"finite differences"``: where A, B, C, D come from.
    difference : dict or None
        Max relative difference (:func:`tmpjump.harness.linear.matrix_error`) of the finite
        differences against the directional derivatives, per matrix, when the FMU has both.
    model : str
        The FMU's model name.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: list[str]
    inputs: list[str]
    outputs: list[str]
    time: float
    x: np.ndarray
    u: np.ndarray
    method: str
    model: str
    difference: dict[str, float] | None = None
    residual: float | None = field(default=None)  # max |dx/dt| / nominal at a steady state, 1/s

    @property
    def system(self) -> Any:
        """The ``control.StateSpace`` with named states, inputs and outputs."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, states=self.states, inputs=self.inputs,
                          outputs=self.outputs, name=self.model)

    @property
    def poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.A) if self.A.size else np.zeros(0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: matrices as nested lists, poles as [re, im] (1/s)."""
        return {
            "model": self.model, "time_s": self.time, "method": self.method,
            "states": self.states, "inputs": self.inputs, "outputs": self.outputs,
            "A": self.A.tolist(), "B": self.B.tolist(), "C": self.C.tolist(), "D": self.D.tolist(),
            "operating_point": {"x": dict(zip(self.states, self.x.tolist())),
                                "u": dict(zip(self.inputs, self.u.tolist()))},
            "poles": [[float(p.real), float(p.imag)] for p in self.poles],
            "directional_vs_finite_difference": self.difference,
            "steady_state_residual": self.residual,
        }


def _real_variables(info: FMUInfo, causality: str) -> list[str]:
    return [v.name for v in info.description.modelVariables
            if v.causality == causality and v.type in _REAL_TYPES and v.variability == "continuous"]


def _choose(info: FMUInfo, names: Sequence[str] | None, causality: str) -> list[str]:
    available = _real_variables(info, causality)
    if names is None:
        return available
    unknown = [n for n in names if n not in available]
    if unknown:
        raise LinearizeError(f"{info.path.name}: {unknown[0]!r} is not a continuous Real {causality} of "
                             f"{info.description.modelName} (those are: {', '.join(available) or 'none'})")
    return list(names)


def _nominal(info: FMUInfo, name: str) -> float:
    nominal = info.variables[name].nominal
    return abs(float(nominal)) if nominal not in (None, "") and float(nominal) != 0.0 else 1.0


def _provides_directional_derivatives(info: FMUInfo) -> bool:
    """The ModelExchange capability flag, read from the XML (fmpy 0.3 does not map FMI 3's
    ``providesDirectionalDerivatives`` onto its attribute)."""
    root = ET.parse(info.unzipdir / "modelDescription.xml").getroot()
    me = root.find("ModelExchange")
    flag = "providesDirectionalDerivatives" if info.fmi_major >= 3 else "providesDirectionalDerivative"
    return me is not None and me.get(flag, "false") == "true"


def _steady_state(inst: Instance, u: np.ndarray, inputs: Sequence[str], nominals: np.ndarray) -> tuple[np.ndarray, float]:
    """x with f(x, u) = 0 near the current state, and the residual max |dx/dt| / nominal (1/s).

    States whose derivatives depend on no state at the initial point (a zero row of A, e.g. the
    resting lower mass of the jumper on the ground: y1' = v1' = 0 whatever the state) are
    constants of the motion there and keep their values; the others are found by least squares
    (Levenberg-Marquardt) on nominal-scaled coordinates.
    """
    x0 = inst.states()
    A0 = finite_difference_matrices(inst, x0, u, inputs, (), state_steps=FD_RELATIVE_STEP *
                                    np.maximum(np.abs(x0), nominals), input_steps=1.0).A
    free = np.flatnonzero(np.any(A0 != 0.0, axis=1))

    def residual(z: np.ndarray) -> np.ndarray:
        x = x0.copy()
        x[free] += nominals[free] * z
        if len(inputs):
            inst.set(inputs, u)
        inst.set_states(x)
        return inst.derivatives() / nominals

    z = np.zeros(free.size)
    evaluations = 0
    if free.size:
        sol = least_squares(residual, z, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000)
        z, evaluations = sol.x, sol.nfev
    worst = float(np.max(np.abs(residual(z))))
    if not worst <= STEADY_STATE_TOLERANCE:
        raise LinearizeError(f"no steady state found from the initial state: max |dx/dt| / nominal = {worst:.3g} 1/s "
                             f"after {evaluations} evaluations (try --at-time or other start values)")
    x = x0.copy()
    x[free] += nominals[free] * z
    return x, worst


MAX_EVALUATIONS_TO_THE_OPERATING_TIME = 100_000
"""The work bound of ``at_time``: right-hand-side evaluations of the integration to it, about
10 s here (the TMPJumper takes 15,000 to t = 1 s, through its jump, and 38,000 to t = 5 s)."""


def linearization(path: Path | str, *, at_time: float | None = None, steady_state: bool = False,
                  inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None,
                  start_values: dict[str, Any] | None = None) -> FMULinearization:
    """Linearise the Model Exchange interface of the FMU at ``path``.

    Parameters
    ----------
    path : path
        An FMI 2 or FMI 3 FMU with a ModelExchange interface and continuous states.
    at_time : float, optional
        Linearise at this time (s) after integrating from the start with the inputs held at
        their start values; default: at the start, as initialised.
    steady_state : bool
        Linearise at a steady state (f(x, u) = 0) found from the initial state.
    inputs, outputs : list of str, optional
        The Real inputs (columns of B, D) and Real outputs (rows of C, D); default: every
        continuous Real input and output.
    start_values : dict, optional
        Variable name -> value set before initialisation (parameters, inputs, start states).

    Raises
    ------
    LinearizeError
        The FMU has no ME interface or no states, a name is not one of its inputs/outputs, the
        operating point options conflict, no steady state is found.
    """
    if at_time is not None and steady_state:
        raise LinearizeError("give either an operating time (--at-time) or --steady-state, not both")
    if at_time is not None and not (np.isfinite(at_time) and at_time >= 0.0):
        raise LinearizeError(f"invalid operating time {at_time!r} s: allowed a finite time >= 0")
    info = inspect_fmu(path, models=None)
    try:
        md = info.description
        name = Path(path).name
        if md.modelExchange is None:
            raise LinearizeError(f"{name} has no Model Exchange interface (it is a Co-Simulation-only FMU): "
                                 "linearising needs its ME equations")
        state_names = [d.variable.derivative.name for d in md.derivatives]
        if not state_names:
            raise LinearizeError(f"{name} has no continuous states: there is nothing to linearise "
                                 "(an algebraic FMU; its input-output sensitivities are its partial derivatives)")
        in_names = _choose(info, inputs, "input")
        out_names = _choose(info, outputs, "output")
        try:
            with open_instance(info, "ME", dict(start_values or {})) as inst:
                return _linearize_instance(inst, info, state_names, in_names, out_names, at_time, steady_state)
        except LinearizeError:
            raise
        except Exception as exc:  # fmpy raises plain Exceptions for a failed FMI call
            raise LinearizeError(f"{name}: {exc}") from exc
    finally:
        info.cleanup()


def _difference(M: np.ndarray, reference: np.ndarray) -> float:
    """Relative difference of M from the reference (absolute where the reference is all zero)."""
    if not reference.size:
        return 0.0
    if not np.any(reference):
        return float(np.max(np.abs(M)))
    return matrix_error(M, reference)


def _linearize_instance(inst: Instance, info: FMUInfo, state_names: list[str], in_names: list[str],
                        out_names: list[str], at_time: float | None, steady_state: bool) -> FMULinearization:
    u = inst.get(in_names) if in_names else np.zeros(0)
    time = 0.0
    if at_time is not None and at_time > 0.0:
        integrate(inst, lambda t: u, at_time, at_time, (), input_names=in_names,
                  max_evaluations=MAX_EVALUATIONS_TO_THE_OPERATING_TIME)
        time = at_time
    x_nominals = np.array([_nominal(info, n) for n in state_names])
    residual = None
    x = inst.states()
    if steady_state:
        x, residual = _steady_state(inst, u, in_names, x_nominals)
    u_nominals = np.array([_nominal(info, n) for n in in_names])
    fd = finite_difference_matrices(inst, x, u, in_names, out_names,
                                    state_steps=FD_RELATIVE_STEP * np.maximum(np.abs(x), x_nominals),
                                    input_steps=FD_RELATIVE_STEP * np.maximum(np.abs(u), u_nominals))
    chosen, method, difference = fd, "finite differences", None
    if _provides_directional_derivatives(info):
        dd = directional_matrices(inst, x, u, in_names, out_names)
        chosen, method = dd, "directional derivatives"
        difference = {k: _difference(M, R) for (k, M), (_, R) in zip(fd.items(), dd.items())}
    return FMULinearization(A=chosen.A, B=chosen.B, C=chosen.C, D=chosen.D, states=state_names, inputs=in_names,
                            outputs=out_names, time=time, x=np.array(x, dtype=float), u=np.array(u, dtype=float),
                            method=method, model=info.description.modelName, difference=difference,
                            residual=residual)


def linearize_fmu(path: Path | str, **options: Any) -> Any:
    """The linear model of an ME FMU as a ``control.StateSpace`` with named states, inputs, outputs.

    Takes the keyword arguments of :func:`linearization` (``at_time``, ``steady_state``, ``inputs``,
    ``outputs``, ``start_values``).
    """
    return linearization(path, **options).system


__all__ = ["FMULinearization", "LinearizeError", "Matrices", "linearization", "linearize_fmu"]
