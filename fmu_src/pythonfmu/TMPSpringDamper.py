"""TMPSpringDamper: the TMP bellow as a nonlinear spring-damper force element (FMI 2 CS, pythonfmu).

A thin wrapper of :mod:`tmpjump`: the outputs are functions of the current inputs (direct
feedthrough, no internal state), computed by :func:`tmpjump.force.force`,
:func:`tmpjump.force.stored_energy` and :func:`tmpjump.kinematics.theta_M`; the damper is the
linear viscous damper of MODEL.md with the coefficient C of eqs. 12-13.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

from tmpjump.design import Jumper
from tmpjump.errors import OutOfRangeError, TMPJumpError
from tmpjump.force import force, stored_energy
from tmpjump.kinematics import check_reachable, folding_ratio, theta_M

from tmpjump_slave import TMPSlave, jumper_from_parameters


@dataclass(frozen=True)
class SpringDamperModel:
    """The validated parameters: the design with its damping (a Jumper carries C and k_eq)."""

    jumper: Jumper


class TMPSpringDamper(TMPSlave):
    """The force element: inputs u, u_dot; outputs F, F_spring, F_damper, theta_M, folding_ratio, energy."""

    MODEL = "TMPSpringDamper"

    def _configure(self, values: dict[str, Any]) -> SpringDamperModel:
        return SpringDamperModel(jumper_from_parameters(values))

    def _compute(self, name: str) -> Any:
        jumper = self._checked_config().jumper
        if name in ("H0", "k_eq", "C"):
            return getattr(jumper, name)
        if name == "F_damper":
            return self._damper(jumper)
        u = self._values["u"]
        problem = self._input_problem("u", u)
        if problem:
            raise OutOfRangeError(problem)
        design = jumper.design
        if name == "F_spring":
            return float(force(design, u))
        if name == "F":
            return float(force(design, u)) + self._damper(jumper)
        if name == "theta_M":
            return float(theta_M(design, u))
        if name == "folding_ratio":
            return float(folding_ratio(theta_M(design, u)))
        if name == "energy":
            return float(stored_energy(design, u))
        raise KeyError(name)

    def _damper(self, jumper: Jumper) -> float:
        u_dot = self._values["u_dot"]
        problem = self._input_problem("u_dot", u_dot)
        if problem:
            raise OutOfRangeError(problem)
        # The linear viscous damper between the ends (MODEL.md): C (v2 - v1) on m1 is C u_dot.
        return jumper.C * u_dot

    def _input_problem(self, name: str, value: Any) -> Optional[str]:
        problem = super()._input_problem(name, value)
        if problem or name != "u":
            return problem
        try:
            check_reachable(self._checked_config().jumper.design, value)
        except OutOfRangeError as exc:
            return f"input u: {exc}"
        except TMPJumpError:  # invalid parameters are reported on their own
            return None
        return None

    def _step(self, config: SpringDamperModel, t: float, h: float) -> None:
        pass  # no state: the outputs follow the inputs
