"""Linearisation of the jumper at its two operating points (state space, for python-control).

The state is ``x = [y1, v1, y2, v2]`` (m, m/s), the input ``F_ext`` (N, downward on m2) and the
outputs ``y2`` (m) and ``u = H0 - (y2 - y1)`` (m). Two operating points:

* ``ground``: m1 on the ground, m2 at rest where the bellow carries its weight,
  ``F(u_eq) = m2 g`` (a true equilibrium; y1 and v1 are constant in this mode, so their rows of
  ``A`` are zero and those two modes are uncontrollable poles at 0);
* ``flight``: both masses airborne with the bellow at rest, ``u = 0``, ``v1 = v2``. This is not an
  equilibrium: the pair falls freely. Since F(0) = 0 the free fall is a solution of the nonlinear
  model with F_ext = 0, and ``A, B, C, D`` describe the deviations from it exactly to first order
  (gravity is uniform, so positions and the common velocity do not enter A or B). The relative
  motion is an oscillator about u = 0; the centre of mass adds a double integrator (two poles at 0).

The matrices come from the analytic Jacobian of :class:`~tmpjump.model.dynamics.JumperSystem`
(``jacobian`` / ``input_jacobian``); nothing here differentiates numerically.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from tmpjump.model.jumper import Jumper
from tmpjump.model.dynamics import FLIGHT, GROUND, MODE_NAMES, STATE_NAMES, JumperSystem
from tmpjump.errors import InvalidParameterError, TMPJumpError

FloatArray = NDArray[np.float64]

MODES: tuple[str, ...] = ("ground", "flight")
INPUT_NAMES: tuple[str, ...] = ("F_ext",)
OUTPUT_NAMES: tuple[str, ...] = ("y2", "u")

FLIGHT_HEIGHT = 1.0
"""Height y1 (m) of the lower mass at the flight operating point; it does not enter A, B, C, D."""


class NoEquilibriumError(TMPJumpError):
    """The bellow cannot carry the upper mass's weight anywhere in its reachable range."""


@dataclass(frozen=True)
class OperatingPoint:
    """Where the model is linearised.

    Attributes
    ----------
    mode : int
        ``GROUND`` (0) or ``FLIGHT`` (1).
    x : ndarray, shape (4,)
        State ``[y1, v1, y2, v2]``, m and m/s.
    F_ext : float
        Input, N.
    u : float
        Compression at the point, m.
    x_dot : ndarray, shape (4,)
        dx/dt of the nonlinear model there: zero at the ground equilibrium, free fall in flight.
    """

    mode: int
    x: FloatArray
    F_ext: float
    u: float
    x_dot: FloatArray

    @property
    def mode_name(self) -> str:
        return MODE_NAMES[self.mode]

    def to_dict(self) -> dict[str, Any]:
        return {
            "mode": self.mode_name,
            "state": dict(zip(STATE_NAMES, (float(v) for v in self.x))),
            "F_ext_N": float(self.F_ext),
            "u_m": float(self.u),
            "state_derivative": dict(zip(STATE_NAMES, (float(v) for v in self.x_dot))),
        }


