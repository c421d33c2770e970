"""GAOT's operators and selection against their definitions (docs/model.md §4)."""

import numpy as np
import pytest

from ga.operators import (Arithmetic, Boundary, Context, Heuristic, MultiNonUniform, NonUniform,
                          Simple, Uniform, matlab_round, pick_index)
from ga.selection import NormalizedGeometric

LOWER = np.array([0.0, -1.0, 10.0, 0.5])
UPPER = np.array([1.0, 1.0, 20.0, 0.6])


def context(costs=(np.nan,), generation=1, generations=50):
    return Context(LOWER, UPPER, np.asarray(costs, float), generation, generations)


def parents(rng, count=2):
    return LOWER + rng.random((count, 4)) * (UPPER - LOWER)


class ScriptedRng:
    """A generator whose uniform draws are given in advance (counts them)."""

    def __init__(self, values):
        self.values, self.used = list(values), 0

    def random(self, size=None):
        if size is None:
            self.used += 1
            return self.values.pop(0)
        count = int(np.prod(size))
        self.used += count
        out = [self.values.pop(0) for _ in range(count)]
        return np.array(out).reshape(size)


def test_matlab_index_picks():
    assert matlab_round(2.5) == 3 and matlab_round(-2.5) == -3 and matlab_round(0.49) == 0
    counts = np.bincount([pick_index(np.random.default_rng(i), 5) for i in range(20000)],
                         minlength=5) / 20000
    assert counts == pytest.approx([1 / 8, 1 / 4, 1 / 4, 1 / 4, 1 / 8], abs=0.015)


def test_arithmetic_crossover():
    rng = np.random.default_rng(1)
    p = parents(rng)
    children = Arithmetic()(ScriptedRng([0.3]), p, context())
    assert np.allclose(children[0], 0.3 * p[0] + 0.7 * p[1])
    assert np.allclose(children[1], 0.7 * p[0] + 0.3 * p[1])


def test_heuristic_crossover_extrapolates_from_the_best_and_retries():
    p = np.array([[0.5, 0.0, 15.0, 0.55], [0.6, 0.1, 16.0, 0.56]])
    # parent 2 has the lower cost: best = p[1], worst = p[0]
    rng = ScriptedRng([0.5])
    c = Heuristic(3)(rng, p, context((2.0, 1.0)))
    assert np.allclose(c[0], p[1] + 0.5 * (p[1] - p[0])) and np.array_equal(c[1], p[1])
    assert rng.used == 1
    # outside the box for the first two draws, inside on the third
    edge = np.array([[0.0, 0.0, 10.0, 0.5], [0.9, 0.5, 19.0, 0.59]])
    rng = ScriptedRng([0.9, 0.8, 0.05])
    c = Heuristic(3)(rng, edge, context((1.0, 0.5)))
    assert rng.used == 3 and np.allclose(c[0], edge[1] + 0.05 * (edge[1] - edge[0]))
    # never inside after 3 retries: c1 = worst, c2 = best
    rng = ScriptedRng([0.9, 0.8, 0.7, 0.6])
    c = Heuristic(3)(rng, edge, context((1.0, 0.5)))
    assert rng.used == 3
    assert np.array_equal(c[0], edge[0]) and np.array_equal(c[1], edge[1])
    # ties: GAOT's p1 > p2 test picks the second parent as best
    c = Heuristic(3)(ScriptedRng([0.0]), edge, context((1.0, 1.0)))
    assert np.array_equal(c[1], edge[1])
    with pytest.raises(ValueError, match="retries"):
        Heuristic(0)


def test_simple_crossover_swaps_tails_after_the_cut():
    p = np.array([[1.0, 2, 3, 4], [5.0, 6, 7, 8]])
    for u, cut in ((0.0, 1), (0.26, 2), (0.99, 3)):
        c = Simple()(ScriptedRng([u]), p, context())
        assert np.array_equal(c[0], np.r_[p[0, :cut], p[1, cut:]])
        assert np.array_equal(c[1], np.r_[p[1, :cut], p[0, cut:]])


