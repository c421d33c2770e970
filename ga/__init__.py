"""The paper's genetic algorithm (GAOT's defaults, Table 1) over polynomial waypoints.

>>> import ocp, ga
>>> best = ga.optimize(ocp.Problem.paper(), seed=0)                 # GASettings.preset("paper")
>>> best.energy, best.success, best.history.shape                    # doctest: +SKIP
>>> state, jerk = best.states_at([0.0, 0.4, 0.8])                    # (6, 3), (2, 3)
>>> samples = best.sample(2001)                                      # t, x, y, ..., zmp
>>> local = ga.refine_genes(best, ga.GASettings.preset("paper"))     # Ipopt from the GA's best
>>> peer = ga.optimize_cmaes(best.problem, evaluations=best.evaluations)       # CMA-ES

The engine, the operators and the fitness internals stay in their modules (``ga.engine``,
``ga.operators``, ``ga.fitness`` ...); only what a user calls is exported here.
"""

from .api import optimize
from .cmaes import optimize_cmaes
from .gene_refinement import GeneRefinement, refine_genes
from .genes import GENE_NAMES, GENE_UNITS, GeneBounds
from .quadrature import QuadratureRule
from .result import Result
from .schedule import Schedule
from .selection import NormalizedGeometric
from .settings import GASettings, RefinementSettings

__all__ = [
    "GENE_NAMES", "GENE_UNITS", "GASettings", "GeneBounds", "GeneRefinement",
    "NormalizedGeometric", "QuadratureRule", "RefinementSettings", "Result", "Schedule", "optimize",
    "optimize_cmaes", "refine_genes",
]
"""The public names; the engine, operators, fitness and kernel are reached by their modules."""
