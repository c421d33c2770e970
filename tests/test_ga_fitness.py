"""The fitness quadrature against a fine reference, and the penalty."""

import ga
import casadi as ca
import numpy as np
import pytest

import ocp
from ga.fitness import Fitness, dense_constraints, evaluate_model
from ga.genes import GeneBounds, Polynomials, polynomials
from ga.quadrature import SWITCH_SLOTS, QuadratureRule, break_points, switches
from ocp.model import model

PAPER_RANGES = ga.GASettings.preset("paper").gene_ranges
"""The paper's ``[genes]``."""

STEP = ocp.Step.paper()
CONFIG = ocp.parameters.load_preset()["ga"]


def sample_genes(count, seed):
    bounds = GeneBounds.from_ranges(PAPER_RANGES, STEP)
    rng = np.random.default_rng(seed)
    genes = bounds.lower + rng.random((count, 8)) * (bounds.upper - bounds.lower)
    # plus a GA-like optimum (sinks slowly after a fast rise)
    best = np.array([0.25, 0.196, -0.0061, 1.4, 0.246, 0.0097, 1.176, 0.555])
    return np.vstack([genes, best])


def reference(genes, robot, exact, split=None, panels=12000):
    """Composite Gauss-Legendre, 3 points on ``panels`` equal panels (and cut at ``split``)."""
    out = []
    for i, g in enumerate(genes):
        poly = polynomials(g, STEP)
        edges = np.linspace(0, STEP.duration, panels + 1)
        if split is not None:
            edges = np.unique(np.r_[edges, split[i][~np.isnan(split[i])]].clip(0, STEP.duration))
        nodes, weights = np.polynomial.legendre.leggauss(3)
        width = np.diff(edges)[:, None]
        t = (edges[:-1, None] + width * (nodes + 1) / 2).ravel()
        w = (width * weights / 2).ravel()
        state, jerk = poly.states(t)
        values = evaluate_model(model(robot.friction, exact), state, jerk, robot,
                                ("energy_rate", "torque_change_rate"))
        out.append([np.sum(values["energy_rate"] * w), np.sum(values["torque_change_rate"] * w)])
    return np.array(out)


@pytest.mark.parametrize("friction", ["paper", "joint"])
def test_quadrature_matches_a_fine_reference_within_0_1_percent(friction):
    robot = ocp.Robot.paper(friction=friction)
    genes = sample_genes(6, seed=11)
    fitness = Fitness.from_config(STEP, robot, "energy", CONFIG)
    values = fitness(genes)
    ref = reference(genes, robot, False)
    assert np.max(np.abs(values.energy / ref[:, 0] - 1)) < 1e-3
    assert np.max(np.abs(values.torque_change / ref[:, 1] - 1)) < 1e-3
    # the grid is small: 7 intervals of 10 points for "paper"
    poly = polynomials(genes, STEP)
    t, w = fitness.grid(poly)
    assert np.allclose(w.sum(axis=1), STEP.duration)
    if friction == "paper":
        assert t.shape[1] == 70


def test_reference_has_converged():
    robot = ocp.Robot.paper()
    genes = sample_genes(1, seed=2)
    coarse, fine = reference(genes, robot, False, panels=6000), reference(genes, robot, False)
    assert np.allclose(coarse, fine, rtol=1e-7)


def test_exact_sign_energy_matches_a_reference_cut_at_the_switches():
    robot = ocp.Robot.paper()
    genes = sample_genes(4, seed=5)
    fitness = Fitness.from_config(STEP, robot, "energy", CONFIG, exact_sign=True)
    values = fitness(genes)
    times, _, _ = switches(polynomials(genes, STEP), "paper", fitness.rule)
    ref = reference(genes, robot, True, split=times, panels=2000)
    assert np.max(np.abs(values.energy / ref[:, 0] - 1)) < 1e-3
    # and against a reference that knows nothing of the switch times: a uniform grid fine
    # enough (h = 20 µs) that a jump of the integrand costs < 1e-4 of J
    blind = reference(genes, robot, True, panels=40000)
    assert np.max(np.abs(values.energy / blind[:, 0] - 1)) < 1e-3
    smooth = Fitness.from_config(STEP, robot, "energy", CONFIG)(genes)
    assert np.allclose(values.torque_change, smooth.torque_change)     # TC always smooth