def test_boundary_and_uniform_mutation_change_one_gene():
    p = np.array([[0.5, 0.0, 15.0, 0.55]])
    c = Boundary()(ScriptedRng([0.5, 0.2]), p, context())           # gene round(1.5) = 2, lower
    assert np.array_equal(c, [[0.5, 0.0, 10.0, 0.55]])
    c = Boundary()(ScriptedRng([0.0, 0.7]), p, context())           # gene 0, upper
    assert np.array_equal(c, [[1.0, 0.0, 15.0, 0.55]])
    c = Uniform()(ScriptedRng([0.99, 0.25]), p, context())          # gene 3 redrawn
    assert np.allclose(c, [[0.5, 0.0, 15.0, 0.525]])
    assert np.array_equal(p, [[0.5, 0.0, 15.0, 0.55]])               # parents untouched


def test_non_uniform_mutation_formula_and_shrinking_step():
    p = np.array([[0.5, 0.0, 15.0, 0.55]])
    # gene 1 (u = 0.3 -> round(0.9) = 1), up (round(0.6) = 1), step (1 - 0)(0.5 (1 - 10/50))^3
    c = NonUniform(3)(ScriptedRng([0.3, 0.6, 0.5]), p, context(generation=10))
    assert c[0, 1] == pytest.approx(0.0 + 1.0 * (0.5 * 0.8) ** 3)
    c = NonUniform(3)(ScriptedRng([0.3, 0.2, 0.5]), p, context(generation=10))   # down
    assert c[0, 1] == pytest.approx(0.0 - 1.0 * (0.5 * 0.8) ** 3)
    # mean step shrinks with the generation, to 0 at G = G_max
    rng = np.random.default_rng(0)
    steps = []
    for generation in (1, 25, 45, 50):
        moves = [np.abs(NonUniform(3)(rng, p, context(generation=generation)) - p).sum()
                 for _ in range(2000)]
        steps.append(np.mean(moves))
    assert steps[0] > steps[1] > steps[2] > steps[3] == 0.0
    # the expectation of (U (1 - r))^3 is (1 - r)^3 / 4: ratio of generations 1 and 25
    assert steps[1] / steps[0] == pytest.approx((0.5 / 0.98) ** 3, rel=0.15)


def test_multi_non_uniform_moves_every_gene_within_bounds():
    p = np.array([[0.5, 0.0, 15.0, 0.55]])
    draws = [0.7, 0.2, 0.9, 0.1] + [0.5] * 4                         # directions, then steps
    c = MultiNonUniform(3)(ScriptedRng(draws), p, context(generation=1, generations=2))
    f = (0.5 * 0.5) ** 3
    assert np.allclose(c[0], [0.5 + 0.5 * f, 0.0 - 1.0 * f, 15.0 + 5.0 * f, 0.55 - 0.05 * f])


@pytest.mark.parametrize("operator", [Arithmetic(), Heuristic(3), Simple(), Boundary(), Uniform(),
                                      NonUniform(3), MultiNonUniform(3)])
def test_every_operator_keeps_the_bounds(operator):
    rng = np.random.default_rng(7)
    for generation in range(1, 50, 7):
        for _ in range(200):
            p = parents(rng, operator.arity)
            children = operator(rng, p, context(rng.random(operator.arity), generation))
            assert children.shape == p.shape
            assert np.all(children >= LOWER) and np.all(children <= UPPER)


def test_normalized_geometric_probabilities():
    costs = np.array([3.0, 1.0, 2.0, 5.0, 4.0])
    selection = NormalizedGeometric(0.08)
    assert list(selection.ranks(costs)) == [3, 1, 2, 5, 4]
    q = 0.08
    scale = q / (1 - (1 - q) ** 5)
    expected = scale * (1 - q) ** (np.array([3, 1, 2, 5, 4]) - 1)
    assert np.allclose(selection.probabilities(costs), expected)
    assert selection.probabilities(costs).sum() == pytest.approx(1.0)
    rng = np.random.default_rng(3)
    draws = np.concatenate([selection(rng, costs) for _ in range(20000)])
    frequency = np.bincount(draws, minlength=5) / draws.size
    assert frequency == pytest.approx(expected, abs=0.005)
    chosen = selection(rng, costs)
    assert np.all(np.diff(chosen) >= 0)                               # GAOT's sorted walk
    # ties: the later individual ranks better
    assert list(selection.ranks(np.array([1.0, 1.0]))) == [2, 1]
    with pytest.raises(ValueError, match="q"):
        NormalizedGeometric(1.5)
    with pytest.raises(ValueError, match="nan"):
        selection(rng, np.array([1.0, np.nan]))
