"""The finite-difference J_TC of the GA (docs/model.md §3): what it computes, how it converges,
what a friction jump adds, and where it is refused."""

import dataclasses

import numpy as np
import pytest

import compare
from compare.reproduction import run_both
from compare.settings import Study
import ga
import ocp
from ga.fitness import Fitness, evaluate_model
from ga.genes import GeneBounds, polynomials
from ga.quadrature import QuadratureRule
from ocp.model import model
from ga.quadrature import TORQUE_CHANGE_CELLS_MAX

PAPER_RANGES = ga.GASettings.preset("paper").gene_ranges
"""The paper's ``[genes]``."""


def rule_with(cells):
    base = ga.GASettings.preset("paper").quadrature
    return dataclasses.replace(base, torque_change_cells=cells)


def genes_of(count, seed, step):
    bounds = GeneBounds.from_ranges(PAPER_RANGES, step)
    rng = np.random.default_rng(seed)
    return bounds.lower + rng.random((count, 8)) * (bounds.upper - bounds.lower)


def sampled_difference(genes, step, robot, cells, exact_sign):
    """``½ Σ |Δτ|² / h`` from torques sampled by the model's mapped function in numpy."""
    poly = polynomials(genes, step)
    t = np.linspace(0.0, step.duration, cells + 1)
    state, jerk = poly.states(t)
    values = evaluate_model(model(robot.friction, exact_sign), state, jerk, robot,
                            ("ankle_torque", "prismatic_torque"))
    h = step.duration / cells
    return 0.5 * sum(np.sum(np.diff(values[name], axis=1) ** 2, axis=1)
                     for name in ("ankle_torque", "prismatic_torque")) / h


@pytest.mark.parametrize("exact_sign", [False, True])
def test_the_kernel_differences_the_models_torques(exact_sign):
    """The kernel's J_TC,h is the same sum over independently sampled torques (numpy)."""
    step, robot = ocp.Step.paper(), ocp.Robot.paper()
    genes = genes_of(6, 3, step)
    fitness = Fitness(step, robot, "torque_change", rule_with(40), 1000.0, exact_sign)
    kernel_value = fitness.evaluate(genes, compile_=False).torque_change
    np.testing.assert_allclose(kernel_value,
                               sampled_difference(genes, step, robot, 40, exact_sign),
                               rtol=1e-10)
    integral = Fitness(step, robot, "torque_change", rule_with(0), 1000.0, exact_sign)
    assert not np.allclose(integral.evaluate(genes, compile_=False).torque_change,
                           kernel_value, rtol=1e-3)     # the setting does change the row


def test_without_friction_the_difference_is_a_lower_bound_converging_at_second_order():
    """Smooth torques: J_TC,h is J_TC of the torques' linear interpolant, so J_TC,h <= J_TC
    (Cauchy-Schwarz on each cell), and its error falls like h² (a quarter per halving)."""
    step = ocp.Step.paper()
    robot = ocp.Robot.paper().replace(friction="none")
    genes = genes_of(3, 5, step)
    fine = np.linspace(0.0, step.duration, 40001)          # Simpson on the model's own rate
    state, jerk = polynomials(genes, step).states(fine)
    rate = evaluate_model(model("none", False), state, jerk, robot,
                          ("torque_change_rate",))["torque_change_rate"]
    weights = np.ones(fine.size)
    weights[1:-1:2], weights[2:-1:2] = 4.0, 2.0
    exact = rate @ weights * (fine[1] - fine[0]) / 3
    errors = [(sampled_difference(genes, step, robot, n, False) - exact) / exact
              for n in (50, 100, 200)]
    for error in errors:
        assert np.all(error < 0), errors
    for coarse, finer in zip(errors[:-1], errors[1:]):
        assert np.all((coarse / finer > 3.5) & (coarse / finer < 4.5)), errors
    # and the kernel computes that same sequence
    kernel = Fitness(step, robot, "torque_change", rule_with(100), 0.0).evaluate(
        genes, compile_=False).torque_change
    np.testing.assert_allclose(kernel, sampled_difference(genes, step, robot, 100, False),
                               rtol=1e-10)


def test_with_the_exact_sign_each_switch_adds_the_torque_jump_squared_over_2h():
    """``h J_TC,h → ½ (2 r F_c)² × switches`` as ``h → 0`` (the smooth part times h vanishes)."""
    step, robot = ocp.Step.paper(), ocp.Robot.paper()
    genes = genes_of(4, 11, step)
    poly = polynomials(genes, step)
    fine = np.linspace(0.0, step.duration, 20001)
    ydot = poly.states(fine)[0][:, 3]                        # "paper" friction: v = ẏ cos θ
    switches = np.sum(np.diff(np.sign(ydot), axis=1) != 0, axis=1)
    assert switches.max() >= 1
    cells = 4000
    h = step.duration / cells
    value = sampled_difference(genes, step, robot, cells, True) * h
    jump = 2 * robot.pinion_radius * robot.friction_force
    np.testing.assert_allclose(value, 0.5 * jump**2 * switches, rtol=0.02)


@pytest.mark.parametrize("cells", [1, -1, True, 1.5, TORQUE_CHANGE_CELLS_MAX + 1])
def test_bad_cell_counts_are_refused(cells):
    with pytest.raises(ValueError, match="torque_change_cells"):
        QuadratureRule(10, 6.0, 0.1, 64, cells)


@pytest.mark.usefixtures("interpreted_fitness")
def test_the_collocation_side_refuses_the_difference():
    settings = ga.GASettings.preset("paper", population=10, generations=2,
                                    quadrature=rule_with(2))
    result = ga.optimize(ocp.Problem.paper(cost="torque_change"), settings, seed=0)
    assert result.torque_change_cells == 2
    with pytest.raises(ValueError, match="torque_change_cells = 2 .*refine_genes"):
        ga.refine_genes(result, settings)
    with pytest.raises(ValueError, match="start = .*torque_change_cells = 2.*refine_genes"):
        ga.refine_genes(result, ga.GASettings.preset("paper"))   # the integral: the run refuses
    with pytest.raises(ValueError, match="ga_result = .*torque_change_cells = 2"):
        compare.crossvalidate(Study.preset("paper"), "torque_change", ga_result=result)
    study = Study.preset("paper").replace(ga=settings)
    with pytest.raises(ValueError, match="torque_change_cells = 2 .*compare.reproduce"):
        compare.reproduce(study, with_sensitivity=False, with_crossval=False)
    with pytest.raises(ValueError, match="torque_change_cells = 2 .*compare.crossvalidate"):
        compare.crossvalidate(study)
    with pytest.raises(ValueError, match="torque_change_cells = 2 .*compare.sensitivity"):
        compare.sensitivity(study)
    with pytest.raises(ValueError, match="torque_change_cells = 2 .*run_both"):
        run_both(study)


def test_a_preset_names_a_bad_cell_count():
    from ga.settings import GA_KEYS
    from ocp.parameters import check_table
    for bad in (1, 2.5, True, TORQUE_CHANGE_CELLS_MAX + 1):
        with pytest.raises(ValueError, match=r"\[ga\] torque_change_cells of preset 'mine' = "):
            check_table("ga", {"torque_change_cells": bad}, GA_KEYS, "mine")
