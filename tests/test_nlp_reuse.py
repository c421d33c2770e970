"""NLPs built once per structure and re-solved: shared derivative functions, the refinement's
fixed genes as parameters, the sensitivity study's reuse of the comparison's own runs."""

import casadi as ca
import numpy as np
import pytest

import compare
import ga
import ocp
from compare.reproduction import run_both, run_names
from compare.settings import Study
from ga import smooth_refinement
from ga.smooth_refinement import SmoothNLP
from ocp import ipopt

PAPER_RANGES = ga.GASettings.preset("paper").gene_ranges
"""The paper's ``[genes]``."""

QUIET = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}


def _rosenbrock() -> dict:
    """``min (1 − x)² + a (y − x²)²`` subject to ``x² + y² <= r``; ``p = (a, r)``."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 2)
    return {"x": x, "p": p, "f": (1 - x[0]) ** 2 + p[0] * (x[1] - x[0] ** 2) ** 2,
            "g": x[0] ** 2 + x[1] ** 2 - p[1]}


def _solve(solver: ca.Function) -> tuple[np.ndarray, int]:
    result = solver(x0=[-1.2, 1.0], p=[100.0, 1.5], lbg=-np.inf, ubg=0.0)
    return np.asarray(result["x"]).ravel(), int(solver.stats()["iter_count"])


def test_a_solver_of_other_options_shares_the_derivatives_and_solves_as_a_fresh_build():
    nlp = ipopt.SharedNLP("rosenbrock", _rosenbrock())
    first = nlp.solver(QUIET)
    other_options = {**QUIET, "ipopt.mu_init": 1e-3, "ipopt.mu_strategy": "adaptive"}
    second = nlp.solver(other_options)
    assert nlp.built == 2 and nlp.solver(QUIET) is first and nlp.solver(other_options) is second
    # the same derivative functions, not regenerated
    assert (second.get_function("nlp_hess_l").__hash__()
            == first.get_function("nlp_hess_l").__hash__())
    fresh = ipopt.build("fresh", _rosenbrock(), other_options)
    shared_x, shared_iterations = _solve(second)
    fresh_x, fresh_iterations = _solve(fresh)
    assert np.array_equal(shared_x, fresh_x) and shared_iterations == fresh_iterations
    assert shared_x[0] ** 2 + shared_x[1] ** 2 <= 1.5 + 1e-8       # the constraint binds
    assert not np.allclose(shared_x, 1.0, atol=1e-3)


def test_a_quasi_newton_solver_can_share_with_an_exact_hessian_one():
    nlp = ipopt.SharedNLP("rosenbrock", _rosenbrock())
    exact_x, _ = _solve(nlp.solver(QUIET))
    quasi = nlp.solver({**QUIET, "ipopt.hessian_approximation": "limited-memory"})
    quasi_x, _ = _solve(quasi)
    assert quasi_x == pytest.approx(exact_x, abs=1e-6)


def test_the_collocation_variants_share_one_nlp(paper_solutions):
    problem = paper_solutions["torque_change"].transcription
    cold, warm = problem.solver(), problem.solver(warm=True)
    assert cold is not warm and problem.solver() is cold and problem.solver(warm=True) is warm
    assert warm.get_function("nlp_jac_g").__hash__() == cold.get_function("nlp_jac_g").__hash__()


def _graded(intervals: int) -> np.ndarray:
    """A mesh finer towards both ends of the step (as a repair makes them)."""
    return 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, intervals + 1))


def test_meshes_of_one_structure_share_one_built_nlp_and_keep_their_own_mesh():
    uniform = ocp.collocation.transcription(np.linspace(0.0, 1.0, 21), "legendre", 3, "joint", 2)
    graded = ocp.collocation.transcription(_graded(20), "legendre", 3, "joint", 2)
    other = ocp.collocation.transcription(np.linspace(0.0, 1.0, 22), "legendre", 3, "joint", 2)
    assert graded is not uniform and graded.solver() is uniform.solver()
    assert other.solver() is not uniform.solver()
    assert np.array_equal(uniform.parameters(np.zeros(3))[3:], np.diff(np.linspace(0.0, 1.0, 21)))
    assert np.array_equal(graded.parameters(np.zeros(3))[3:], np.diff(_graded(20)))
    shares = ocp.collocation.transcription(_graded(20), "legendre", 3, "joint", 2,
                                           phases=ocp.collocation.Phases((1, -1), (0, 5, 20)))
    within = shares.parameters(np.zeros(3))[3:]     # each interval's share of its phase
    assert within[:5].sum() == pytest.approx(1.0, abs=1e-15)
    assert within[5:].sum() == pytest.approx(1.0, abs=1e-15)


def test_the_mesh_as_a_parameter_solves_as_the_nlp_with_the_mesh_written_in(step, robot):
    """The shared NLP on a graded mesh solves as the NLP whose mesh is constants (what a build
    per mesh is; its Hessian's round-off differs, so the two agree to Ipopt's tolerance), and
    the mesh it solves on is the asked one."""
    mesh = _graded(20)
    problem = ocp.collocation.transcription(mesh, "legendre", 3, robot.friction, 2,
                                            constraints=ocp.model.imposed_constraints(robot))
    ocp.collocation.transcription(np.linspace(0.0, 1.0, 21), "legendre", 3, robot.friction, 2,
                                  constraints=ocp.model.imposed_constraints(robot))
    values = np.concatenate([robot.vector(), step.vector(),
                             ocp.Problem(robot, step, "torque_change").weights])
    symbolic = problem._graph.nlp.nlp
    named = ca.SX.sym("values", values.size)
    written_in = ca.vertcat(named, ca.DM(problem.mesh_parameters))
    constants = {"x": symbolic["x"], "p": named,
                 "f": ca.substitute(symbolic["f"], symbolic["p"], written_in),
                 "g": ca.substitute(symbolic["g"], symbolic["p"], written_in)}
    options = {"print_time": False, **{f"ipopt.{k}": v
                                       for k, v in ocp.collocation.DEFAULT_IPOPT.items()}}
    reference = ipopt.build("constants", constants, options)
    lbx, ubx = problem.variable_bounds(None)
    lbg, ubg = problem.constraint_bounds(False)
    start = ocp.solver.initial_guess_vector(problem, step, robot, None, None,
                                            ("torque_change", False))[0]
    bounds = {"x0": start, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
    shared = problem.solver()(p=problem.parameters(values), **bounds)
    written = reference(p=values, **bounds)
    assert reference.stats()["return_status"] == "Solve_Succeeded"
    assert float(shared["f"]) == pytest.approx(float(written["f"]), rel=1e-6)
    assert np.allclose(np.asarray(shared["x"]), np.asarray(written["x"]), rtol=1e-5, atol=1e-7)
    # and that mesh is the one solved: the NLP's J_TC is this mesh's quadrature of its solution
    w = np.asarray(shared["x"]).ravel()
    times = problem.node_times(step.duration)
    assert np.allclose(times[:, 0], mesh[:-1] * step.duration)
    torque_change = float(problem.costs(w, values)[1])
    assert float(shared["f"]) == pytest.approx(torque_change, rel=1e-12)
    rescaled = ocp.collocation.transcription(np.linspace(0.0, 1.0, 21), "legendre", 3,
                                             robot.friction, 2,
                                             constraints=ocp.model.imposed_constraints(robot))
    assert float(rescaled.costs(w, values)[1]) != pytest.approx(torque_change, rel=1e-6)


@pytest.fixture(scope="module")
def height_runs(step, robot):
    """GA runs of the paper's problem at two constant heights (a short GA)."""
    study = Study.preset("paper")
    settings = study.ga.replace(population=20, generations=5)
    runs = {}
    for height in (0.1, 0.125):
        problem = study.problem.replace(cost="energy", height=height)
        runs[height] = ga.optimize(problem, settings.replace(
            bounds=ga.GeneBounds.from_ranges(PAPER_RANGES, step, height)), seed=0)
    return runs, settings


