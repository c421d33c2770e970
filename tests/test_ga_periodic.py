"""The GA on the consistent problem: the quartic ``y`` with ``ẏ(0) = ẏ(T)``, its switch slots,
the ``[problem]`` defaults of ``ga.optimize``, the ground-force margin in the fitness, ``ga.refine_genes``
and the HDF5 field (docs/model.md §4, §9)."""

import math

import h5py
import numpy as np
import pytest

import compare
import ga
import ocp
from compare import store

from ga.fitness import dense_constraints, evaluate_model
from ga.genes import GeneBounds, interpolation_conditions, polynomials
from ga.phase_refinement import DETECT_SAMPLES, merged, phase_energy, phases
from ga.quadrature import SWITCH_SLOTS, QuadratureRule, switch_slots, switches
from ocp.model import model

PAPER_RANGES = ga.GASettings.preset("paper").gene_ranges
"""The paper's ``[genes]``."""

STEP = ocp.Step.paper()
CONFIG = ocp.parameters.load_preset()["ga"]
CONTACT = ocp.CONSTRAINTS.index("contact")
CONSISTENT_GA = ga.GASettings.preset("consistent", population=20, generations=5)
"""The settings of the consistent GA run (:func:`consistent_result`) and of its refinement."""


def random_genes(count, seed):
    bounds = GeneBounds.from_ranges(PAPER_RANGES, STEP)
    rng = np.random.default_rng(seed)
    return bounds.lower + rng.random((count, 8)) * (bounds.upper - bounds.lower)


def velocity_jump(poly):
    """``ẏ(0) − ẏ(T)`` of each individual [m/s]."""
    ends, _ = poly.states(np.array([0.0, STEP.duration]))
    return ends[:, 3, 0] - ends[:, 3, 1]


@pytest.fixture(scope="module")
def consistent_result():
    """A short GA run on the consistent problem, every option from its preset."""
    return ga.optimize(ocp.Problem.preset("consistent", robot=ocp.Robot.consistent(), step=ocp.Step.preset("consistent")), CONSISTENT_GA, seed=0)


def test_the_quartic_meets_all_five_conditions():
    genes = random_genes(500, seed=1)
    poly = polynomials(genes, STEP, periodic_vertical_velocity=True)
    assert poly.y.shape == (500, 5) and poly.y_degree == 4
    ends, _ = poly.states(np.array([0.0, STEP.duration]))
    assert np.max(np.abs(ends[:, 1] - genes[:, [0]])) < 1e-12                  # y(0) = y(T) = y0
    waypoints, _ = poly.states(genes[:, [4, 7]])
    assert np.max(np.abs(waypoints[:, 1] - genes[:, [0]] * genes[:, [3, 6]])) < 1e-12
    assert np.max(np.abs(velocity_jump(poly))) < 1e-12                         # ẏ(0) = ẏ(T)
    # the cubic of the same genes does jump, so the fifth condition is what changed
    assert np.min(np.abs(velocity_jump(polynomials(genes, STEP)))) > 1e-6
    # and the rows are the conditions: rows @ coefficients = values
    _, _, rows, values = interpolation_conditions(tuple(genes.T), STEP, True)
    matrix = np.stack([np.stack(np.broadcast_arrays(*row), axis=-1) for row in rows], axis=1)
    assert len(rows) == 5 and np.allclose(np.einsum("pij,pj->pi", matrix, poly.y),
                                          np.stack(np.broadcast_arrays(*values), axis=-1),
                                          rtol=0, atol=1e-12)


def test_x_is_the_same_and_the_cubic_is_unchanged():
    genes = random_genes(50, seed=2)
    cubic, quartic = polynomials(genes, STEP), polynomials(genes, STEP, True)
    assert np.array_equal(cubic.x, quartic.x)
    default = polynomials(genes, STEP, periodic_vertical_velocity=False)
    assert np.array_equal(cubic.y, default.y) and cubic.y.shape == (50, 4)
    assert len(interpolation_conditions(tuple(genes.T), STEP)[2]) == 4
    with pytest.raises(ValueError, match="periodic_vertical_velocity = 1 is not allowed"):
        polynomials(genes, STEP, 1)


