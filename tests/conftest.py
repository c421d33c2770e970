"""Shared fixtures: the paper's preset and solves reused across tests."""


import numpy as np
import pytest

import ocp


@pytest.fixture(scope="session")
def robot() -> ocp.Robot:
    return ocp.Robot.paper()


@pytest.fixture(scope="session")
def step() -> ocp.Step:
    return ocp.Step.paper()


@pytest.fixture(scope="session")
def paper_solutions(step, robot) -> dict[str, ocp.Solution]:
    """The three solves of the paper's step the issue names, on the default mesh."""
    return {
        "energy": ocp.solve(step, robot, cost="energy"),
        "torque_change": ocp.solve(step, robot, cost="torque_change"),
        "height_100mm": ocp.solve(step, robot, cost="energy", height=0.100),
    }


def independent_energy(solution, n: int = 20001) -> float:
    """½ ∫ (τ² + τ_f²) dt by the trapezoidal rule on dense samples of the solution."""
    samples = solution.sample(n)
    rate = 0.5 * (samples["ankle_torque"] ** 2 + samples["prismatic_torque"] ** 2)
    return float(np.trapezoid(rate, samples["t"]))