def test_constant_heights_share_the_refinement_nlp_and_it_solves_as_a_fresh_build(height_runs):
    runs, settings = height_runs
    caches = (smooth_refinement._graph, smooth_refinement._screened_graph)

    def builds():
        return [cache.cache_info().misses for cache in caches]

    for cache in caches:
        cache.cache_clear()
    first = ga.refine_genes(runs[0.1], settings)
    built = builds()
    assert built[1] >= 1                  # the working set's NLP (and the full grid's rows)
    shared = ga.refine_genes(runs[0.125], settings)
    # the fixed genes (y0, k1, k2) are parameters: the second height builds no NLP
    assert builds() == built
    for cache in caches:
        cache.cache_clear()
    fresh = ga.refine_genes(runs[0.125], settings)
    assert np.array_equal(shared.genes, fresh.genes) and shared.objective == fresh.objective
    assert shared.iterations == fresh.iterations and shared.status == fresh.status
    assert shared.genes[0] == 0.125 and first.genes[0] == 0.1    # each its own fixed height
    assert shared.objective != first.objective


def test_the_refinement_cache_keys_on_structure(height_runs, step, robot):
    """Another set of free genes is another NLP, with another number of variables."""
    runs, settings = height_runs
    rule = settings.quadrature
    used, order, _ = smooth_refinement.structure(
        ga.genes.polynomials(runs[0.1].genes, step), robot.friction, rule,
        robot.friction_smoothing)
    every = (True,) * 8
    some = tuple(bool(f) for f in runs[0.1].bounds.free)
    assert sum(some) == 5
    arguments = (robot.friction, "energy", rule)
    tail = (used, order, 11)
    wide, _, _ = SmoothNLP(step, *arguments, every, *tail).graph()
    narrow, _, _ = SmoothNLP(step, *arguments, some, *tail).graph()
    assert wide is not narrow
    assert wide.nlp["x"].numel() == 8 + sum(used) and narrow.nlp["x"].numel() == 5 + sum(used)
    assert wide.nlp["p"].numel() == narrow.nlp["p"].numel() - 3
    assert SmoothNLP(step, *arguments, some, *tail).graph()[0] is narrow     # an equal key


