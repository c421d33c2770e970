"""``ocp.Problem``, ``ocp.DirectCollocation``, ``ga.GASettings`` and the weighted cost."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import ga
import ocp
from ocp.parameters import cost_weights, objective_of, weighted_cost
from ocp.terms import Integrand, PathConstraint

ROBOT, STEP = ocp.Robot.paper(), ocp.Step.paper()


def test_a_preset_loads_into_one_problem():
    paper, consistent = ocp.Problem.paper(), ocp.Problem.consistent()
    assert (paper.robot, paper.step) == (ROBOT, STEP)
    assert (paper.periodic_vertical_velocity, paper.friction_sign) == (False, "smooth")
    assert (consistent.periodic_vertical_velocity, consistent.friction_sign) == (True, "exact")
    assert consistent.robot == ocp.Robot.consistent() and consistent.exact
    assert not consistent.replace(robot=consistent.robot.replace(friction="none")).exact
    assert ocp.Problem.paper(cost="torque_change").weights == (0.0, 1.0, 0.0)


@pytest.mark.parametrize("changes, message", [
    ({"cost": "speed"}, "cost = 'speed' is not allowed"),
    ({"height": 0.05}, r"height = 0.05 is out of range: allowed \[0.1, 0.3985\]"),
    ({"friction_sign": "exactly"}, "friction_sign = 'exactly' is not allowed"),
    ({"periodic_vertical_velocity": 1}, "periodic_vertical_velocity = 1 is not allowed"),
    ({"step": ocp.Step(0.9, 0.8)}, "Step.length = 0.9"),
])
def test_a_problem_is_validated_on_construction_and_replace(changes, message):
    with pytest.raises(ValueError, match=message):
        ocp.Problem.paper(**changes)
    with pytest.raises(ValueError, match=message):
        ocp.Problem.paper().replace(**changes)


@pytest.mark.parametrize("changes, message", [
    ({"intervals": 0}, "intervals = 0 is out of range"),
    ({"degree": 10}, "degree = 10 is out of range: allowed integers 1 to 9"),
    ({"scheme": "gauss"}, "scheme = 'gauss' is not allowed"),
    ({"constraint_points": -1}, "constraint_points = -1 is out of range"),
    ({"dense_repair": 11}, "dense_repair = 11 is out of range: allowed integers 0 to 10"),
    ({"starts": 0}, "starts = 0 is out of range: allowed integers 1 to 50"),
    ({"continuation": []}, "continuation = .*positive friction smoothings"),
    ({"continuation_factor": 1.0}, "continuation_factor = 1.0 is out of range"),
    ({"ipopt_options": {"tol": float("nan")}}, r"ipopt_options\['tol'\] = nan"),
])
def test_method_settings_are_validated_on_construction(changes, message):
    with pytest.raises(ValueError, match=message):
        ocp.DirectCollocation(**changes)


def test_the_method_owns_its_defaults():
    assert "collocation" not in ocp.parameters.load_preset("paper")    # no method in a preset
    method = ocp.DirectCollocation()
    assert method.continuation_start == 0.1 and method.continuation_factor == 10.0
    assert method.replace(mesh=(0.0, 0.5, 1.0)).intervals == 2
    assert method.replace(mesh=(0.0, 0.5, 1.0)).replace(intervals=8).mesh is None
    assert ocp.solver.default_continuation(ROBOT, method) == [0.1, 0.01, 0.001]


def test_ga_settings_come_from_the_preset_and_are_validated():
    paper, consistent = ga.GASettings.preset("paper"), ga.GASettings.preset("consistent")
    table = ocp.parameters.load_preset("consistent")
    assert (paper.population, paper.generations) == (80, 50) and paper.name == "paper"
    assert consistent.gene_ranges["y0"] == table["genes"]["y0"] != paper.gene_ranges["y0"]
    assert consistent.bounds_for(ocp.Problem.consistent()).upper[0] == table["genes"]["y0"][1]
    with pytest.raises(ValueError, match="population = 1 is out of range"):
        paper.replace(population=1)
    with pytest.raises(ValueError, match="refinement keys"):
        paper.replace(refinement={"refine_speed": 1})


def test_the_refinement_settings_are_a_validated_object_of_the_ga_table():
    paper = ga.GASettings.preset("paper")
    table = ocp.parameters.load_preset("paper")["ga"]
    refinement = paper.refinement
    assert isinstance(refinement, ga.RefinementSettings)
    for key in ga.settings.REFINE_KEYS:         # the [ga] keys, read as attributes
        expected = table[key]
        assert getattr(refinement, key) == (tuple(expected) if isinstance(expected, list)
                                            else expected)
    assert ga.RefinementSettings() == refinement                  # the defaults are the paper's
    assert ga.GASettings.preset("consistent").refinement == refinement     # its base's
    # a mapping is read as the settings, the defaults for the keys it lacks
    changed = paper.replace(refinement={"refine_rounds": 1, "refine_continuation": [0.2]})
    assert changed.refinement == dataclasses.replace(refinement, refine_rounds=1,
                                                     refine_continuation=(0.2,))
    assert paper.replace(refinement=dataclasses.replace(refinement, refine_rounds=2)
                         ).refinement.refine_rounds == 2
    with pytest.raises(ValueError, match=r"refinement\['refine_rounds'\] = 101 is out of range: "
                                         r"allowed integers 0 to 100"):
        ga.RefinementSettings(refine_rounds=101)
    with pytest.raises(ValueError, match="refinement = 3 is not allowed"):
        paper.replace(refinement=3)


def test_a_weighted_cost_reads_back_its_weights():
    cost = weighted_cost(1.0, 0.01)
    assert cost_weights(cost) == (1.0, 0.01)
    assert objective_of(cost, 2.0, 100.0) == 3.0
    assert objective_of("energy", 2.0, 100.0) == 2.0
    assert objective_of("torque_change", 2.0, 100.0) == 100.0
    with pytest.raises(ValueError, match="energy = 0 and torque_change = 0 is not allowed"):
        weighted_cost(0.0, 0.0)
    with pytest.raises(ValueError, match="torque_change = -1.0 is out of range"):
        weighted_cost(1.0, -1.0)
    for bad in ("2*energy", "1.0*energy+0.5*speed", "1*energy+0.5*torque_change", 3):
        with pytest.raises(ValueError, match="cost = .* is not allowed"):
            cost_weights(bad)


def test_the_ga_fitness_of_a_weighted_cost_is_the_weighted_sum():
    settings = ga.GASettings.preset("paper")
    genes = ga.GASettings.preset("paper").bounds_for(ocp.Problem.paper())
    rng = np.random.default_rng(3)
    population = genes.lower + rng.random((16, genes.lower.size)) * (genes.upper - genes.lower)
    cost = weighted_cost(1.0, 0.05)
    weighted = ga.fitness.Fitness(STEP, ROBOT, cost, settings.quadrature, settings.penalty)
    values = weighted(population)
    assert np.array_equal(values.cost, values.energy + 0.05 * values.torque_change
                          + values.penalty)
    plain = ga.fitness.Fitness(STEP, ROBOT, "energy", settings.quadrature, settings.penalty)
    assert np.array_equal(plain(population).energy, values.energy)


@pytest.fixture(scope="module")
def constant_height():
    """The three optima at a constant height of 0.125 m on 20 intervals."""
    method = ocp.DirectCollocation(intervals=20)
    problem = ocp.Problem.paper(height=0.125)
    return {cost: ocp.solve(problem.replace(cost=cost), method)
            for cost in ("energy", "torque_change", weighted_cost(1.0, 0.0),
                         weighted_cost(1.0, 0.01))}


def test_a_weighted_cost_without_torque_change_is_the_energy_problem(constant_height):
    energy, same = constant_height["energy"], constant_height[weighted_cost(1.0, 0.0)]
    assert energy.success and same.success
    assert same.energy == energy.energy and same.torque_change == energy.torque_change


def test_the_weighted_optimum_lies_between_the_two_optima(constant_height):
    """A minimum of J_CE + w J_TC is no worse in that sum than either pure optimum, costs more
    J_CE than the minimum CE and less J_TC than it (the front between the two)."""
    cost = weighted_cost(1.0, 0.01)
    middle = constant_height[cost]
    energy, torque = constant_height["energy"], constant_height["torque_change"]
    assert middle.success and middle.cost == cost
    for end in (energy, torque):
        assert (objective_of(cost, middle.energy, middle.torque_change)
                <= objective_of(cost, end.energy, end.torque_change) * (1 + 1e-6))
    assert energy.energy <= middle.energy * (1 + 1e-9)
    assert middle.torque_change <= energy.torque_change


# --------------------------------------------------------------- the user's own cost and constraints

def _mixed_rate(q):
    return q["energy_rate"] + 0.01 * q["torque_change_rate"]


def _unit_rate(q):
    return 1.0 + 0 * q["x"]


def _horizontal_force_rate(q):
    """(m x⃛ / 20 N/s)² − 1 <= 0: the horizontal ground force changes by at most 20 N/s (the
    constant-height minimum CE on 20 intervals reaches 30 N/s)."""
    return (q["mass"] * q["xddd"] / 20.0) ** 2 - 1.0


MIXED = Integrand("mixed", _mixed_rate)
UNIT = Integrand("duration", _unit_rate)
CAP = PathConstraint("horizontal_force_rate", _horizontal_force_rate)


@pytest.mark.parametrize("make, message", [
    (lambda: Integrand("energy", _unit_rate), "Integrand.name = 'energy' is not allowed"),
    (lambda: Integrand("two words", _unit_rate), "Integrand.name = 'two words' is not allowed"),
    (lambda: Integrand("rate", 3.0), "Integrand.rate = 3.0 is not allowed"),
    (lambda: PathConstraint("cap", None), "PathConstraint.function = None is not allowed"),
    (lambda: ocp.Problem.paper(cost=Integrand("speed", lambda q: q["speed"])),
     "Integrand 'speed' reads 'speed', which is not a name of the model"),
    (lambda: ocp.Problem.paper(cost=Integrand("pair", lambda q: ocp.model.ca.vertcat(q["x"],
                                                                                     q["y"]))),
     "Integrand 'pair' returned .*expected one CasADi expression"),
    (lambda: ocp.Problem.paper(constraints=(CAP, CAP)), "each name once"),
    (lambda: ocp.Problem.paper(constraints=CAP), "constraints = .* is not allowed"),
])
def test_bad_terms_are_refused_when_the_problem_is_made(make, message):
    with pytest.raises(ValueError, match=message):
        make()


@pytest.mark.usefixtures("interpreted_fitness")
def test_a_constant_rate_integrates_to_the_step_time_by_both_methods():
    """∫_0^T 1 dt = T: the collocation's quadrature and the GA's grid, each exactly."""
    problem = ocp.Problem.paper(cost=UNIT, height=0.125)
    genes = ga.GASettings.preset("paper").bounds_for(problem)
    fitness = ga.fitness.Fitness(STEP, ROBOT, "duration", ga.GASettings.preset("paper").quadrature,
                                 0.0, terms=problem.terms)
    values = fitness(np.vstack([genes.lower, genes.upper]))
    assert values.custom == pytest.approx(STEP.duration, rel=1e-12)
    assert np.array_equal(values.cost, values.custom + values.penalty)
    transcription = ocp.collocation.transcription(np.linspace(0, 1, 11), "legendre", 3,
                                                  ROBOT.friction, terms=problem.terms)
    w = np.zeros(transcription.layout.size)
    p = np.concatenate([ROBOT.vector(), STEP.vector(), problem.weights])
    assert float(transcription.costs(w, p)[2]) == pytest.approx(STEP.duration, rel=1e-12)


@pytest.mark.usefixtures("interpreted_fitness")
def test_the_users_integrand_is_the_weighted_cost_in_both_methods():
    weighted = ocp.Problem.paper(cost=weighted_cost(1.0, 0.01), height=0.125)
    own = weighted.replace(cost=MIXED)
    method = ocp.DirectCollocation(intervals=20)
    a, b = ocp.solve(weighted, method), ocp.solve(own, method)
    assert a.success and b.success and b.cost == "mixed" and b.problem.cost is MIXED
    assert b.custom_cost == pytest.approx(b.energy + 0.01 * b.torque_change, rel=1e-9)
    assert b.objective == pytest.approx(a.objective, rel=1e-7)
    settings = ga.GASettings.preset("paper", population=20, generations=5)
    first, second = ga.optimize(weighted, settings, seed=1), ga.optimize(own, settings, seed=1)
    assert second.custom_cost == pytest.approx(second.energy + 0.01 * second.torque_change,
                                               rel=1e-12)
    assert second.objective == pytest.approx(first.objective, rel=1e-9)
    assert second.problem.cost is MIXED


@pytest.mark.usefixtures("interpreted_fitness")
def test_both_methods_respect_the_users_path_constraint():
    free = ocp.Problem.paper(height=0.125)
    capped = free.replace(constraints=(CAP,))
    method = ocp.DirectCollocation(intervals=20)
    loose, tight = ocp.solve(free, method), ocp.solve(capped, method)
    assert loose.success and tight.success
    rate = ocp.model.for_robot(ROBOT, terms=capped.terms).evaluate(
        *loose.states_at(loose.interval_times(11).ravel()), ROBOT)["constraints"][-1]
    assert rate.max() > 0                                # the free optimum breaks the cap
    assert tight.constraint_max.shape == (len(ocp.CONSTRAINTS) + 1,)
    assert tight.constraint_max[-1] <= ocp.solution.dense_tolerance()
    assert tight.energy >= loose.energy * (1 - 1e-9)     # a constraint more costs no less
    assert tight.problem.constraints == (CAP,)
    settings = ga.GASettings.preset("paper")
    fitness = ga.fitness.Fitness(STEP, ROBOT, "energy", settings.quadrature, settings.penalty,
                                 terms=capped.terms)
    plain = ga.fitness.Fitness(STEP, ROBOT, "energy", settings.quadrature, settings.penalty)
    genes = settings.bounds_for(free)
    rng = np.random.default_rng(0)
    population = genes.lower + rng.random((32, genes.lower.size)) * (genes.upper - genes.lower)
    with_cap, without = fitness(population), plain(population)
    assert np.array_equal(with_cap.energy, without.energy)
    assert np.all(with_cap.penalty >= without.penalty) and np.any(with_cap.penalty > without.penalty)
    checked = ga.fitness.dense_constraints(population, STEP, ROBOT, 201, terms=capped.terms)
    assert checked.shape == (32, len(ocp.CONSTRAINTS) + 1)


@pytest.mark.usefixtures("interpreted_fitness")
def test_the_gene_refinement_refuses_the_users_terms():
    settings = ga.GASettings.preset("paper", population=10, generations=2)
    result = ga.optimize(ocp.Problem.paper(height=0.125, constraints=(CAP,)), settings, seed=0)
    with pytest.raises(ValueError, match="start = a result with the problem's own cost"):
        ga.refine_genes(result, settings)


def test_a_constraint_may_not_take_a_name_of_the_model():
    for name in ("zmp_front", "height", "friction_direction"):
        clash = PathConstraint(name, _horizontal_force_rate)
        with pytest.raises(ValueError, match=f"constraints named \\['{name}'\\] are not allowed"):
            ocp.Problem.paper(constraints=(clash,))


def test_at_a_constant_height_only_the_height_rows_are_freed_with_own_constraints():
    problem = ocp.Problem.paper(height=0.125, constraints=(CAP,))
    nlp = ocp.collocation.transcription(np.linspace(0, 1, 5), "legendre", 3, ROBOT.friction,
                                        constraint_points=2, terms=problem.terms)
    lower, upper = nlp.constraint_bounds(False, height_holds=True)
    first = nlp.n_equalities + nlp.n_boundary
    rows = len(nlp.constraints) + 1
    freed = np.flatnonzero(np.isinf(upper[first:first + rows * nlp.path_points])) % rows
    assert set(freed) == {nlp.constraints.index("height")}
    assert freed.size == nlp.path_points


@pytest.mark.usefixtures("interpreted_fitness")
def test_a_run_with_own_terms_is_not_saved(tmp_path):
    import compare

    settings = ga.GASettings.preset("paper", population=10, generations=2)
    result = ga.optimize(ocp.Problem.paper(height=0.125, constraints=(CAP,)), settings, seed=0)
    path = tmp_path / "own.h5"
    with pytest.raises(ValueError, match="save: cannot store items\\[0\\], a run of a problem "
                                         "with its own cost or path constraints"):
        compare.save(path, result)
    assert not path.exists()


def test_crossvalidate_compares_the_two_costs_only():
    import compare

    with pytest.raises(ValueError, match="cost = '1.0\\*energy\\+0.01\\*torque_change' is not "
                                         "allowed"):
        compare.crossvalidate(compare.Study.preset("paper").with_problem(step=STEP, robot=ROBOT),
                              cost=weighted_cost(1.0, 0.01))


def test_exact_friction_with_one_phase_builds():
    """One phase of one sign: the phase duration is the step's (a 1-phase NLP)."""
    phases = ocp.collocation.Phases((1,), (0, 10))
    nlp = ocp.collocation.transcription(np.linspace(0, 1, 11), "legendre", 3, "paper",
                                        phases=phases)
    assert nlp.layout.phases == 1


