"""Gene bounds and the waypoint polynomials."""

import numpy as np
import pytest

import ga
import ocp
from ga.genes import GENE_NAMES, GeneBounds, polynomials, solve_stacked
from ga.quadrature import gauss_legendre

PAPER_RANGES = ga.GASettings.preset("paper").gene_ranges
"""The paper's ``[genes]``."""

STEP = ocp.Step.paper()


def random_genes(count, seed=0, step=STEP):
    bounds = GeneBounds.from_ranges(PAPER_RANGES, step)
    rng = np.random.default_rng(seed)
    return bounds.lower + rng.random((count, 8)) * (bounds.upper - bounds.lower)


def test_bounds_follow_the_preset_and_scale_with_the_step():
    section = ocp.parameters.load_preset()["genes"]
    bounds = GeneBounds.from_ranges(PAPER_RANGES, STEP).as_dict()
    assert bounds["x1"] == pytest.approx((-STEP.length / 2, 0.0))
    assert bounds["x2"] == pytest.approx((0.0, STEP.length / 2))
    assert bounds["t1"][1] <= STEP.duration / 2 <= bounds["t2"][0]
    assert bounds["y0"] == pytest.approx(tuple(section["y0"]))
    # highest waypoint at most 0.1 m above y0
    assert (bounds["k1"][1] - 1) * bounds["y0"][1] <= 0.1 + 1e-12
    longer = GeneBounds.from_ranges(PAPER_RANGES, STEP.replace(length=0.14, duration=1.6)).as_dict()
    assert longer["x1"] == pytest.approx((-0.07, 0.0))
    assert longer["t2"][1] == pytest.approx(2 * bounds["t2"][1])
    assert longer["xd0"] == pytest.approx(bounds["xd0"])            # L/T unchanged


def test_constant_height_fixes_y0_k1_k2():
    bounds = GeneBounds.from_ranges(PAPER_RANGES, STEP, height=0.125)
    assert bounds.free_names == ("xd0", "x1", "t1", "x2", "t2")
    full = bounds.expand(np.zeros((3, 5)))
    assert np.all(full[:, 0] == 0.125) and np.all(full[:, [3, 6]] == 1.0)


def test_polynomial_conditions_hold_exactly_for_a_whole_population():
    genes = random_genes(200)
    poly = polynomials(genes, STEP)
    assert poly.x.shape == (200, 6) and poly.y.shape == (200, 4)
    T = STEP.duration
    ends, _ = poly.states(np.array([0.0, T]))
    assert np.allclose(ends[:, 0], [-STEP.length / 2, STEP.length / 2], atol=1e-14)
    assert np.allclose(ends[:, 2, 0], genes[:, 1], atol=1e-13)
    assert np.allclose(ends[:, 2, 1], genes[:, 1], atol=1e-13)
    assert np.allclose(ends[:, 1], genes[:, [0]], atol=1e-14)
    waypoints, _ = poly.states(genes[:, [4, 7]])                       # per-individual times
    assert np.allclose(waypoints[:, 0], genes[:, [2, 5]], atol=1e-14)
    assert np.allclose(waypoints[:, 1], genes[:, [0]] * genes[:, [3, 6]], atol=1e-14)


def test_batched_equals_one_at_a_time_and_derivatives_are_consistent():
    genes = random_genes(5, seed=3)
    batch = polynomials(genes, STEP)
    t = np.linspace(0, STEP.duration, 7)
    for i in range(5):
        one = polynomials(genes[i], STEP)
        assert np.array_equal(one.x[0], batch.x[i]) and np.array_equal(one.y[0], batch.y[i])
    h = 1e-5
    state, jerk = batch.states(t[1:-1])
    derivative = (batch.states(t[1:-1] + h)[0] - batch.states(t[1:-1] - h)[0]) / (2 * h)
    assert np.allclose(derivative[:, :4], state[:, 2:], rtol=1e-6, atol=1e-8)
    assert np.allclose(derivative[:, 4:], jerk, rtol=1e-6, atol=1e-6)
    # x is a quintic and y a cubic: y's jerk is constant
    assert np.allclose(jerk[:, 1], jerk[:, 1, :1])


def test_bad_genes_raise():
    genes = random_genes(1)
    genes[0, 4] = genes[0, 7] + 0.01
    with pytest.raises(ValueError, match="t1 < t2"):
        polynomials(genes, STEP)
    with pytest.raises(ValueError, match=r"\(P, 8\)"):
        polynomials(np.zeros((2, 7)), STEP)
    with pytest.raises(ValueError, match="gene y0"):
        GeneBounds(np.r_[1.0, np.zeros(7)], np.zeros(8), np.ones(8, bool))
    with pytest.raises(ValueError, match="missing"):
        GeneBounds.from_ranges({"y0": [0.1, 0.2]}, STEP)
    assert GENE_NAMES == ga.GENE_NAMES == ("y0", "xd0", "x1", "k1", "t1", "x2", "k2", "t2")


def test_stacked_elimination_solves_and_pivots():
    rng = np.random.default_rng(4)
    matrix = rng.normal(size=(200, 6, 6)) + 10 * np.eye(6)      # well conditioned
    values = rng.normal(size=(200, 6, 1))
    solution = solve_stacked(matrix, values)
    residual = np.einsum("pij,pj->pi", matrix, solution) - values[..., 0]
    assert np.max(np.abs(residual)) < 1e-12
    # a zero leading entry needs a row swap (no pivoting would divide by zero)
    swap = np.array([[[0.0, 1.0], [2.0, 3.0]]])
    assert solve_stacked(swap, np.array([[1.0], [8.0]])[None])[0] == pytest.approx([2.5, 1.0])


def test_stacked_elimination_is_the_interpolation_polynomial():
    genes = random_genes(50, seed=6)
    poly = polynomials(genes, STEP, periodic_vertical_velocity=True)
    s = np.column_stack([np.zeros(50), genes[:, 4] / STEP.duration, genes[:, 7] / STEP.duration,
                         np.ones(50)])
    x = np.polynomial.polynomial.polyval(s.T, poly.x.T, tensor=False).T
    assert x[:, [0, 3]] == pytest.approx(np.tile([-STEP.length / 2, STEP.length / 2], (50, 1)))
    assert x[:, 1] == pytest.approx(genes[:, 2], rel=1e-12, abs=1e-15)
    assert x[:, 2] == pytest.approx(genes[:, 5], rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("n", [1, 2, 3, 6, 10, 17])
def test_gauss_legendre_is_exact_to_degree_2n_minus_1(n):
    nodes, weights = gauss_legendre(n)
    assert np.all(np.diff(nodes) > 0) and 0 < nodes[0] and nodes[-1] < 1
    assert nodes + nodes[::-1] == pytest.approx(np.ones(n), abs=1e-15)    # symmetric about 1/2
    for degree in range(2 * n):
        assert np.sum(weights * nodes**degree) == pytest.approx(1 / (degree + 1), rel=1e-13)
    if n <= 6:  # and not to degree 2n (the error falls fast with n)
        assert np.sum(weights * nodes ** (2 * n)) != pytest.approx(1 / (2 * n + 1), rel=1e-9)
    reference, _ = np.polynomial.legendre.leggauss(n)
    assert nodes == pytest.approx((reference + 1) / 2, abs=1e-15)


def test_gauss_legendre_needs_a_point():
    with pytest.raises(ValueError, match="n = 0 is not allowed"):
        gauss_legendre(0)