def test_the_quartic_is_the_cubic_plus_the_correction_of_the_docs():
    # docs/model.md §4: quartic = cubic + c s (s - s1)(s - s2)(s - 1)
    genes = random_genes(20, seed=3)
    cubic, quartic = polynomials(genes, STEP), polynomials(genes, STEP, True)
    s1, s2 = genes[:, 4] / STEP.duration, genes[:, 7] / STEP.duration
    slope = np.polynomial.polynomial.polyder(cubic.y, axis=1)
    c = (slope[:, 0] - slope.sum(axis=1)) / (s1 * s2 + (1 - s1) * (1 - s2))
    s = np.linspace(0, 1, 11)
    correction = c[:, None] * s * (s - s1[:, None]) * (s - s2[:, None]) * (s - 1)
    values = np.polynomial.polynomial.polyval(s, quartic.y.T, tensor=True)
    expected = np.polynomial.polynomial.polyval(s, cubic.y.T, tensor=True) + correction
    assert np.allclose(values, expected, rtol=0, atol=1e-13)


def test_constant_height_stays_constant_with_the_quartic():
    genes = random_genes(10, seed=4)
    genes[:, 3] = genes[:, 6] = 1.0
    poly = polynomials(genes, STEP, True)
    state, jerk = poly.states(np.linspace(0, STEP.duration, 101))
    assert np.max(np.abs(state[:, 1] - genes[:, [0]])) < 1e-14
    assert np.max(np.abs(state[:, [3, 5]])) < 1e-12 and np.max(np.abs(jerk[:, 1])) < 1e-11
    result = ga.optimize(ocp.Problem(ocp.Robot.paper(), STEP, "energy", 0.125, periodic_vertical_velocity=True), ga.GASettings.preset('paper', population=20, generations=5), seed=1)
    assert result.periodic_vertical_velocity and np.allclose(result.sample(501)["y"], 0.125)


def test_switch_slots_follow_the_degree_of_y():
    assert switch_slots("paper", 3) == SWITCH_SLOTS["paper"] == 2
    assert switch_slots("paper", 4) == 3
    assert switch_slots("joint", 3) == switch_slots("joint", 4) == 4
    assert switch_slots("none", 4) == 0
    with pytest.raises(ValueError, match=r"y_degree = 5 is not allowed: use one of \(3, 4\)"):
        switch_slots("paper", 5)
    rule = QuadratureRule.from_config(CONFIG)
    genes = random_genes(200, seed=5)
    times, _, found = switches(polynomials(genes, STEP, True), "paper", rule)
    assert times.shape == (200, 3)
    inside = np.sum((times >= 0) & (times <= STEP.duration), axis=1)
    assert np.all(inside == 2)                 # ẏ(0) = ẏ(T), ∫ ẏ = 0: two sign changes in [0, T]
    assert np.any(found == 3)                  # the third slot catches one in the margins
    fitness = ga.fitness.Fitness.from_config(STEP, ocp.Robot.paper(), "energy", CONFIG,
                                     periodic_vertical_velocity=True)
    t, w = fitness.grid(polynomials(genes, STEP, True))
    assert t.shape[1] == (1 + 3 * 3) * rule.points and np.allclose(w.sum(axis=1), STEP.duration)


