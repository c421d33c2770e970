"""The paper's genetic algorithm (GAOT's defaults, Table 1) over polynomial waypoints.

>>> import ocp, ga
>>> best = ga.optimize(ocp.Step.paper(), ocp.Robot.paper(), cost="energy", seed=0)
>>> best.energy, best.success, best.history.shape                    # doctest: +SKIP
>>> samples = best.sample(2001)                                      # t, x, y, ..., zmp
>>> local = ga.refine(best)                                          # Ipopt from the GA's best
"""

from .api import optimize
from .engine import HISTORY_COLUMNS, Run, run
from .fitness import COSTS, Fitness, FitnessValues, dense_constraints
from .genes import GENE_NAMES, GENE_UNITS, GeneBounds, Polynomials, polynomials
from .operators import (OPERATORS, Arithmetic, Boundary, Context, Heuristic, MultiNonUniform,
                        NonUniform, Simple, Uniform)
from .problem import Problem
from .quadrature import QuadratureRule
from .refine import Refinement, refine
from .result import Result
from .schedule import Application, Schedule
from .selection import NormalizedGeometric
from .termination import MaxGenerations

__all__ = [
    "COSTS", "GENE_NAMES", "GENE_UNITS", "HISTORY_COLUMNS", "OPERATORS",
    "Application", "Arithmetic", "Boundary", "Context", "Fitness", "FitnessValues", "GeneBounds",
    "Heuristic", "MaxGenerations", "MultiNonUniform", "NonUniform", "NormalizedGeometric",
    "Polynomials", "Problem", "QuadratureRule", "Refinement", "Result", "Run", "Schedule",
    "Simple", "Uniform", "dense_constraints", "optimize", "polynomials", "refine", "run",
]