@dataclass(frozen=True)
class LinearModel:
    """``dx = A dx + B dF_ext``, ``dy = C dx + D dF_ext`` about an operating point (SI units).

    Attributes
    ----------
    A, B, C, D : ndarray
        Shapes (4, 4), (4, 1), (2, 4), (2, 1).
    state_names, input_names, output_names : tuple of str
    operating_point : OperatingPoint
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    operating_point: OperatingPoint

    @property
    def poles(self) -> NDArray[np.complex128]:
        """Eigenvalues of A, 1/s, sorted by imaginary part then real part.

        The double pole at 0 (the resting mass in ``ground``, the falling centre of mass in
        ``flight``) is a defective eigenvalue, which floating-point eigensolvers split into a
        pair of size ~sqrt(eps) ||A||; poles that small are reported as exactly 0.
        """
        eig = np.linalg.eigvals(self.A)
        tiny = np.sqrt(np.finfo(float).eps) * max(1.0, float(np.linalg.norm(self.A)))
        eig = np.where(np.abs(eig) < tiny, 0.0, eig).astype(complex)
        return np.asarray(eig[np.lexsort((eig.real, eig.imag))], dtype=np.complex128)

    @property
    def oscillator(self) -> tuple[float, float]:
        """Undamped natural frequency (rad/s) and damping ratio of the complex pole pair.

        Raises
        ------
        TMPJumpError
            If the model has no complex pole pair (an overdamped bellow).
        """
        complex_poles = [p for p in self.poles if p.imag > 0]
        if not complex_poles:
            raise TMPJumpError("the linear model has no oscillatory pole pair (overdamped)")
        p = complex_poles[0]
        omega_n = abs(p)
        return float(omega_n), float(-p.real / omega_n)

    def to_control(self) -> Any:
        """A ``control.StateSpace`` with the state, input and output names."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, states=list(self.state_names),
                          inputs=list(self.input_names), outputs=list(self.output_names),
                          name=f"jumper_{self.operating_point.mode_name}")

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (as printed by ``tmpjump linearize --json``)."""
        out: dict[str, Any] = {
            "A": self.A.tolist(), "B": self.B.tolist(), "C": self.C.tolist(), "D": self.D.tolist(),
            "states": list(self.state_names), "inputs": list(self.input_names),
            "outputs": list(self.output_names),
            "poles": [[float(p.real), float(p.imag)] for p in self.poles],
            "operating_point": self.operating_point.to_dict(),
        }
        try:
            omega_n, zeta = self.oscillator
            out["natural_frequency_rad_per_s"] = omega_n
            out["damping_ratio"] = zeta
        except TMPJumpError:
            pass
        return out


def mode_from_name(name: str) -> int:
    """``'ground'`` -> GROUND, ``'flight'`` -> FLIGHT."""
    if name not in MODES:
        raise InvalidParameterError("mode", name, "one of " + ", ".join(repr(m) for m in MODES))
    return GROUND if name == "ground" else FLIGHT


def ground_equilibrium_compression(jumper: Jumper) -> float:
    """The smallest compression u_eq > 0 with F(u_eq) = m2 g, m.

    The bellow is searched from u = 0 up to the release compression u_max (F(0) = 0 < m2 g, and
    the equilibrium under the weight alone is the first crossing).

    Raises
    ------
    NoEquilibriumError
        If F stays below m2 g on (0, u_max].
    """
    system = JumperSystem(jumper)
    weight = jumper.m2 * jumper.g
    grid = np.linspace(0.0, jumper.u_max, 257)
    residual = np.array([system.law.force(float(u)) - weight for u in grid])
    crossing = np.nonzero(residual[1:] >= 0.0)[0]
    if crossing.size == 0:
        raise NoEquilibriumError(
            f"the bellow never carries the upper mass's weight m2 g = {weight:.6g} N for "
            f"0 < u <= u_max = {jumper.u_max * 1e3:.6g} mm (its force there is at most "
            f"{residual.max() + weight:.6g} N): no ground equilibrium")
    i = int(crossing[0])
    if residual[i + 1] == 0.0:
        return float(grid[i + 1])
    return float(brentq(lambda u: system.law.force(u) - weight, grid[i], grid[i + 1], xtol=1e-16, rtol=1e-15))


def operating_point(jumper: Jumper, mode: int) -> OperatingPoint:
    """The ground equilibrium (``GROUND``) or the airborne point at u = 0 (``FLIGHT``)."""
    system = JumperSystem(jumper)
    if mode == GROUND:
        u = ground_equilibrium_compression(jumper)
        x = np.array([0.0, 0.0, jumper.H0 - u, 0.0])
    elif mode == FLIGHT:
        u = 0.0
        x = np.array([FLIGHT_HEIGHT, 0.0, FLIGHT_HEIGHT + jumper.H0, 0.0])
    else:
        raise InvalidParameterError("mode", mode, f"{GROUND} (ground) or {FLIGHT} (flight)")
    x_dot = system.derivatives(x, mode, 0.0)
    return OperatingPoint(mode=mode, x=x, F_ext=0.0, u=float(u), x_dot=np.asarray(x_dot, dtype=float))


def output_matrices() -> tuple[FloatArray, FloatArray]:
    """C and D of the outputs (y2, u): y2 = x[2], u = H0 - x[2] + x[0] (no feedthrough)."""
    C = np.array([[0.0, 0.0, 1.0, 0.0],
                  [1.0, 0.0, -1.0, 0.0]])
    return C, np.zeros((2, 1))


def linearize(jumper: Jumper, mode: int | str) -> LinearModel:
    """The jumper's linear model at the operating point of ``mode``.

    Parameters
    ----------
    jumper : Jumper
        The experiment (design, masses, damping, gravity).
    mode : {"ground", "flight"} or int
        Operating point (see the module docstring).

    Returns
    -------
    LinearModel
        A (1/s), B (1/kg for the velocity rows), C, D (m/m, m/N) and the operating point.
    """
    mode_id = mode_from_name(mode) if isinstance(mode, str) else int(mode)
    point = operating_point(jumper, mode_id)
    system = JumperSystem(jumper)
    A = np.asarray(system.jacobian(point.x, mode_id), dtype=float)
    B = np.asarray(system.input_jacobian(mode_id), dtype=float).reshape(4, 1)
    C, D = output_matrices()
    return LinearModel(A=A, B=B, C=C, D=D, state_names=STATE_NAMES, input_names=INPUT_NAMES,
                       output_names=OUTPUT_NAMES, operating_point=point)


def natural_frequency(jumper: Jumper, mode: int | str) -> float:
    """Undamped natural frequency of the oscillatory pole pair at the operating point, rad/s."""
    return linearize(jumper, mode).oscillator[0]

