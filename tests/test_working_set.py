"""The phase NLP's working set (ga/working_set.py) and the exchange rounds on it."""

import dataclasses

import casadi as ca
import numpy as np
import pytest

import ga
import ocp
from ga import gene_refinement, phase_refinement, smooth_refinement
from ga.phase_refinement import PhaseNLP
from ga.smooth_refinement import SmoothNLP
from ga.working_set import (RefinementNLP, Series, dropped_violation, local_maxima, select,
                            slot_fractions)

PAPER_RANGES = ga.GASettings.preset("paper").gene_ranges
"""The paper's ``[genes]``."""

STEP = ocp.Step.paper()


def _one_series(values):
    return [Series(np.arange(len(values)), np.linspace(0.0, 1.0, len(values)))]


def test_local_maxima_are_the_peaks_and_plateaus_highest_first():
    assert list(local_maxima(np.array([0.0, 2.0, 1.0, 3.0, 3.0, -1.0]))) == [3, 4, 1]
    assert list(local_maxima(np.array([5.0, 1.0, 2.0]))) == [0, 2]      # the ends count


def test_select_keeps_the_forced_then_the_peaks_then_the_highest():
    values = np.array([0.0, 2.0, 1.0, 3.0, 1.5, -1.0, -4.0])
    series = _one_series(values)
    assert list(select(values, series, 3)[0]) == [3, 1, 4]          # peaks 3, 1, then 1.5
    assert list(select(values, series, 3, [np.array([6])])[0]) == [6, 3, 1]
    with pytest.raises(ValueError, match="capacity = 2 is out of range: series 0 has 3"):
        select(values, series, 2, [np.array([0, 5, 6])])               # more forced than slots
    assert len(select(values, series, 20)[0]) == values.size           # a short series: all
    chosen = select(values, series, 3)
    assert np.array_equal(slot_fractions(series, chosen), series[0].fractions[[3, 1, 4]])


def test_a_dropped_row_is_added_at_its_peak_and_only_above_the_imposed_rows():
    values = np.array([-1.0, 0.5, 0.7, 0.6, -1.0, -2.0, 1e-10])
    series = _one_series(values)
    imposed = [np.array([4, 5])]
    assert list(dropped_violation(values, series, imposed, 1e-9)[0]) == [2]   # one stretch, its peak
    # the last point exceeds zero by less than the tolerance: not added
    assert list(dropped_violation(values, series, [np.array([0, 1, 2, 3])], 1e-9)[0]) == []
    # an imposed row above zero raises the bar: the solver holds the others as well as it
    assert list(dropped_violation(values, series, [np.array([2, 5])], 0.0)[0]) == []


def test_the_screened_nlp_is_the_full_grid_s_on_its_slots():
    """Every slot row of the screened NLP equals its grid row of the full NLP, at any point."""
    robot = ocp.Robot.consistent()
    free, signs, constraints = (True,) * 8, (1, 0, -1), ocp.model.imposed_constraints(robot)
    nlp = PhaseNLP(STEP, robot.friction, "energy", 3, free, signs, 41, constraints)
    full, full_inequalities, _ = nlp.graph()
    screened, inequalities, total = nlp.screened(4)
    series = nlp.series()
    rng = np.random.default_rng(1)
    chosen = [rng.choice(one.rows.size, size=min(4, one.rows.size), replace=False)
              for one in series]
    w = np.concatenate([ga.GeneBounds.from_ranges(PAPER_RANGES, STEP).lower + 0.01, [0.3, 0.5]])
    p = np.concatenate([[1.0], robot.vector()])
    g_full = np.asarray(ca.Function("f", [full.nlp["x"], full.nlp["p"]],
                                    [full.nlp["g"], full.nlp["f"]])(w, p)[0]).ravel()
    g, f = ca.Function("s", [screened.nlp["x"], screened.nlp["p"]],
                       [screened.nlp["g"], screened.nlp["f"]])(
        w, np.concatenate([p, slot_fractions(series, chosen)]))
    g = np.asarray(g).ravel()
    rows = np.concatenate([one.rows[c] for one, c in zip(series, chosen)])
    assert np.allclose(g[:rows.size], g_full[rows], rtol=1e-12, atol=1e-14)
    # no sign rows in the rest phase (its series has none either), then the ordering and the
    # switch equations: the same rows after the slots
    assert np.allclose(g[rows.size:], g_full[full_inequalities - (inequalities - rows.size):],
                       rtol=1e-12, atol=1e-14)
    assert total - inequalities == g_full.size - full_inequalities


def test_the_smooth_screened_nlp_is_the_full_grid_s_on_its_slots():
    robot = ocp.Robot.paper()
    rule = ga.GASettings.preset("paper").quadrature
    genes = ga.GeneBounds.from_ranges(PAPER_RANGES, STEP).lower + 0.02
    used, order, switch_times = smooth_refinement.structure(
        ga.genes.polynomials(genes, STEP), robot.friction, rule, robot.friction_smoothing)
    constraints = ocp.model.imposed_constraints(robot)
    nlp = SmoothNLP(STEP, robot.friction, "energy", rule, (True,) * 8, used, order, 41,
                    constraints)
    full, full_inequalities, _ = nlp.graph()
    screened, inequalities, total = nlp.screened(5)
    series = nlp.series()
    chosen = [np.arange(0, 41, 10) for _ in series]
    w = np.concatenate([genes, switch_times])
    p = np.concatenate([[1.0], robot.vector()])
    g_full = np.asarray(ca.Function("f", [full.nlp["x"], full.nlp["p"]], [full.nlp["g"]])(
        w, p)).ravel()
    g = np.asarray(ca.Function("s", [screened.nlp["x"], screened.nlp["p"]], [screened.nlp["g"]])(
        w, np.concatenate([p, slot_fractions(series, chosen)]))).ravel()
    rows = np.concatenate([one.rows[c] for one, c in zip(series, chosen)])
    assert np.allclose(g[:rows.size], g_full[rows], rtol=1e-12, atol=1e-12)
    assert np.array_equal(g[rows.size:], g_full[g_full.size - (g.size - rows.size):])
    assert total - inequalities == g_full.size - full_inequalities


