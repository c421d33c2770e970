"""The GA's fitness: ``J_CE`` or ``J_TC`` of the waypoint polynomials plus the penalty ``½ ∫ C dt``.

Every physical quantity comes from the one CasADi model of :mod:`ocp.model` (``energy_rate``,
``torque_change_rate`` and ``constraints`` outputs), evaluated on the quadrature grid of
:mod:`ga.quadrature`; :mod:`ga.kernel` fuses the grid and the model of one individual into one
CasADi function, mapped over the whole batch in one call (compiled by :mod:`ga.compiled` where a
C compiler is found):

    J_CE = ½ ∫₀ᵀ (τ² + τ_f²) dt,    J_TC = ½ ∫₀ᵀ (τ̇² + τ̇_f²) dt    (docs/model.md §3)

The penalty follows the paper's form (``C = 0`` when every constraint holds, ``c`` otherwise):
``C(t) = c × (number of constraints of ocp.CONSTRAINTS violated at t)``, integrated on the same
grid, so an infeasible individual pays ``½ c`` per second of violation and per constraint.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, Mapping

import numpy as np

from ocp.checks import check_flag, check_real
from ocp.interrupts import stop_on_interrupt
from ocp.model import JERK, STATE, Model, model
from ocp.parameters import COSTS, Robot, Step, check_problem, objective_of
from ocp.terms import NO_TERMS, Terms

from .genes import GENE_NAMES, Polynomials, polynomials
from .kernel import batch_kernel, derivative_coefficients, settings_vector
from .quadrature import QuadratureRule, grid

CHUNK = 64
"""Individuals per mapped model call of :func:`evaluate_model` (smaller batches are padded to a
power of two, so only a few mapped functions are ever built, each cached by
:meth:`ocp.Model.mapped`), and per task when :class:`ga.Problem` has an executor."""


@dataclass(frozen=True)
class FitnessValues:
    """Fitness of ``P`` individuals (shape ``(P,)`` each).

    ``energy`` and ``torque_change`` are named after :data:`ocp.COSTS`, so ``getattr(values,
    cost)`` is ``J`` of ``cost``.

    Attributes
    ----------
    cost : ndarray
        The minimized value: ``J`` of the chosen cost plus the penalty.
    energy : ndarray
        ``J_CE`` [N² m² s], with ``sgn`` when ``exact_sign`` else ``tanh(v / ε)``.
    torque_change : ndarray
        ``J_TC`` [N² m² / s], always with the smooth ``tanh(v / ε)`` (docs/model.md §3).
    penalty : ndarray
        ``½ ∫ C dt`` on the fitness grid.
    violation : ndarray
        Largest constraint value ``max g`` on the fitness grid (``<= 0``: feasible there).
    custom : ndarray
        ``∫ L dt`` of the problem's own :class:`ocp.terms.Integrand` (zeros without one).
    """

    cost: np.ndarray
    energy: np.ndarray
    torque_change: np.ndarray
    penalty: np.ndarray
    violation: np.ndarray
    custom: np.ndarray

    @classmethod
    def concatenate(cls, parts: list["FitnessValues"]) -> "FitnessValues":
        """Join the values of consecutive batches.

        Parameters
        ----------
        parts : list of FitnessValues
            Values of consecutive batches of individuals.

        Returns
        -------
        FitnessValues
            One entry per individual of all the batches, in order.
        """
        return cls(**{spec.name: np.concatenate([getattr(p, spec.name) for p in parts])
                      for spec in fields(cls)})


def _padded(count: int) -> int:
    """Next power of two ``>= count`` (batches up to :data:`CHUNK`)."""
    return 1 << max(count - 1, 0).bit_length()


def evaluate_model(model_: Model, state: np.ndarray, jerk: np.ndarray, robot: Robot,
                   outputs: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The model's outputs at ``(P, ·, K)`` points, in chunks of :data:`CHUNK` individuals.

    Parameters
    ----------
    model_ : ocp.model.Model
        The model (friction argument and sign).
    state : ndarray, shape (P, 6, K)
        ``x, y`` [m], ``xd, yd`` [m/s], ``xdd, ydd`` [m/s²] of ``P`` individuals at ``K`` points.
    jerk : ndarray, shape (P, 2, K)
        ``xddd, yddd`` [m/s³].
    robot : Robot
        The robot's numbers.
    outputs : tuple of str
        Names of :data:`ocp.OUTPUTS` to return.

    Returns
    -------
    dict of str to ndarray
        Each output as ``(P, K)``; ``constraints`` as ``(P, 9, K)``.
    """
    count, _, points = state.shape
    vector = robot.vector()
    names = list(model_.point.name_out())
    parts: dict[str, list[np.ndarray]] = {name: [] for name in outputs}
    with stop_on_interrupt():  # CasADi turns Ctrl-C into a SystemError: raise it as such
        for begin in range(0, count, CHUNK):
            size = min(CHUNK, count - begin)
            padded = _padded(size)
            block_state = np.empty((len(STATE), padded * points))
            block_jerk = np.empty((len(JERK), padded * points))
            block_state[:, : size * points] = state[begin:begin + size].transpose(1, 0, 2).reshape(
                len(STATE), -1)
            block_jerk[:, : size * points] = jerk[begin:begin + size].transpose(1, 0, 2).reshape(
                len(JERK), -1)
            if padded > size:                      # repeat the last point: harmless and finite
                block_state[:, size * points:] = block_state[:, size * points - 1:size * points]
                block_jerk[:, size * points:] = block_jerk[:, size * points - 1:size * points]
            values = model_.mapped(padded * points)(block_state, block_jerk, vector)
            for name in outputs:
                value = np.asarray(values[names.index(name)])[:, : size * points]
                if value.shape[0] == 1:
                    parts[name].append(value.reshape(size, points))
                else:
                    parts[name].append(
                        value.reshape(value.shape[0], size, points).transpose(1, 0, 2))
    return {name: np.concatenate(chunks) for name, chunks in parts.items()}


