"""Parameters, the symbolic model and the direct-collocation solver of the prismatic biped.

>>> import ocp
>>> problem = ocp.Problem.paper(cost="energy")                 # data/paper.toml
>>> sol = ocp.solve(problem, ocp.DirectCollocation(intervals=40))
>>> sol.success, sol.energy                                   # doctest: +SKIP
>>> samples = sol.sample(2001)                                # t, x, y, ..., zmp

Layers: ``ga`` builds on the bottom of ``ocp`` only (parameters, problem, model, solution, ipopt)
and never imports the collocation, the solver, the accuracy tools or the simulator;
``tests/test_layers.py`` reads the imports and keeps it so. Everything else is reached by its
module (``ocp.model``, ``ocp.collocation``, ``ocp.accuracy``, ``ocp.parameters`` ...).
"""

from . import (accuracy, collocation, constant_torque, integrals, model, parameters, simulation,
               solver)
from .accuracy import refine_mesh
from .constant_torque import ConstantTorqueWalk, constant_torque_walk
from .method import DirectCollocation
from .model import CONSTRAINTS, OUTPUTS, STATE
from .parameters import COSTS, FRICTION_MODELS, FRICTION_SIGNS, Robot, Step
from .problem import FrictionSign, Problem
from .simulation import Gains, Simulation, simulate
from .solution import SAMPLE_FIELDS, SAMPLE_UNITS, Solution, SolveError
from .solver import solve
from .terms import Integrand, PathConstraint
from .trajectory import Trajectory

__all__ = [
    "CONSTRAINTS", "COSTS", "FRICTION_MODELS", "FRICTION_SIGNS", "OUTPUTS", "SAMPLE_FIELDS",
    "SAMPLE_UNITS", "STATE", "ConstantTorqueWalk", "DirectCollocation", "FrictionSign", "Gains",
    "Integrand", "PathConstraint", "Problem", "Robot", "Simulation", "Solution", "SolveError", "Step", "Trajectory",
    "constant_torque_walk", "refine_mesh", "simulate", "solve",
]
"""The public names; the submodules are reached by their module names, not listed here."""