@pytest.mark.parametrize("pair", [[1.0, 0.0], "a", [0.1], [0.1, float("nan")]])
def test_gene_ranges_are_checked_when_the_settings_are_made(pair):
    ranges = {**ga.GASettings.preset("paper").gene_ranges, "y0": pair}
    with pytest.raises(ValueError, match="gene_ranges\\['y0'\\] = .* is not allowed"):
        ga.GASettings.preset("paper", gene_ranges=ranges)


def test_a_result_knows_the_problem_it_solved_by_both_methods():
    """Both results hold the problem they were given: the user's own cost and path constraint
    are the same objects, the friction sign and height as given; a file gives its runs' problems
    back (the one layout of a run's problem, ``compare.store.layouts.problem_layout``)."""
    cap = PathConstraint("cap", lambda q: q["ankle_torque"] - 5.0)
    problem = ocp.Problem.paper(cost=UNIT, height=0.125, constraints=(cap,))
    solution = ocp.solve(problem, ocp.DirectCollocation(intervals=10))
    best = ga.optimize(problem, ga.GASettings.preset("paper", generations=2), seed=0)
    for result in (solution, best):
        assert result.problem is problem
        assert result.problem.cost is UNIT and result.problem.constraints == (cap,)
        assert result.cost == "duration" and result.height == 0.125


def test_below_the_edge_no_preset_file_is_read(monkeypatch):
    """Once the problem and the settings are built, solving, checking and the GA read no
    preset: the loader fails the test if anything calls it."""
    problem = ocp.Problem.paper(cost="torque_change")
    settings = ga.GASettings.preset("paper", generations=2)

    def refuse(name):
        raise AssertionError(f"a preset file was read below the edge: {name!r}")

    monkeypatch.setattr(ocp.parameters, "_load_preset_cached", refuse)
    solution = ocp.solve(problem, ocp.DirectCollocation(intervals=10))
    assert solution.converged and solution.violations == {} and isinstance(solution.failure, str)
    assert solution.problem == problem
    best = ga.optimize(problem, settings, seed=0)
    assert best.problem == problem
    with pytest.raises(AssertionError, match="a preset file was read"):
        ocp.Problem.paper()                          # the loader is the one refused
