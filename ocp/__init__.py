"""Parameters, the symbolic model and the direct-collocation solver of the prismatic biped.

>>> import ocp
>>> sol = ocp.solve(ocp.Step.paper(), ocp.Robot.paper(), cost="energy")
>>> sol.success, sol.energy                                   # doctest: +SKIP
>>> samples = sol.sample(2001)                                # t, x, y, ..., zmp

The bottom layer (parameters, model, solution) is imported at once; the collocation, the solver,
the accuracy tools and the simulator load on first use, so that ``ga`` (which needs only the
model) never imports the collocation.
"""

from importlib import import_module

from .model import CONSTRAINTS, JERK, OUTPUTS, STATE, Model, for_robot, model
from .parameters import COSTS, FRICTION_MODELS, ROBOT_PARAMETERS, Robot, Step, load_preset
from .solution import SAMPLE_FIELDS, SAMPLE_UNITS, Solution, SolveError, Stage, sample_trajectory

_LAZY = {
    "collocation": ("SCHEMES", "Collocation", "Transcription", "collocation_coefficients",
                    "transcription"),
    "solver": ("default_continuation", "solve"),
    "accuracy": ("ErrorEstimate", "Refinement", "constraint_violation", "estimate_error",
                 "refine"),
    "simulation": ("INTEGRATORS", "Gains", "Simulation", "simulate"),
}
_HOME = {name: module for module, names in _LAZY.items() for name in names}


def __getattr__(name: str):
    """Load the upper layers of ``ocp`` on first use (PEP 562)."""
    if name in _HOME:
        value = getattr(import_module(f".{_HOME[name]}", __name__), name)
        globals()[name] = value
        return value
    if name in _LAZY:  # the submodule itself, e.g. ocp.accuracy.IPOPT_TOLERANCE
        return import_module(f".{name}", __name__)
    raise AttributeError(f"module 'ocp' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOME) | set(_LAZY))


__all__ = [
    "CONSTRAINTS", "COSTS", "FRICTION_MODELS", "JERK", "OUTPUTS", "ROBOT_PARAMETERS",
    "SAMPLE_FIELDS", "SAMPLE_UNITS", "STATE", "Model", "Robot", "Solution", "SolveError", "Stage",
    "Step", "for_robot", "load_preset", "model", "sample_trajectory", *_HOME,
]
