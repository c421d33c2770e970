"""Parameters, the symbolic model and the direct-collocation solver of the prismatic biped.

>>> import ocp
>>> sol = ocp.solve(ocp.Step.paper(), ocp.Robot.paper(), cost="energy")
>>> sol.success, sol.energy                                   # doctest: +SKIP
>>> samples = sol.sample(2001)                                # t, x, y, ..., zmp
"""

from .collocation import SCHEMES, Collocation, Transcription, collocation_coefficients, transcription
from .model import CONSTRAINTS, JERK, OUTPUTS, STATE, Model, for_robot, model
from .parameters import COSTS, FRICTION_MODELS, ROBOT_PARAMETERS, Robot, Step, load_preset
from .solution import SAMPLE_FIELDS, SAMPLE_UNITS, Solution, SolveError, Stage, sample_trajectory
from .accuracy import ErrorEstimate, Refinement, constraint_violation, estimate_error, refine
from .simulate import INTEGRATORS, Gains, Simulation, simulate
from .solve import default_continuation, solve

__all__ = [
    "CONSTRAINTS", "COSTS", "FRICTION_MODELS", "INTEGRATORS", "JERK", "OUTPUTS",
    "ROBOT_PARAMETERS", "SAMPLE_FIELDS", "SAMPLE_UNITS", "SCHEMES", "STATE",
    "Collocation", "ErrorEstimate", "Gains", "Model", "Refinement", "Robot", "Simulation",
    "Solution", "SolveError", "Stage", "Step", "Transcription",
    "collocation_coefficients", "constraint_violation", "default_continuation", "estimate_error",
    "for_robot", "load_preset", "model", "refine", "sample_trajectory", "simulate", "solve",
    "transcription",
]
