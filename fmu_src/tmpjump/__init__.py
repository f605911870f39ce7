"""tmpjump: the TMP origami bellow of Sadeghi et al. as a nonlinear spring, and its jumping robot.

The model is defined once in MODEL.md; this package is its Python reference:

* :mod:`tmpjump.design` and :mod:`tmpjump.presets`: validated designs and experiments;
* :mod:`tmpjump.kinematics`, :mod:`tmpjump.crease`, :mod:`tmpjump.force`, :mod:`tmpjump.damping`:
  the physics, vectorised over the compression u;
* :mod:`tmpjump.dynamics` and :mod:`tmpjump.solver`: the jumper's equations of motion and the
  reference solver (scipy ``solve_ivp`` with events).

Everything is SI (m, kg, s, N, rad); see :mod:`tmpjump.units` for the conversions at the edge.
"""

from .design import Jumper, TMPDesign
from .dynamics import FLIGHT, GROUND, JumperSystem, LinearForceLaw, TMPForceLaw
from .errors import FoldLimitError, InvalidParameterError, OutOfRangeError, TMPJumpError
# The force *function* is not re-exported: it would shadow the module tmpjump.force.
from .force import equivalent_stiffness, force_parts, nonlinearity_ratio, stored_energy, tangent_stiffness
from .presets import PRESET_NAMES, preset_design, preset_jumper
from .solver import JumpResult, NoLiftoffError, Simulation, SolverOptions, release_jump, simulate

__version__ = "0.1.0"

__all__ = [
    "FLIGHT", "GROUND", "FoldLimitError", "InvalidParameterError", "JumpResult", "Jumper",
    "JumperSystem", "LinearForceLaw", "NoLiftoffError", "OutOfRangeError", "PRESET_NAMES",
    "Simulation", "SolverOptions", "TMPDesign", "TMPForceLaw", "TMPJumpError",
    "equivalent_stiffness", "force_parts", "nonlinearity_ratio", "preset_design",
    "preset_jumper", "release_jump", "simulate", "stored_energy", "tangent_stiffness",
]