@dataclass(frozen=True)
class Fitness:
    """Fitness of gene vectors for one step, robot and cost (picklable, for process pools).

    Parameters
    ----------
    step : Step
        Step length and time.
    robot : Robot
        Robot; ``robot.friction`` and ``robot.friction_smoothing`` select the model.
    cost : str
        Minimize ``J_CE`` (``"energy"``), ``J_TC`` (``"torque_change"``), a
        :func:`ocp.parameters.weighted_cost`, or (named ``terms.cost.name``) the problem's own.
    rule : QuadratureRule
        The fitness grid, and how ``J_TC`` is computed (its integral, or a finite difference:
        :attr:`ga.QuadratureRule.torque_change_cells`).
    penalty : float
        ``c`` of ``C(t) = c × (violated constraints at t)`` [cost units per second].
    exact_sign : bool
        Use ``sgn`` in ``J_CE`` (``J_TC``'s integral always uses ``tanh(v / ε)``, docs/model.md
        §3; its finite difference takes ``J_CE``'s torques).
    periodic_vertical_velocity : bool
        ``y(t)`` is the quartic with ``ẏ(0) = ẏ(T)`` instead of the cubic (docs/model.md §4).
    terms : Terms
        The problem's own cost (minimized when there is one) and path constraints (penalized
        like the model's), :mod:`ocp.terms`.
    """

    step: Step
    robot: Robot
    cost: str
    rule: QuadratureRule
    penalty: float
    exact_sign: bool = False
    periodic_vertical_velocity: bool = False
    terms: Terms = NO_TERMS
    _robot_vector: np.ndarray = field(init=False, repr=False, compare=False)
    _settings: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        own = self.terms.cost is not None and self.cost == self.terms.cost.name
        check_problem(self.step, self.robot, "energy" if own else self.cost, None)
        object.__setattr__(self, "penalty",
                           check_real("penalty", self.penalty, 0.0, np.inf, high_open=True))
        object.__setattr__(self, "exact_sign", check_flag("exact_sign", self.exact_sign))
        object.__setattr__(self, "periodic_vertical_velocity",
                           check_flag("periodic_vertical_velocity",
                                      self.periodic_vertical_velocity))
        object.__setattr__(self, "_robot_vector", self.robot.vector())
        object.__setattr__(self, "_settings", settings_vector(
            self.step.duration, self.rule.switch_width, self.rule.max_window))

    @classmethod
    def from_config(cls, step: Step, robot: Robot, cost: str, config: Mapping[str, Any],
                    exact_sign: bool = False, periodic_vertical_velocity: bool = False,
                    ) -> "Fitness":
        """From the ``[ga]`` section of a preset (``penalty`` and the quadrature keys).

        Parameters
        ----------
        step, robot : Step, Robot
            The problem.
        cost : {"energy", "torque_change"}
            Minimize ``J_CE`` or ``J_TC``.
        config : mapping
            The ``[ga]`` section (``load_preset(preset)["ga"]``).
        exact_sign : bool
            ``sgn`` in ``J_CE``.
        periodic_vertical_velocity : bool
            The quartic ``y(t)`` with ``ẏ(0) = ẏ(T)``.

        Returns
        -------
        Fitness
        """
        return cls(step, robot, cost, QuadratureRule.from_config(config),
                   float(config["penalty"]), exact_sign, periodic_vertical_velocity)

    def grid(self, poly: Polynomials) -> tuple[np.ndarray, np.ndarray]:
        """Fitness grid of the trajectories (:func:`ga.quadrature.grid`).

        Parameters
        ----------
        poly : Polynomials
            ``P`` trajectories.

        Returns
        -------
        t, w : ndarray, shape (P, K)
            Nodes and weights [s].
        """
        return grid(poly, self.robot.friction, self.robot.friction_smoothing, self.rule)

    def __call__(self, genes: np.ndarray) -> FitnessValues:
        """Evaluate full gene vectors.

        Parameters
        ----------
        genes : ndarray, shape (P, 8)
            Gene order :data:`ga.genes.GENE_NAMES` [SI].

        Returns
        -------
        FitnessValues
        """
        return self.evaluate(genes)

    def evaluate(self, genes: np.ndarray, compile_: bool = True) -> FitnessValues:
        """Evaluate full gene vectors with the compiled or the interpreted kernel.

        The polynomials are solved in numpy (:func:`ga.genes.polynomials`), everything else is
        one call of :func:`ga.kernel.batch_kernel` for the whole batch.

        Parameters
        ----------
        genes : ndarray, shape (P, 8)
            Gene order :data:`ga.genes.GENE_NAMES` [SI].
        compile_ : bool
            ``True`` (what ``__call__`` does): compiled code where a C compiler is found
            (:mod:`ga.compiled`); ``False``: CasADi's VM. Both give the same numbers to round-off.

        Returns
        -------
        FitnessValues
        """
        genes = np.atleast_2d(np.asarray(genes, dtype=float))
        if genes.ndim != 2 or genes.shape[1] != len(GENE_NAMES):
            raise ValueError(f"genes has shape {genes.shape}: expected (P, 8)")
        poly = polynomials(genes, self.step, self.periodic_vertical_velocity)
        # CasADi swallows Ctrl-C while it builds (or compiles) the kernel and turns it into a
        # SystemError while it runs: both are raised as KeyboardInterrupt
        with stop_on_interrupt():
            function = batch_kernel(self.robot.friction, self.exact_sign,
                                    self.periodic_vertical_velocity, self.rule.points,
                                    self.rule.detect, genes.shape[0], compile_, self.terms,
                                    self.rule.torque_change_cells)
            rows = np.asarray(function(
                derivative_coefficients(poly.x).T, derivative_coefficients(poly.y).T,
                self._robot_vector, self._settings))
        energy, torque_change, violated_time, violation = rows[:4]
        custom = rows[4] if self.terms else np.zeros_like(energy)
        penalty = 0.5 * self.penalty * violated_time
        integrals = dict(zip(COSTS, (energy, torque_change)))
        objective = objective_of(self.cost, energy, torque_change,
                                 custom if self.terms.cost is not None else None)
        return FitnessValues(cost=objective + penalty, **integrals, penalty=penalty,
                             violation=violation, custom=custom)