def test_the_sensitivity_reuses_the_comparisons_own_runs(step, robot, monkeypatch):
    paper = Study.preset("paper")
    study = Study("tiny", paper.problem, paper.ga.replace(population=10, generations=3,
                                                         name="tiny"),
                  paper.comparison.replace(heights=[0.1], sensitivity_friction=["paper"],
                                           sensitivity_pinion_radius=[0.04]))
    heights = [0.1]
    runs = run_both(study, heights, seed=0, intervals=10)
    plain = compare.sensitivity(study, seed=0, intervals=10)
    solved = []
    original = ocp.solve

    def counted(*arguments, **keywords):
        solved.append(arguments[0])
        return original(*arguments, **keywords)

    monkeypatch.setattr(ocp, "solve", counted)
    reused = compare.sensitivity(study, seed=0, intervals=10, known_runs=runs)
    variants = len(study.comparison.gene_ranges)
    assert len(plain.labels) == 1 + variants
    assert not solved          # the own configuration is reduced, the variants take its solves
    for method in ("ga", "collocation"):
        assert np.array_equal(reused.reduction_vs_torque_change[method],
                              plain.reduction_vs_torque_change[method])
        assert np.array_equal(reused.reduction_vs_constant_height[method],
                              plain.reduction_vs_constant_height[method])
    assert run_names(heights) == ["energy", "torque_change", "height_100mm"]