@pytest.mark.parametrize("friction", ["paper", "joint"])
def test_quadrature_of_the_quartic_matches_a_fine_reference(friction):
    robot = ocp.Robot.paper(friction=friction)
    genes = random_genes(5, seed=6)
    values = ga.fitness.Fitness.from_config(STEP, robot, "energy", CONFIG,
                                    periodic_vertical_velocity=True)(genes)
    poly = polynomials(genes, STEP, True)
    times, _, _ = switches(poly, friction, QuadratureRule.from_config(CONFIG))
    nodes, weights = np.polynomial.legendre.leggauss(5)
    for i in range(len(genes)):
        # 12,000 panels, cut at the switches and 2 µs wide within 2 ms of them (the J_TC spike)
        switch = times[i][~np.isnan(times[i])]
        edges = np.unique(np.clip(np.concatenate(
            [np.linspace(0, STEP.duration, 12001), switch,
             *(t_s + np.linspace(-2e-3, 2e-3, 2001) for t_s in switch)]), 0, STEP.duration))
        width = np.diff(edges)[:, None]
        t = (edges[:-1, None] + width * (nodes + 1) / 2).ravel()
        w = (width * weights / 2).ravel()
        one = ga.genes.Polynomials(poly.x[i:i + 1], poly.y[i:i + 1], STEP.duration)
        rates = evaluate_model(model(friction, False), *one.states(t), robot,
                               ("energy_rate", "torque_change_rate"))
        assert values.energy[i] == pytest.approx(np.sum(rates["energy_rate"] * w), rel=1e-6)
        assert values.torque_change[i] == pytest.approx(
            np.sum(rates["torque_change_rate"] * w), rel=1e-4)


def test_the_consistent_ga_meets_the_continuity(consistent_result):
    result = consistent_result
    assert result.periodic_vertical_velocity is True and result.preset == "consistent"
    assert result.polynomials().y.shape == (1, 5)
    state, _ = result.states_at([0.0, STEP.duration])
    assert abs(state[3, 0] - state[3, 1]) < 1e-12
    samples = result.sample(2001)
    assert abs(samples["yd"][0] - samples["yd"][-1]) < 1e-12
    # the dense check of success is the quartic's too
    checked = dense_constraints(result.genes, STEP, result.robot, 4001, True)[0]
    assert np.array_equal(result.constraint_max, checked)
    assert not np.array_equal(checked, dense_constraints(result.genes, STEP, result.robot, 4001)[0])
    # the fitness it reports is the quartic's, not the cubic's
    fitness = ga.fitness.Fitness.from_config(result.step, result.robot, "energy", CONFIG,
                                     exact_sign=result.exact_sign,
                                     periodic_vertical_velocity=True)
    assert fitness(result.genes).energy[0] == result.energy
    cubic = ga.fitness.Fitness.from_config(result.step, result.robot, "energy", CONFIG,
                                   exact_sign=result.exact_sign)
    assert cubic(result.genes).energy[0] != result.energy
    # the paper's preset keeps the cubic, whose ẏ jumps
    paper = ga.optimize(ocp.Problem(ocp.Robot.paper(), STEP), ga.GASettings.preset('paper', population=20, generations=5), seed=0)
    assert paper.periodic_vertical_velocity is False and paper.polynomials().y.shape == (1, 4)
    jump = paper.states_at([0.0, STEP.duration])[0][3]
    assert abs(jump[0] - jump[1]) > 1e-3


def test_the_cubic_ga_is_the_default_run_bit_for_bit():
    """``periodic_vertical_velocity=False`` and the default are one run (the cubic ``y``)."""
    settings = ga.GASettings.preset("paper", generations=12)
    runs = [ga.optimize(problem, settings, seed=0) for problem in (
        ocp.Problem(ocp.Robot.paper(), STEP), ocp.Problem(ocp.Robot.paper(), STEP,
                                                          periodic_vertical_velocity=False))]
    assert np.array_equal(runs[0].population, runs[1].population)
    assert runs[0].energy == runs[1].energy and np.array_equal(runs[0].genes, runs[1].genes)
    assert runs[0].polynomials().y.shape == (1, 4)
    for result in runs:
        assert not result.periodic_vertical_velocity and not result.exact_sign


# A y dip at the end of the step: ÿ + g falls to 0.087 g (>= 0, below the margin 0.1 g), and the
# ZMP, leg length and height hold with room (found by sampling quartics; see the test below).
DIP = np.array([0.2114, 0.2366, -0.01722, 0.7411, 0.08352, 0.00732, 1.1746, 0.6567])


