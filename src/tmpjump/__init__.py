"""tmpjump: the TMP origami bellow of Sadeghi et al. as a nonlinear spring, and its jumping robot.

The model is defined once in MODEL.md; this package is its Python reference:

* :mod:`tmpjump.model.design` and :mod:`tmpjump.model.presets`: validated designs and experiments;
* :mod:`tmpjump.model.kinematics`, :mod:`tmpjump.model.crease`, :mod:`tmpjump.model.bellow_force`, :mod:`tmpjump.model.damping`:
  the physics, vectorised over the compression u;
* :mod:`tmpjump.model.dynamics` and :mod:`tmpjump.simulation.solver`: the jumper's equations of motion and the
  reference solver (scipy ``solve_ivp`` with events).

Everything is SI (m, kg, s, N, rad); see :mod:`tmpjump.units` for the conversions at the edge.
"""

from tmpjump.model.design import TMPDesign
from tmpjump.model.jumper import Jumper
from tmpjump.model.dynamics import FLIGHT, GROUND, JumperSystem, LinearForceLaw, TMPForceLaw
from tmpjump.errors import FoldLimitError, InvalidParameterError, OutOfRangeError, TMPJumpError
# The force *function* is not re-exported: it would shadow the module tmpjump.model.bellow_force.
from tmpjump.model.bellow_force import equivalent_stiffness, force_parts, nonlinearity_ratio, stored_energy, tangent_stiffness
from tmpjump.model.presets import PRESET_NAMES, preset_design, preset_jumper
from tmpjump.simulation.solver import JumpResult, NoLiftoffError, Simulation, SolverOptions, release_jump, simulate

__version__ = "0.1.0"

__all__ = [
    "FLIGHT", "GROUND", "FoldLimitError", "InvalidParameterError", "JumpResult", "Jumper",
    "JumperSystem", "LinearForceLaw", "NoLiftoffError", "OutOfRangeError", "PRESET_NAMES",
    "Simulation", "SolverOptions", "TMPDesign", "TMPForceLaw", "TMPJumpError",
    "equivalent_stiffness", "force_parts", "nonlinearity_ratio", "preset_design",
    "preset_jumper", "release_jump", "simulate", "stored_energy", "tangent_stiffness",
]
