"""Parameters, the symbolic model and the direct-collocation solver of the prismatic biped.

>>> import ocp
>>> sol = ocp.solve(ocp.Step.paper(), ocp.Robot.paper(), cost="energy")
>>> sol.success, sol.energy                                   # doctest: +SKIP
>>> samples = sol.sample(2001)                                # t, x, y, ..., zmp

Layers: ``ga`` builds on the bottom of ``ocp`` only (parameters, model, solution, ipopt) and never
imports the collocation, the solver, the accuracy tools or the simulator; ``tests/test_layers.py``
reads the imports and keeps it so.
"""

from . import accuracy, collocation, constant_torque, simulation, solver, trajectory
from .accuracy import (ErrorEstimate, MeshRefinement, constraint_violation, estimate_error,
                       independent_quadrature, refine)
from .constant_torque import ConstantTorqueWalk, constant_torque_walk
from .collocation import (SCHEMES, Collocation, Transcription, collocation_coefficients,
                          transcription)
from .model import CONSTRAINTS, JERK, OUTPUTS, STATE, Model, for_robot, imposed_constraints, model
from .parameters import COSTS, FRICTION_MODELS, ROBOT_PARAMETERS, Robot, Step, load_preset
from .simulation import INTEGRATORS, Gains, Simulation, simulate
from .solution import SAMPLE_FIELDS, SAMPLE_UNITS, Solution, SolveError, Stage, sample_trajectory
from .solver import default_continuation, solve
from .trajectory import Trajectory

__all__ = [
    "CONSTRAINTS", "COSTS", "ConstantTorqueWalk", "constant_torque_walk", "FRICTION_MODELS",
    "INTEGRATORS", "JERK", "OUTPUTS", "ROBOT_PARAMETERS", "SAMPLE_FIELDS", "SAMPLE_UNITS",
    "SCHEMES", "STATE", "Collocation", "ErrorEstimate", "Gains", "MeshRefinement", "Model",
    "Robot", "Simulation", "Solution", "SolveError", "Stage", "Step", "Trajectory",
    "Transcription", "collocation_coefficients", "constraint_violation", "default_continuation",
    "estimate_error", "for_robot", "imposed_constraints", "independent_quadrature", "load_preset",
    "model", "refine", "sample_trajectory", "simulate", "solve", "transcription",
]
"""The public names; the submodules (``ocp.solver``, ``ocp.collocation`` ...) are reached by
their module names, not listed here."""
