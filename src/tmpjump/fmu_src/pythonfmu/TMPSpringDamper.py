"""TMPSpringDamper: the TMP bellow as a nonlinear spring-damper force element (FMI 2 CS, pythonfmu).

A thin wrapper of :mod:`tmpjump`: the outputs are functions of the current inputs (direct
feedthrough, no internal state), computed by :func:`tmpjump.model.bellow_force.force`,
:func:`tmpjump.model.bellow_force.stored_energy` and :func:`tmpjump.model.kinematics.theta_M`; the damper is the
linear viscous damper of MODEL.md with the coefficient C of eqs. 12-13.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

from tmpjump.model.jumper import Jumper
from tmpjump.errors import OutOfRangeError, TMPJumpError
from tmpjump.model.bellow_force import force, stored_energy
from tmpjump.model.kinematics import check_reachable, folding_ratio, theta_M

from tmpjump_slave import TMPSlave, jumper_from_parameters


@dataclass(frozen=True)
class SpringDamperModel:
    """The validated parameters: the design with its damping (a Jumper carries C and k_eq)."""

    jumper: Jumper


class TMPSpringDamper(TMPSlave):
    """The force element: inputs u, u_dot; outputs F, F_spring, F_damper, theta_M, folding_ratio, energy."""

    MODEL = "TMPSpringDamper"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._spring_cache_key: Optional[tuple] = None
        self._spring_cache: dict[str, float] = {}

    def _configure(self, values: dict[str, Any]) -> SpringDamperModel:
        return SpringDamperModel(jumper_from_parameters(values))

    def _compute(self, name: str) -> Any:
        jumper = self._checked_config().jumper
        if name in ("H0", "k_eq", "C"):
            return getattr(jumper, name)
        if name == "F_damper":
            return self._damper(jumper)
        spring = self._spring_outputs(jumper)
        if name == "F":
            return spring["F_spring"] + self._damper(jumper)
        return spring[name]

    def _spring_outputs(self, jumper: Jumper) -> dict[str, float]:
        """F_spring, theta_M, folding_ratio and energy at the current u (cached: a master reads them together)."""
        u = self._values["u"]
        key = (self._config_key, u)
        if self._spring_cache_key != key:
            problem = self._input_problem("u", u)
            if problem:
                raise OutOfRangeError(problem)
            design = jumper.design
            angle = theta_M(design, u)
            self._spring_cache = {
                "F_spring": float(force(design, u)),
                "theta_M": float(angle),
                "folding_ratio": float(folding_ratio(angle)),
                "energy": float(stored_energy(design, u)),
            }
            self._spring_cache_key = key
        return self._spring_cache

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
