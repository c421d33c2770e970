"""The GA's fitness and ga.refine_genes see the consistent problem's ground-force margin.

A gene vector of the consistent gene box whose least normal force is 0.77 m g: feasible for the
consistent robot (δ = 0.1) and, with δ = 0.85, in violation of the force margin alone: every
other constraint is independent of δ.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import ga
import ocp
from ga.fitness import Fitness, dense_constraints
from ocp.model import CONSTRAINTS

GENES = np.array([0.13113924, 0.12829248, -0.02718685, 0.82513467, 0.24726215, 0.01651423,
                  1.05457432, 0.56303428])
"""y0, ẋ0, x1, k1, t1, x2, k2, t2 [SI]; found by a random search of the consistent box."""

CONTACT = CONSTRAINTS.index("contact")


@pytest.fixture(scope="module")
def problem():
    step, robot = ocp.Step.preset("consistent"), ocp.Robot.consistent()
    return step, robot, robot.replace(contact_margin=0.85)


def test_only_the_force_margin_breaks(problem):
    step, robot, strict = problem
    loose = dense_constraints(GENES, step, robot, 4001, periodic_vertical_velocity=True)[0]
    tight = dense_constraints(GENES, step, strict, 4001, periodic_vertical_velocity=True)[0]
    assert np.all(loose < 0)
    assert tight[CONTACT] > 0.5                                   # m/s²: 0.775 below 0.85 g
    np.testing.assert_array_equal(np.delete(tight, CONTACT), np.delete(loose, CONTACT))
    least_normal = (robot.contact_margin * robot.gravity - loose[CONTACT]) / robot.gravity
    assert least_normal == pytest.approx(0.771, abs=1e-3)


def test_the_fitness_penalizes_the_broken_margin_only(problem):
    step, robot, strict = problem
    config = ocp.parameters.load_preset("consistent")["ga"]
    values = {}
    for name, which in (("loose", robot), ("strict", strict)):
        fitness = Fitness.from_config(step, which, "energy", config, exact_sign=True,
                                      periodic_vertical_velocity=True)
        values[name] = fitness(GENES[None, :])
    assert values["loose"].penalty[0] == 0.0
    assert values["strict"].penalty[0] > 0.0
    assert values["strict"].violation[0] > 0.5
    assert values["strict"].energy[0] == values["loose"].energy[0]       # same walk, same J
    assert values["strict"].cost[0] == pytest.approx(values["strict"].energy[0]
                                                     + values["strict"].penalty[0])


@pytest.mark.slow
def test_ga_refine_reports_the_broken_margin(problem):
    step, robot, strict = problem
    reports = {}
    for name, which in (("loose", robot), ("strict", strict)):
        settings = ga.GASettings.preset("consistent", population=4, generations=1)
        run = ga.optimize(ocp.Problem.preset("consistent", robot=which, step=step, cost="energy"), settings, seed=0)
        start = dataclasses.replace(run, genes=GENES.copy())
        reports[name] = ga.refine_genes(start, settings, ipopt_options={"max_iter": 0})
    assert reports["loose"].constraint_max[CONTACT] < 0
    assert reports["strict"].constraint_max[CONTACT] == pytest.approx(
        dense_constraints(GENES, step, strict, 4001, periodic_vertical_velocity=True)[0, CONTACT],
        abs=0.05)
    assert reports["strict"].constraint_max[CONTACT] > 0.5           # the margin, seen by it