def test_the_fitness_penalizes_a_walk_that_breaks_only_the_force_margin():
    """The consistent robot's torque limits are lifted here: with 1.2 N m and F_c = 12 N the leg
    can accelerate the mass upward by only ~0.47 m/s² while it extends, and no quartic of the
    gene box we sampled (131,676 of them) came near the margin without also breaking a torque
    limit, the ZMP or the height. So the two robots differ in the margin (and the friction
    argument, which no row left depends on) only."""
    margin = ocp.Robot.consistent(ankle_torque_max=math.inf, prismatic_torque_max=math.inf)
    paper = ocp.Robot.paper()
    assert margin.contact_margin == 0.1 and paper.contact_margin == 0.0
    genes = DIP[None, :]
    strict, loose = (dense_constraints(genes, STEP, robot, 4001, True)[0]
                     for robot in (margin, paper))
    others = [i for i in range(len(ocp.CONSTRAINTS)) if i != CONTACT]
    assert np.all(strict[others] < -1e-3) and np.array_equal(strict[others], loose[others])
    g = paper.gravity
    assert 0 < strict[CONTACT] < 0.1 * g                    # ÿ + g below 0.1 g somewhere ...
    assert strict[CONTACT] - loose[CONTACT] == pytest.approx(0.1 * g, rel=1e-12)
    assert loose[CONTACT] < 0                               # ... but never below 0
    fitness = ga.fitness.Fitness.from_config(STEP, margin, "energy", CONFIG,
                                     periodic_vertical_velocity=True)
    values = fitness(genes)
    assert values.penalty[0] > 0 and values.cost[0] == values.energy[0] + values.penalty[0]
    # the penalty is the contact row's alone: ½ c × the time it is violated on the grid
    t, w = fitness.grid(polynomials(genes, STEP, True))
    state, jerk = polynomials(genes, STEP, True).states(t)
    rows = evaluate_model(model("joint", False), state, jerk, margin, ("constraints",))
    rows = rows["constraints"][0]
    assert np.all(rows[others] <= 0)
    assert values.penalty[0] == pytest.approx(
        0.5 * fitness.penalty * np.sum(w[0] * (rows[CONTACT] > 0)), rel=1e-12)
    same = ga.fitness.Fitness.from_config(STEP, paper, "energy", CONFIG,
                                  periodic_vertical_velocity=True)(genes)
    assert same.penalty[0] == 0 and same.violation[0] < 0


def _check_refinement(start, local):
    assert local.periodic_vertical_velocity is True and local.exact_sign is start.exact_sign
    if start.exact_sign:   # the exact-friction problem's J (the phase's sign in the creep)
        assert local.start_objective == pytest.approx(start.energy, rel=1e-3)
    else:
        assert local.start_objective == start.energy             # the quartic's J, same fitness
    assert local.objective < local.start_objective
    assert abs(velocity_jump(polynomials(local.genes, STEP, True))[0]) < 1e-12
    tolerance = float(CONFIG["refine_tolerance"])
    assert np.all(local.constraint_max <= tolerance)
    assert np.all(dense_constraints(local.genes, STEP, start.robot, 4001, True) <= tolerance)
    assert start.bounds.contains(local.genes)


@pytest.fixture(scope="module")
def consistent_refinement(consistent_result):
    return ga.refine_genes(consistent_result, CONSISTENT_GA)


@pytest.mark.slow
def test_refining_a_consistent_result_keeps_the_quartic(consistent_result, consistent_refinement):
    """The exact-sign J_CE over friction phases (ga/phase_refinement.py) converges, verified."""
    local = consistent_refinement
    _check_refinement(consistent_result, local)
    assert local.status == "Solve_Succeeded" and local.success
    assert local.objective < 0.5 * consistent_result.energy           # 0.322 -> 0.130


