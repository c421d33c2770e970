"""The result of one GA run."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ocp.checks import check_int, check_real
from ocp.problem import HoldsProblem, Problem
from ocp.parameters import objective_of
from ocp.solution import sample_trajectory
from ocp.terms import Terms

from .engine import HISTORY_COLUMNS
from .genes import GENE_NAMES, GeneBounds, Polynomials, polynomials


@dataclass(frozen=True, eq=False)
class Result(HoldsProblem):
    """Best individual of a GA run, with its history.

    Attributes
    ----------
    genes : ndarray, shape (8,)
        Best genes in the order :attr:`gene_names` [SI] (fixed genes included).
    gene_names : tuple of str
        :data:`ga.genes.GENE_NAMES`.
    problem : ocp.Problem
        The problem searched (robot, step, cost, height, periodicity, friction sign, the user's
        own cost and constraints), the one given to :func:`ga.optimize`; :attr:`robot`,
        :attr:`step`, :attr:`cost` (by name), :attr:`height`, :attr:`exact_sign`,
        :attr:`periodic_vertical_velocity` and :attr:`terms` read it.
    value : float
        The best fitness: ``J`` of ``cost`` plus the penalty (what the GA ranked).
    energy : float
        ``J_CE = ½ ∫ (τ² + τ_f²) dt`` of the best [N² m² s], on the fitness quadrature.
    torque_change : float
        ``J_TC = ½ ∫ (τ̇² + τ̇_f²) dt`` of the best [N² m² / s] with ``tanh(v / ε)`` friction, or,
        when :attr:`torque_change_cells` is not 0, its finite difference on that many cells
        (the torques of ``J_CE``, docs/model.md §3).
    penalty : float
        ``½ ∫ C dt`` of the best on the fitness grid, in the units of ``cost``'s ``J`` (0 when
        feasible there).
    history : ndarray, shape (G, 4)
        One row per generation: generation, best, mean, std of the cost (penalty included).
    evaluations : int
        Individuals evaluated (children equal to a parent are not).
    wall_time : float
        Wall time of the run [s] (validation and result excluded).
    success : bool
        Every constraint met (``g <= 0``) on the dense check of :attr:`constraint_max`.
    constraint_max : ndarray, shape (9,)
        ``max_t g_i(t)`` on ``dense_check`` equally spaced times, order ``ocp.CONSTRAINTS``,
        each in its own unit (m²/s², m/s², m: docs/model.md §3).
    seed : int
        The seed of the run's generator.
    bounds : GeneBounds
        The gene box [SI]; its fixed genes stay fixed in :func:`ga.refine_genes`.
    population, population_costs : ndarray
        Last population ``(P, 8)`` [SI] and its fitness costs ``(P,)``.
    preset : str
        The name of the run's :class:`ga.GASettings` (``settings.name``, the preset they were
        read from), a label of provenance.
    optimizer : str
        ``"ga"``: the paper's GA (:func:`ga.optimize`); ``"cmaes"``: CMA-ES on the same genes
        and fitness (:func:`ga.optimize_cmaes`), whose ``history`` rows are its iterations and whose
        ``population`` is its last sample.
    custom_cost : float or None
        The integral of the problem's own cost (:class:`ocp.Integrand`), if it has one.
    torque_change_cells : int
        How :attr:`torque_change` was computed (:attr:`ga.QuadratureRule.torque_change_cells`:
        0 its integral); 0 for files from before the option.
    """

    genes: np.ndarray
    gene_names: tuple[str, ...]
    problem: Problem
    value: float
    energy: float
    torque_change: float
    penalty: float
    history: np.ndarray
    evaluations: int
    wall_time: float
    success: bool
    constraint_max: np.ndarray
    seed: int
    bounds: GeneBounds = field(repr=False)
    population: np.ndarray = field(repr=False)
    population_costs: np.ndarray = field(repr=False)
    preset: str = "paper"
    optimizer: str = "ga"
    custom_cost: float | None = None
    torque_change_cells: int = 0

    history_columns = HISTORY_COLUMNS

    def require_integral_torque_change(self, parameter: str, where: str) -> None:
        """Refuse this run where its ``J_TC`` must be the integral an NLP computes (``parameter``
        and ``where`` name the caller's argument and the caller).

        Raises
        ------
        ValueError
            :attr:`torque_change_cells` is not 0.
        """
        if self.torque_change_cells:
            raise ValueError(f"{parameter} = a run whose J_TC is the finite difference "
                             f"(torque_change_cells = {self.torque_change_cells}) is not allowed "
                             f"in {where}: the NLP there integrates J_TC")

    @property
    def exact_sign(self) -> bool:
        """Whether ``J_CE`` used ``sgn`` instead of ``tanh(v / ε)`` (the problem's
        ``friction_sign == "exact"``)."""
        return self.problem.friction_sign == "exact"

    @property
    def terms(self) -> Terms:
        """The problem's own cost and path constraints (:mod:`ocp.terms`)."""
        return self.problem.terms

    @property
    def objective(self) -> float:
        """``J`` of the minimized cost without the penalty: :attr:`energy` [N² m² s],
        :attr:`torque_change` [N² m²/s], or their weighted sum
        (:func:`ocp.parameters.weighted_cost`)."""
        return objective_of(self.cost, self.energy, self.torque_change, self.custom_cost)

    def genes_by_name(self) -> dict[str, float]:
        """``{gene name: value}`` [SI]."""
        return {name: float(value) for name, value in zip(GENE_NAMES, self.genes)}

    def polynomials(self) -> Polynomials:
        """The best trajectory's quintic ``x`` and cubic ``y`` (quartic if
        :attr:`periodic_vertical_velocity`)."""
        return polynomials(self.genes, self.step, self.periodic_vertical_velocity)

    def converged_generation(self, tolerance: float = 0.01) -> int:
        """First generation whose best cost is within ``tolerance`` of the final best.

        Parameters
        ----------
        tolerance : float
            Relative distance to the final best cost, ``>= 0``.

        Returns
        -------
        int
            The generation (1 is the initial population).
        """
        check_real("tolerance", tolerance, 0.0)
        best = self.history[:, 1]
        final = best[-1]
        close = np.abs(best - final) <= tolerance * abs(final)
        return int(self.history[np.argmax(close), 0])

    def states_at(self, t: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """State and jerk of the best trajectory at times ``t``, from its exact polynomials.

        The same interface as :meth:`ocp.Solution.states_at`: the quintic ``x(t)`` and the cubic
        ``y(t)`` (the quartic if :attr:`periodic_vertical_velocity`) of :attr:`genes` and their
        derivatives, evaluated exactly.

        Parameters
        ----------
        t : array_like, shape (K,)
            Times [s] within the step, ``0 <= t <= T`` (up to a relative 1e-12 at the ends).

        Returns
        -------
        state : ndarray, shape (6, K)
            Rows ``x, y`` [m], ``xd, yd`` [m/s] and ``xdd, ydd`` [m/s²].
        jerk : ndarray, shape (2, K)
            Rows ``xddd, yddd`` [m/s³]; ``yddd`` is constant for the cubic ``y``, linear in
            ``t`` for the quartic.

        Raises
        ------
        ValueError
            A time that is not finite or lies outside ``[0, T]`` (the first such time is
            named), or ``t`` of more than one dimension.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.ndim != 1:
            raise ValueError(f"t has shape {t.shape}: pass times of shape (K,)")
        duration = self.step.duration
        slack = 1e-12 * duration
        outside = ~((t >= -slack) & (t <= duration + slack))                 # nan included
        if np.any(outside):
            check_real("t", float(t[np.argmax(outside)]), 0.0, duration, unit="s")
        state, jerk = self.polynomials().states(t)
        return state[0], jerk[0]

    def sample(self, n: int = 2001) -> dict[str, np.ndarray]:
        """Equally spaced samples of the best trajectory, from :meth:`states_at`.

        Parameters
        ----------
        n : int
            Number of samples from ``t = 0`` to ``t = T`` inclusive (at least 2).

        Returns
        -------
        dict of str to ndarray, each shape (n,)
            The fields of :data:`ocp.SAMPLE_FIELDS`: ``t`` [s], ``x, y`` [m], ``xd, yd`` [m/s],
            ``xdd, ydd`` [m/s²], ``ankle_torque``, ``prismatic_torque`` [N m], ``zmp`` [m].
        """
        t = np.linspace(0.0, self.step.duration, check_int("n", n, 2))
        return sample_trajectory(t, *self.states_at(t), self.robot)