def test_switches_are_where_the_model_friction_changes_sign():
    robot = ocp.Robot.paper()
    genes = sample_genes(8, seed=9)
    poly = polynomials(genes, STEP)
    times, rates, found = switches(poly, "paper", QuadratureRule.from_config(CONFIG))
    for i in range(len(genes)):
        for t_s in times[i][~np.isnan(times[i])]:
            if 1e-3 < t_s < STEP.duration - 1e-3:
                state, jerk = Polynomials(poly.x[i:i + 1], poly.y[i:i + 1], STEP.duration).states(
                    np.array([t_s - 1e-3, t_s + 1e-3]))
                force = model("paper", True).evaluate(state[0], jerk[0], robot)["friction_force"]
                assert force[0] * force[1] < 0


def test_break_points_are_the_same_for_the_grid_and_the_refinement_nlp():
    rule = QuadratureRule.from_config(CONFIG)
    genes = sample_genes(6, seed=3)
    times, rates, _ = switches(polynomials(genes, STEP), "joint", rule)
    numeric = np.array(break_points(list(times.T), list(rates.T), 1e-3, rule, STEP.duration))
    assert numeric.shape == (3 * SWITCH_SLOTS["joint"], len(genes))
    assert np.any(np.isnan(times)) and not np.any(np.isnan(numeric))  # spare slots filled
    slots = SWITCH_SLOTS["joint"]
    t, r, eps = ca.SX.sym("t", slots), ca.SX.sym("r", slots), ca.SX.sym("eps")
    for i in range(len(genes)):
        used = ~np.isnan(times[i])
        symbolic = break_points([t[k] if used[k] else None for k in range(slots)],
                                [r[k] if used[k] else None for k in range(slots)], eps, rule,
                                STEP.duration)
        value = ca.Function("breaks", [t, r, eps], [ca.vertcat(*symbolic)])(
            np.nan_to_num(times[i]), np.nan_to_num(rates[i], nan=1.0), 1e-3)
        assert np.array_equal(np.asarray(value).ravel(), numeric[:, i])


def test_penalty_is_zero_when_feasible_and_counts_violations():
    robot = ocp.Robot.paper()
    fitness = Fitness.from_config(STEP, robot, "energy", CONFIG)
    feasible = np.array([[0.25, 0.196, -0.0061, 1.4, 0.246, 0.0097, 1.176, 0.555]])
    values = fitness(feasible)
    assert values.penalty[0] == 0 and values.violation[0] < 0
    assert np.all(dense_constraints(feasible, STEP, robot, 4001) <= 0)
    assert values.cost[0] == values.energy[0]
    low = feasible.copy()
    low[0, [0, 3]] = 0.1, 0.6                                         # dips below y_min
    bad = fitness(low)
    assert bad.penalty[0] > 0 and bad.cost[0] == pytest.approx(bad.energy[0] + bad.penalty[0])
    assert dense_constraints(low, STEP, robot, 4001)[0, ocp.CONSTRAINTS.index("height")] > 0
    tc = Fitness.from_config(STEP, robot, "torque_change", CONFIG)(feasible)
    assert tc.cost[0] == tc.torque_change[0]


def test_fitness_is_the_same_in_any_batch():
    robot = ocp.Robot.paper()
    genes = sample_genes(9, seed=4)
    fitness = Fitness.from_config(STEP, robot, "energy", CONFIG)
    whole = fitness(genes)
    parts = [fitness(genes[:3]), fitness(genes[3:])]
    assert np.array_equal(whole.cost, np.concatenate([p.cost for p in parts]))