def _signed_quadrature(genes, step, robot, switch_times, signs, intervals=40, points=20,
                       periodic=True):
    """``J_CE`` with a fixed sign per phase, by Gauss-Legendre on many sub-intervals."""
    poly = polynomials(genes, step, periodic)
    ends = np.concatenate([[0.0], switch_times, [step.duration]])
    nodes, weights = np.polynomial.legendre.leggauss(points)
    signed = model(robot.friction, False)
    total = 0.0
    for left, right, sign in zip(ends[:-1], ends[1:], signs):
        edges = np.linspace(left, right, intervals + 1)
        width = np.diff(edges)[:, None]
        t = (edges[:-1, None] + width * (nodes + 1) / 2).ravel()
        w = (width * weights / 2).ravel()
        state, jerk = poly.states(t)
        rate = signed.signed_mapped(t.size)(state[0], jerk[0], robot.vector(),
                                            np.full((1, t.size), float(sign)))
        total += float(np.asarray(rate[list(signed.signed_point.name_out()).index(
            "energy_rate")]).ravel() @ w)
    return total


@pytest.mark.slow
def test_the_phase_nlp_objective_is_an_independent_quadrature_on_its_own_phases(
        consistent_result, consistent_refinement):
    local, start = consistent_refinement, consistent_result
    poly = polynomials(local.genes, start.step, True)
    switch_times, signs = phases(poly, start.robot, DETECT_SAMPLES)
    reference = _signed_quadrature(local.genes, start.step, start.robot, switch_times, signs)
    assert local.nlp_objective == pytest.approx(reference, rel=1e-8)
    assert local.objective == pytest.approx(reference, rel=1e-10)         # phase_energy
    assert local.objective == phase_energy(local.genes, start.step, start.robot, True)[0]
    assert local.energy == local.objective
    # the GA's sgn fitness of the same genes also takes the creep's dips (docs/model.md §12)
    sgn = ga.fitness.Fitness.from_config(start.step, start.robot, "energy",
                                 ocp.parameters.load_preset("consistent")["ga"], exact_sign=True,
                                 periodic_vertical_velocity=True)
    assert local.fitness_objective == sgn(local.genes).energy[0]


@pytest.mark.slow
def test_the_exact_refinement_keeps_the_motor_limits_with_the_exact_sign(consistent_result,
                                                                          consistent_refinement):
    local, robot = consistent_refinement, consistent_result.robot
    exact = dense_constraints(local.genes, STEP, robot, 20001, True, exact_sign=True)[0]
    assert np.all(exact <= float(CONFIG["refine_tolerance"]))
    assert np.array_equal(local.constraint_max,
                          dense_constraints(local.genes, STEP, robot, int(CONFIG["dense_check"]),
                                            True, exact_sign=True)[0])


@pytest.mark.slow
def test_an_exact_refinement_minimizes_the_cost_asked_for_not_the_starts():
    """A minimum-TC start refined for J_CE: the phase NLP minimizes J_CE (its own value is
    the reported J_CE), not the start's J_TC."""
    settings = ga.GASettings.preset('paper', population=10, generations=3)
    start = ga.optimize(ocp.Problem(ocp.Robot.paper(), STEP, "torque_change", friction_sign="exact"), settings, seed=0)
    local = ga.refine_genes(start, settings, cost="energy")
    assert local.cost == "energy" and local.exact_sign
    assert local.nlp_objective == pytest.approx(local.objective, rel=1e-6)
    assert local.objective < local.start_objective


def test_a_walk_at_rest_has_no_friction_phase():
    """The paper's friction argument at a constant height: ẏ ≡ 0, so sgn(v) = 0 throughout,
    one phase of sign 0, and the phase NLP's J is the exact model's (no F_c in it)."""
    settings = ga.GASettings.preset('paper', population=10, generations=3)
    start = ga.optimize(ocp.Problem(ocp.Robot.paper(), STEP, "energy", 0.1, friction_sign="exact"), settings, seed=0)
    assert phases(polynomials(start.genes, STEP), start.robot, DETECT_SAMPLES)[1] == (0,)
    local = ga.refine_genes(start, settings)
    assert local.success and local.nlp_objective == pytest.approx(local.objective, rel=1e-6)
    sgn = ga.fitness.Fitness.from_config(STEP, start.robot, "energy", CONFIG, exact_sign=True)
    assert local.objective == pytest.approx(sgn(local.genes).energy[0], rel=1e-6)


