"""Shared fixtures: the paper's preset and solves reused across tests."""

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