def dense_constraints(genes: np.ndarray, step: Step, robot: Robot, samples: int,
                      periodic_vertical_velocity: bool = False, *, exact_sign: bool = False,
                      terms: Terms = NO_TERMS) -> np.ndarray:
    """Largest value of each constraint on ``samples`` equally spaced times (ends included).

    Parameters
    ----------
    genes : ndarray, shape (8,) or (P, 8)
        Full gene vectors, order :data:`ga.GENE_NAMES` [SI].
    step, robot : Step, Robot
        The problem.
    samples : int
        Number of times from 0 to ``T`` [s], ends included.
    periodic_vertical_velocity : bool
        ``y(t)`` is the quartic with ``ẏ(0) = ẏ(T)`` (:func:`ga.genes.polynomials`).
    exact_sign : bool
        The friction's sign in the motor-torque limits: ``sgn(v)``, else ``tanh(v / ε)``.
    terms : Terms
        The problem's own path constraints, checked after the model's (:mod:`ocp.terms`).

    Returns
    -------
    ndarray, shape (P, 9 + own constraints)
        ``max_t g_i(t)`` in the order of :data:`ocp.CONSTRAINTS`, each in its own unit (m²/s²,
        m/s², m: docs/model.md §3), then the problem's own; all ``<= 0`` means feasible.
    """
    poly = polynomials(np.atleast_2d(genes), step, periodic_vertical_velocity)
    t = np.linspace(0.0, step.duration, samples)
    state, jerk = poly.states(t)
    values = evaluate_model(model(robot.friction, exact_sign, terms), state, jerk, robot,
                            ("constraints",))
    return values["constraints"].max(axis=2)


__all__ = ["Fitness", "FitnessValues", "dense_constraints", "evaluate_model"]