def test_merged_drops_switches_at_the_ends_and_pairs_that_met():
    duration = 0.8
    times, signs = merged(np.array([0.0, 0.3, 0.5, 0.5 + 1e-9, 0.8]), (1, -1, 1, -1, 1, -1),
                          duration)
    assert np.array_equal(times, [0.3]) and signs == (-1, 1)
    times, signs = merged(np.array([0.2, 0.6]), (1, -1, 1), duration)       # nothing to merge
    assert np.array_equal(times, [0.2, 0.6]) and signs == (1, -1, 1)
    times, signs = merged(np.array([0.8]), (1, -1), duration)
    assert times.size == 0 and signs == (1,)


@pytest.mark.slow
def test_the_refinement_nlp_solves_the_quartic():
    robot = ocp.Robot.consistent(ankle_torque_max=math.inf, prismatic_torque_max=math.inf)
    # the quartic NLP itself, on the smooth sign, in the paper's gene box (from the consistent
    # box, which reaches 0.398 m, Ipopt ends at Infeasible_Problem_Detected after this run)
    settings = ga.GASettings.preset("paper", population=20, generations=5)
    start = ga.optimize(ocp.Problem.preset("paper", robot=robot, step=STEP, periodic_vertical_velocity=True, friction_sign="smooth"), settings, seed=0)
    assert start.penalty == 0 and start.periodic_vertical_velocity
    local = ga.refine_genes(start, settings)
    _check_refinement(start, local)   # feasible on the dense check, lower J, quartic kept
    assert local.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    # the NLP's own J is the fitness's J of the quartic at the refined genes, not the cubic's
    assert local.nlp_objective == pytest.approx(local.objective, rel=1e-5)  # acceptable level
    cubic = ga.fitness.Fitness.from_config(STEP, robot, "energy", CONFIG)(local.genes)
    assert abs(cubic.energy[0] / local.objective - 1) > 1e-3


@pytest.fixture
def exact_preset(monkeypatch, tmp_path):
    """Preset ``exact_consistent``: the consistent one with ``[problem] friction_sign``."""
    def make(sign):
        path = tmp_path / f"exact_{sign}.toml"
        path.write_text(f'base = "consistent"\n[problem]\nfriction_sign = "{sign}"\n')
        return path
    paths = {f"exact_{sign}": make(sign) for sign in ("exact", "smooth", "fuzzy")}
    original = ocp.parameters._preset_path
    monkeypatch.setattr(ocp.parameters, "_preset_path",
                        lambda name: paths[name] if name in paths else original(name))
    yield
    ocp.parameters._load_preset_cached.cache_clear()


def test_exact_sign_and_periodicity_default_to_the_preset(exact_preset):
    def options(name):
        problem = ocp.Problem.preset(name)
        return problem.periodic_vertical_velocity, problem.friction_sign == "exact"
    assert options("paper") == (False, False)
    sign = ocp.parameters.load_preset("consistent")["problem"].get("friction_sign", "smooth")
    assert options("consistent") == (True, sign == "exact")
    assert options("exact_exact") == (True, True)
    assert options("exact_smooth") == (True, False)
    with pytest.raises(ValueError, match=r"friction_sign of preset 'exact_fuzzy' = 'fuzzy' is not "
                                         r"allowed: use one of \('smooth', 'exact'\)"):
        ga.optimize(ocp.Problem.preset("exact_fuzzy", robot=ocp.Robot.consistent(), step=STEP), ga.GASettings.preset("exact_fuzzy", generations=2))
    robot = ocp.Robot.consistent()
    exact = ga.optimize(ocp.Problem.preset("exact_exact", robot=robot, step=STEP), ga.GASettings.preset("exact_exact", population=10, generations=2), seed=0)
    assert exact.exact_sign is True and exact.periodic_vertical_velocity is True
    sgn = ga.fitness.Fitness.from_config(STEP, robot, "energy", CONFIG, exact_sign=True,
                                 periodic_vertical_velocity=True)(exact.genes)
    tanh = ga.fitness.Fitness.from_config(STEP, robot, "energy", CONFIG,
                                  periodic_vertical_velocity=True)(exact.genes)
    assert exact.energy == sgn.energy[0] != tanh.energy[0]
    told = ga.optimize(ocp.Problem.preset("exact_exact", robot=robot, step=STEP, periodic_vertical_velocity=False, friction_sign="smooth"), ga.GASettings.preset("exact_exact", population=10, generations=2), seed=0)
    assert told.exact_sign is False and told.periodic_vertical_velocity is False
    with pytest.raises(ValueError, match="periodic_vertical_velocity = 'yes' is not allowed"):
        ga.optimize(ocp.Problem(robot, STEP, periodic_vertical_velocity="yes"))


