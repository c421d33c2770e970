"""The paper's genetic algorithm (GAOT's defaults, Table 1) over polynomial waypoints.

>>> import ocp, ga
>>> best = ga.optimize(ocp.Step.paper(), ocp.Robot.paper(), cost="energy", seed=0)
>>> best.energy, best.success, best.history.shape                    # doctest: +SKIP
>>> state, jerk = best.states_at([0.0, 0.4, 0.8])                    # (6, 3), (2, 3)
>>> samples = best.sample(2001)                                      # t, x, y, ..., zmp
>>> local = ga.refine(best)                                          # Ipopt from the GA's best
>>> peer = ga.optimize_cmaes(best.step, best.robot, evaluations=best.evaluations)  # CMA-ES

The engine, the operators and the fitness internals stay in their modules (``ga.engine``,
``ga.operators``, ``ga.fitness`` ...); only what a user calls is exported here.
"""

from .api import optimize
from .cmaes import optimize_cmaes
from .fitness import Fitness
from .gene_refinement import GeneRefinement, refine
from .genes import GENE_NAMES, GENE_UNITS, GeneBounds, polynomials
from .problem import Problem
from .quadrature import QuadratureRule
from .result import Result
from .schedule import Schedule
from .selection import NormalizedGeometric

__all__ = [
    "GENE_NAMES", "GENE_UNITS", "Fitness", "GeneBounds", "GeneRefinement", "NormalizedGeometric",
    "Problem", "QuadratureRule", "Result", "Schedule", "optimize", "optimize_cmaes", "polynomials",
    "refine",
]