@pytest.mark.slow
def test_the_exchange_ends_at_an_optimum_of_the_full_grid(monkeypatch):
    """The working set's rounds end at a point the full grid's NLP keeps: a full-grid solve of
    the phase NLP started there stays (the exchange method's stopping rule: no grid row left out
    exceeds the imposed ones, so its KKT point is the full grid's). The consistent robot, whose
    constraints bind: without the rows the rounds add, the refined walk breaks them on the dense
    check and the full grid moves it."""
    problem = ocp.Problem(ocp.Robot.consistent(), STEP, "energy", friction_sign="exact")
    settings = ga.GASettings.preset("consistent", population=10, generations=3)
    start = ga.optimize(problem, settings, seed=0)
    phase_refinement._screened_graph.cache_clear()
    exchanged = ga.refine_genes(start, settings)
    assert phase_refinement._screened_graph.cache_info().currsize >= 1     # the working set
    assert exchanged.success
    tolerance = settings.refinement.refine_tolerance
    assert np.all(exchanged.constraint_max <= tolerance)
    monkeypatch.setattr(gene_refinement, "EXCHANGE_ROUNDS", 0)   # straight to the full grid
    full = ga.refine_genes(dataclasses.replace(start, genes=exchanged.genes), settings)
    assert full.success
    assert full.objective == pytest.approx(exchanged.objective, rel=1e-6)
    # a flat optimum: Ipopt's tol of 1e-7 on J fixes the genes to about its square root
    assert np.allclose(full.genes, exchanged.genes, rtol=1e-3, atol=1e-6)


class _Screened:
    """A stand-in for the screened NLP of :func:`gene_refinement._exchange`: its "solver" is
    the options it was asked for."""

    def solver(self, options):
        return dict(options)


class _StandIn(RefinementNLP):
    """A refinement NLP of one series of 4 grid rows that all hold; its full grid's solver is
    ``"full grid"``, and ``full`` records that it was asked for."""

    def __init__(self, full):
        self.full = full

    def graph(self):
        raise AssertionError("the full grid's graph is asked for through solver()")

    def screened(self, capacity):
        return _Screened(), 4, 4

    def series(self):
        return [Series(np.arange(4), np.linspace(0.0, 1.0, 4))]

    def grid_rows(self):
        return lambda w, p: -np.ones(4)

    def solver(self, options):
        self.full.append(True)
        return "full grid", 4, 4


def _exchange_with(monkeypatch, statuses, ipopt_options=None, options=()):
    """``_exchange`` on one series whose grid rows all hold, every solve a stand-in that ends
    with the next of ``statuses`` at its start; the solves' options and starts, and whether the
    full grid was solved."""
    bounds = ga.GeneBounds.from_ranges(PAPER_RANGES, STEP)
    genes = (bounds.lower + bounds.upper) / 2
    solves, full = [], []
    outcomes = iter(statuses)

    def solve(solver, inequalities, total, genes, bounds, switch_times, window, parameters,
              ipopt_options):
        solves.append((solver, genes.copy()))
        x = gene_refinement._start(genes, bounds, switch_times, window)[0]
        return {"x": x}, {"return_status": next(outcomes), "iter_count": 3}, 0.0

    monkeypatch.setattr(gene_refinement, "_solve", solve)
    gene_refinement._exchange(_StandIn(full), (("ipopt.mu_init", 1e-6), *options),
                              genes, bounds, np.empty(0), (0.0, STEP.duration), np.zeros(1),
                              ipopt_options)
    return solves, bool(full)


def test_a_failed_first_round_is_solved_again_with_the_wider_barrier(monkeypatch):
    solves, full = _exchange_with(monkeypatch, ["Infeasible_Problem_Detected", ocp.ipopt.SUCCESS])
    assert [options["ipopt.mu_init"] for options, _ in solves] == [
        1e-6, gene_refinement.EXCHANGE_MU_INIT]
    assert np.array_equal(solves[0][1], solves[1][1])      # from the same start
    assert not full                                        # every grid row holds: done


def test_a_failed_later_round_or_a_barrier_mu_init_cannot_widen_hands_over(monkeypatch):
    solves, full = _exchange_with(monkeypatch, ["Error_In_Step_Computation",
                                                "Infeasible_Problem_Detected", "unused"])
    assert len(solves) == 3 and full                      # the second try failed too
    solves, full = _exchange_with(monkeypatch, ["Infeasible_Problem_Detected", "unused"],
                                  ipopt_options={"mu_init": 1e-2})
    assert len(solves) == 2 and solves[1][0] == "full grid" and full
    # Ipopt's adaptive barrier ignores mu_init: a second try would be the first again
    solves, full = _exchange_with(monkeypatch, ["Infeasible_Problem_Detected", "unused"],
                                  options=(("ipopt.mu_strategy", "adaptive"),))
    assert len(solves) == 2 and solves[1][0] == "full grid" and full