@pytest.mark.slow
def test_refine_reports_the_exact_sign_of_its_start():
    settings = ga.GASettings.preset('paper', population=20, generations=5)
    start = ga.optimize(ocp.Problem(ocp.Robot.paper(), STEP, friction_sign="exact"), settings, seed=0)
    local = ga.refine_genes(start, settings)
    assert local.exact_sign is True
    assert local.start_objective == pytest.approx(start.energy, rel=1e-10)  # no creep: same J
    sgn = ga.fitness.Fitness.from_config(STEP, start.robot, "energy", CONFIG, exact_sign=True)
    tanh = ga.fitness.Fitness.from_config(STEP, start.robot, "energy", CONFIG)
    assert local.fitness_objective == sgn(local.genes).energy[0] != tanh(local.genes).energy[0]
    assert local.energy == local.objective
    # the phase NLP, verified: its J is the exact J of its own phases, and the fitness's
    assert local.success and local.objective < local.start_objective
    assert local.nlp_objective == pytest.approx(local.objective, rel=1e-6)
    assert local.fitness_objective == pytest.approx(local.objective, rel=1e-6)   # no creep
    switch_times, signs = phases(polynomials(local.genes, STEP), start.robot, DETECT_SAMPLES)
    assert local.nlp_objective == pytest.approx(
        _signed_quadrature(local.genes, STEP, start.robot, switch_times, signs, periodic=False),
        rel=1e-6)   # the NLP's switch times hold q = 0 to Ipopt's tolerance
    # a smooth result keeps the smooth NLP and the tanh J
    import dataclasses
    smooth = ga.refine_genes(dataclasses.replace(
        start, problem=start.problem.replace(friction_sign="smooth")), settings)
    assert smooth.exact_sign is False and smooth.objective == tanh(smooth.genes).energy[0]


def test_the_field_is_stored_and_old_files_read_false(consistent_result, tmp_path):
    path = compare.save(tmp_path / "ga.h5", consistent_result)
    back = compare.load(path).runs[("ga", "energy")]
    assert back.periodic_vertical_velocity is True
    assert np.array_equal(back.states_at([0.0, 0.8])[0], consistent_result.states_at([0.0, 0.8])[0])
    older = tmp_path / "older.h5"
    older.write_bytes(path.read_bytes())
    older.write_bytes(older.read_bytes()[store.USERBLOCK_SIZE:])  # a file without the header
    import dataclasses

    as_old = dataclasses.replace(consistent_result, problem=consistent_result.problem.replace(
        periodic_vertical_velocity=False))
    with h5py.File(older, "r+") as f:
        f.attrs["format_version"] = 1
        run = f["runs/ga/energy"]
        del run.attrs["periodic_vertical_velocity"]
        # an old file's samples are those of its walk read without the field
        for key, values in as_old.sample(run["t"].size).items():
            run[key][...] = values
    assert compare.load(older).runs[("ga", "energy")].periodic_vertical_velocity is False
