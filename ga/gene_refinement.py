"""Gradient-based refinement of a GA result over the same genes (CasADi + Ipopt).

The NLP has the GA's parameterization and model: decision variables are the evolved genes (in the
same box) and the times ``t_s`` of the friction switches found at the start point; the quintic and
the cubic (or, for a result with a periodic ``ẏ``, the quartic: the same polynomial class as the
GA's) are solved symbolically (``casadi.solve`` on the same conditions as
:func:`ga.genes.interpolation_conditions`), the cost is the GA's quadrature (same break points
``0, T, t_s ± Δ_s, t_s`` and Gauss-Legendre points, now functions of the variables, with
``q(t_s) = 0`` imposed and the break points kept in order), and the path constraints of
``ocp.CONSTRAINTS`` are imposed exactly on ``refine_constraint_points`` equally spaced times
instead of penalized (:class:`ga.smooth_refinement.SmoothNLP`). Derivatives are exact (SX
graph, Ipopt with the exact Hessian). Each NLP, smooth or with the exact sign, is a
:class:`ga.working_set.RefinementNLP`, solved on a working set of its grid first
(:func:`_exchange`, docs/model.md §12): the result is a KKT point of the full grid's NLP.

If the switch structure at the optimum differs from the start's (a switch appeared, vanished or
two break points met), the NLP is rebuilt from there, up to ``refine_rounds`` times. The reported
``J`` is always re-evaluated with the GA's :class:`ga.fitness.Fitness` (same sign, same polynomials), so
the two numbers are comparable.

**Exact sign.** For a result with ``exact_sign`` and the cost ``J_CE``, the NLP is not the
smooth one: it minimizes the exact ``J_CE`` over phases of fixed friction sign whose switch
times are variables, with ``σ q ≥ 0`` imposed inside each phase and the phases re-detected
between rounds (:mod:`ga.phase_refinement`, docs/model.md §12); no ``ε`` continuation runs.
``success`` then also requires that the refined genes' own phases (detected on a dense grid)
are those the last round solved with. :attr:`GeneRefinement.objective` (and
``start_objective``) is then the exact-friction problem's ``J_CE``, the phase's sign also where
the walk creeps (``|v| ≤`` ``ga.phase_refinement.CREEP_VELOCITY``), by an independent quadrature
of the detected phases; :attr:`GeneRefinement.fitness_objective` is the GA's ``sgn`` fitness of
the same genes, which takes ``sgn`` of the creep's dips of ~1e-8 m/s where its grid finds them
(a few per cent higher where that happens). A trajectory at rest throughout
(``|v|`` within the band everywhere, e.g. the paper's friction argument at a constant height)
is one phase of sign 0: no friction acts.

Why the phase NLP and not the smooth NLP with its result re-evaluated by ``sgn``: on the
consistent problem the smooth NLP's last stages (``tanh(v / 1e-3)`` while the optimum creeps at
``v ≈ 0``) leave the switch equations and send Ipopt into its restoration phase, at seconds per
iteration, until :data:`MAX_CPU_TIME` (docs/model.md §12). The phase NLP is a local method from
the start's phase order: on the paper's problem with ``exact_sign`` it can end above the ``sgn``
score of the smooth NLP's genes (another local optimum, reached through the smoothing).
``J_TC`` keeps the smooth NLP and is always smooth (docs/model.md §3).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ocp import ipopt
from ocp.model import friction_acts, imposed_constraints
from ocp.parameters import check_problem, cost_weights, objective_of

from .fitness import Fitness, dense_constraints
from .genes import polynomials, y_degree
from .phase_refinement import DETECT_SAMPLES, PhaseNLP, phase_energy, phase_parameters, phases
from .quadrature import QuadratureRule, switch_slots
from .result import Result
from .settings import GASettings, RefinementSettings
from .smooth_refinement import SmoothNLP, structure
from .working_set import RefinementNLP, dropped_violation, select, slot_fractions

ACCEPTED = (ipopt.SUCCESS, "Solved_To_Acceptable_Level")
"""Ipopt statuses whose point is kept (a failed round leaves the genes where they were)."""

WORKING_SET_SLOTS = 16
"""Grid points per series (one path constraint, or the friction's sign, in one phase) that the
working set of a refinement NLP (phase or smooth) imposes first (:func:`_exchange`,
:mod:`ga.working_set`)."""

EXCHANGE_ROUNDS = 16
"""Working-set rounds of one phase structure before the full grid's NLP takes over. The sign
condition's violated stretches shrink by 5 to 10 times a round (one row added at each peak):
from a short GA run's best, 9 rounds (docs/model.md §12)."""

EXCHANGE_TOLERANCE = 1e-9
"""How far [SI units of the row] a grid row left out of the working set may exceed the imposed
rows of its series (and zero) and not be added: the solver's own accuracy on the imposed rows
(the creep's ``σ q`` dips of ~1e-11 m²/s), three orders below ``[ga] refine_tolerance``."""

EXCHANGE_MU_INIT = 1e-4
"""Ipopt's ``mu_init`` in the working-set rounds after the first (the first keeps the start's
warm ``1e-6``): such a round starts at the last round's optimum, where the rows just added are
violated; from ``1e-6`` Ipopt's steps stall there (500 iterations without convergence on a
short consistent GA run's best). A first round that fails from ``1e-6`` with Ipopt's
monotone barrier (its default; the adaptive one ignores ``mu_init``) is solved again with it,
on the same slots from the same start."""

EXCHANGE_ACTIVE = 1e-6
"""An imposed row within this much [SI units of the row] of zero holds the solution: it stays
in the working set for the rounds after."""

MAX_CPU_TIME = 60.0
"""Ipopt's ``max_cpu_time`` per solve [s], a guard only: a solve of these NLPs takes a few
seconds, but one that enters Ipopt's restoration phase can make MUMPS reallocate its workspace at
every iteration, and then runs for hours (the consistent problem with the quartic ``y``). That
solve ends with ``Maximum_CpuTime_Exceeded`` and its round
keeps the genes it started from. ``ipopt_options={"max_cpu_time": ...}`` overrides it."""


@dataclass(frozen=True)
class GeneRefinement:
    """A local optimum near a GA result.

    Attributes
    ----------
    genes : ndarray, shape (8,)
        Refined genes, order :data:`ga.genes.GENE_NAMES` [SI].
    cost : str
        ``"energy"`` or ``"torque_change"``.
    objective : float
        ``J`` of ``cost`` at :attr:`genes` (N² m² s for ``J_CE``, N² m²/s for ``J_TC``): by the
        GA's fitness quadrature (``tanh(v / ε)``; ``J_TC`` always smooth), except for an
        exact-sign ``J_CE``, which is the exact-friction problem's own: the friction's sign
        fixed per detected phase, also where the walk creeps
        (:func:`ga.phase_refinement.phase_energy`, docs/model.md §12).
    start_objective : float
        ``J`` of ``cost`` at the start genes, the same way.
    energy, torque_change : float
        ``J_CE`` [N² m² s] (as :attr:`objective` for an exact-sign ``J_CE``) and ``J_TC``
        [N² m² / s] at :attr:`genes`.
    nlp_objective : float
        ``J`` as the NLP computed it: equal to :attr:`objective` up to the quadrature's
        round-off (and, with exact sign, to Ipopt's tolerance on the switch times).
    status : str
        Ipopt's return status of the last round.
    success : bool
        Ipopt returned ``Solve_Succeeded``, every constraint holds on the dense check to
        ``[ga] refine_tolerance`` (the NLP imposes them on a coarser grid; with the exact sign,
        the motor-torque limits take ``sgn``), and, for an exact-sign ``J_CE``, the refined
        genes' own friction phases are the ones the last round solved with.
    iterations : int
        Ipopt iterations over all rounds.
    rounds : int
        NLPs solved over the ``ε`` continuation: one per stage, more where the switch structure
        changed (exact sign: one per phase structure).
    constraint_max : ndarray, shape (9,)
        ``max_t g_i`` on ``[ga] dense_check`` equally spaced times, order ``ocp.CONSTRAINTS``
        (m²/s², m/s², m).
    solve_time : float
        Wall time of the Ipopt solves [s].
    exact_sign : bool
        The reported ``J_CE`` uses ``sgn`` (the start's :attr:`ga.Result.exact_sign`; its NLP
        is the phase NLP, see the module's docstring).
    periodic_vertical_velocity : bool
        ``y`` is the quartic with ``ẏ(0) = ẏ(T)`` (the start's), in the NLP and the report.
    fitness_objective : float
        ``J`` of ``cost`` at :attr:`genes` by the GA's fitness (with ``sgn`` if
        :attr:`exact_sign`): the number the GA would give these genes. For an exact-sign
        ``J_CE`` it exceeds :attr:`objective` where ``sgn`` of the creep's dips of ~1e-8 m/s
        reverses the friction; ``nan`` when read from a version-1 file without it.
    """

    genes: np.ndarray
    cost: str
    objective: float
    start_objective: float
    energy: float
    torque_change: float
    nlp_objective: float
    status: str
    success: bool
    iterations: int
    rounds: int
    constraint_max: np.ndarray
    solve_time: float
    exact_sign: bool = False
    periodic_vertical_velocity: bool = False
    fitness_objective: float = float("nan")

    @property
    def improvement(self) -> float:
        """``1 − J / J_start``: how far above the local optimum the start was (relative)."""
        return 1.0 - self.objective / self.start_objective


def _start(genes: np.ndarray, bounds: Any, switch_times: np.ndarray,
           window: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The variables' start (the free genes, then the switch times, clipped into their box) and
    their bounds ``lbx``, ``ubx`` (each switch bounded to ``window`` [s])."""
    lbx = np.concatenate([bounds.free_lower, np.full(len(switch_times), window[0])])
    ubx = np.concatenate([bounds.free_upper, np.full(len(switch_times), window[1])])
    return np.clip(np.concatenate([genes[bounds.free], switch_times]), lbx, ubx), lbx, ubx


def _solve(solver: Any, inequalities: int, total: int, genes: np.ndarray, bounds: Any,
           switch_times: np.ndarray, window: tuple[float, float], parameters: np.ndarray,
           ipopt_options: Mapping[str, Any] | None) -> tuple[Any, dict[str, Any], float]:
    """One Ipopt solve from ``genes`` and ``switch_times`` (:func:`_start`); rows ``g <= 0``
    then ``g = 0``. Returns the solution, Ipopt's stats and the wall time."""
    x0, lbx, ubx = _start(genes, bounds, switch_times, window)
    lbg = np.concatenate([np.full(inequalities, -np.inf), np.zeros(total - inequalities)])
    began = time.perf_counter()
    solution, stats = ipopt.run(solver, ipopt_options, x0=x0, p=parameters, lbx=lbx, ubx=ubx,
                                lbg=lbg, ubg=np.zeros(total))
    return solution, stats, time.perf_counter() - began


def _exchange(nlp: RefinementNLP, options: tuple[tuple[str, Any], ...], genes: np.ndarray,
              bounds: Any, switch_times: np.ndarray, window: tuple[float, float],
              parameters: np.ndarray, ipopt_options: Mapping[str, Any] | None
              ) -> tuple[Any, dict[str, Any], float]:
    """A refinement NLP solved on a working set of its grid (the exchange method,
    :mod:`ga.working_set`): ``nlp.screened(capacity)`` (the NLP on ``capacity`` slots per
    series of ``nlp.series()``) on :data:`WORKING_SET_SLOTS` slots, from ``genes`` and
    ``switch_times``, again with the grid rows (``nlp.grid_rows()``) that exceed the imposed
    ones added, until none does; the full grid's solver (``nlp.solver(options)``) from where
    that stops after :data:`EXCHANGE_ROUNDS` rounds, or from the last round's optimum when a
    round fails (a failed first round is solved again first, with :data:`EXCHANGE_MU_INIT`).
    When a series' kept and added points outgrow the slots, every series gets twice as many
    (another build of the screened NLP). Returns as :func:`_solve`, the iterations and wall
    time of every solve summed."""
    rows_of, series = nlp.grid_rows(), nlp.series()
    free_count = int(bounds.free.sum())
    values = np.asarray(rows_of(_start(genes, bounds, switch_times, window)[0],
                                parameters)).ravel()
    capacity = WORKING_SET_SLOTS
    forced = [np.empty(0, dtype=int) for _ in series]
    chosen = select(values, series, capacity)
    iterations, elapsed_total = 0, 0.0
    own_barrier = bool({"mu_init", "ipopt.mu_init"} & set(ipopt_options or {}))
    # mu_init sets the monotone barrier only (Ipopt's adaptive one ignores it): only there
    # is a failed first round worth solving again with the wider one
    retry = not own_barrier and dict(options).get("ipopt.mu_strategy", "monotone") == "monotone"
    for round_ in range(EXCHANGE_ROUNDS):
        screened, inequalities, total = nlp.screened(capacity)
        # a later round starts where the rows just added are violated: a wider barrier
        later = round_ > 0 and not own_barrier
        round_options = {**dict(options), **({"ipopt.mu_init": EXCHANGE_MU_INIT} if later
                                             else {})}
        solution, stats, elapsed = _solve(
            screened.solver(round_options), inequalities, total, genes, bounds, switch_times,
            window, np.concatenate([parameters, slot_fractions(series, chosen)]), ipopt_options)
        iterations += int(stats["iter_count"])
        elapsed_total += elapsed
        if stats["return_status"] not in ACCEPTED:
            if round_ == 0 and retry:
                continue    # the same slots from the same start, with the wider barrier
            break           # the full grid from the last round's optimum (or the start)
        x = np.asarray(solution["x"]).ravel()
        genes = bounds.expand(x[:free_count])
        switch_times = x[free_count:]
        values = np.asarray(rows_of(x, parameters)).ravel()
        violated = dropped_violation(values, series, chosen, EXCHANGE_TOLERANCE)
        if not any(v.size for v in violated):
            return solution, {**stats, "iter_count": iterations}, elapsed_total
        # kept: the rows added before, the imposed rows that hold the solution, the violated
        forced = [np.union1d(np.union1d(f, c[values[one.rows[c]] >= -EXCHANGE_ACTIVE]), v)
                  for f, c, v, one in zip(forced, chosen, violated, series)]
        while capacity < max(f.size for f in forced):
            capacity *= 2       # the kept rows only grow: the rounds cannot cycle
        chosen = select(values, series, capacity, forced)
    solver, inequalities, total = nlp.solver(options)
    solution, stats, elapsed = _solve(solver, inequalities, total, genes, bounds, switch_times,
                                      window, parameters, ipopt_options)
    return (solution, {**stats, "iter_count": iterations + int(stats["iter_count"])},
            elapsed_total + elapsed)


@dataclass(frozen=True)
class _Rounds:
    """The NLPs solved from a start: the genes of the last accepted solution (the start's if
    none), the last status, ``J`` as the last accepted NLP computed it, the iterations, NLPs
    and solve time summed, and whether the solution's friction signs are its own."""

    genes: np.ndarray
    status: str
    nlp_objective: float
    iterations: int
    rounds: int
    solve_time: float
    verified: bool


def _solver_options(refinement: RefinementSettings, ipopt_options: Mapping[str, Any] | None
                    ) -> tuple[tuple[str, Any], ...]:
    """The ``nlpsol`` options of every solve, sorted: quiet, the refinement's iteration limit
    and tolerance, :data:`MAX_CPU_TIME`, a warm start, then ``ipopt_options``. The GA's best
    often sits on gene bounds: the interior point method starts there, not pushed inward, and
    with a small barrier."""
    options = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
               "ipopt.max_iter": refinement.refine_max_iter,
               "ipopt.tol": refinement.refine_ipopt_tol, "ipopt.mu_init": 1e-6,
               "ipopt.bound_push": 1e-9, "ipopt.bound_frac": 1e-9,
               "ipopt.max_cpu_time": MAX_CPU_TIME}
    options.update({(k if "." in k or k == "print_time" else f"ipopt.{k}"): v
                    for k, v in (ipopt_options or {}).items()})
    return tuple(sorted(options.items()))


def _accepted_genes(solution: Any, bounds: Any) -> np.ndarray:
    """The full genes of a solution; Ipopt relaxes bounds by ~1e-8: clipped back into the
    gene box."""
    free = np.asarray(solution["x"]).ravel()[:int(bounds.free.sum())]
    return np.clip(bounds.expand(free), bounds.lower, bounds.upper)


def _smooth_rounds(genes: np.ndarray, start: Result, cost: str, rule: QuadratureRule,
                   refinement: RefinementSettings, options: tuple[tuple[str, Any], ...],
                   ipopt_options: Mapping[str, Any] | None, scale: float) -> _Rounds:
    """The smooth NLP (``tanh(v / ε)``, ga/smooth_refinement.py) from ``genes`` over the ``ε``
    continuation: per stage, up to ``refine_rounds`` NLPs, a new one where the switch
    structure changed. Its friction signs are its own (``verified``)."""
    step, robot, bounds = start.step, start.robot, start.bounds
    periodic = bool(start.periodic_vertical_velocity)
    free = tuple(bool(f) for f in bounds.free)
    target = robot.friction_smoothing
    stages = [float(e) for e in refinement.refine_continuation if e > target] + [target]
    if not friction_acts(robot):
        stages = [target]
    status, nlp_objective, iterations, rounds, solve_time = "not run", float("nan"), 0, 0, 0.0
    slots = switch_slots(robot.friction, y_degree(periodic))
    constraints = imposed_constraints(robot)
    margin = rule.max_window * step.duration
    window = (-margin, step.duration + margin)
    for epsilon in stages:
        parameters = phase_parameters(scale, robot.replace(friction_smoothing=epsilon),
                                      bounds.lower, bounds.free)
        used, order, switch_times = structure(polynomials(genes, step, periodic),
                                              robot.friction, rule, epsilon)
        for _ in range(refinement.refine_rounds):
            nlp = SmoothNLP(step, robot.friction, cost, rule, free, used, order,
                            refinement.refine_constraint_points, constraints, periodic)
            solution, stats, elapsed = _exchange(nlp, options, genes, bounds, switch_times,
                                                 window, parameters, ipopt_options)
            solve_time += elapsed
            status, rounds = stats["return_status"], rounds + 1
            iterations += int(stats["iter_count"])
            if status in ACCEPTED:
                genes = _accepted_genes(solution, bounds)
                nlp_objective = float(solution["f"]) / scale
            now_used, now_order, now_times = structure(polynomials(genes, step, periodic),
                                                       robot.friction, rule, epsilon)
            if (now_used, now_order) == (used, order) or slots == 0:
                break
            used, order, switch_times = now_used, now_order, now_times
    return _Rounds(genes, status, nlp_objective, iterations, rounds, solve_time, True)


def _phase_rounds(genes: np.ndarray, start: Result, cost: str, rule: QuadratureRule,
                  refinement: RefinementSettings, options: tuple[tuple[str, Any], ...],
                  ipopt_options: Mapping[str, Any] | None, scale: float) -> _Rounds:
    """The exact-sign ``J_CE`` over phases of fixed friction sign from ``genes``, with switch
    detection between rounds (ga/phase_refinement.py); ``verified``: the last solution's own
    phases are the ones it was solved with."""
    step, robot, bounds = start.step, start.robot, start.bounds
    periodic = bool(start.periodic_vertical_velocity)
    free = tuple(bool(f) for f in bounds.free)
    parameters = phase_parameters(scale, robot, bounds.lower, bounds.free)
    constraints = imposed_constraints(robot)
    status, nlp_objective, iterations, rounds, solve_time = "not run", float("nan"), 0, 0, 0.0
    signs: tuple[int, ...] | None = None
    for _ in range(refinement.refine_rounds + 1):
        # Switch detection: the phases of the current genes on a dense grid. When they are the
        # ones just solved, the solution's fixed signs are its friction's own signs.
        switch_times, detected = phases(polynomials(genes, step, periodic), robot,
                                        DETECT_SAMPLES)
        if detected == signs or rounds == refinement.refine_rounds:
            break
        signs = detected
        # Ipopt's monotone barrier from the start's warm point; where its line search stalls
        # at a touch of q = 0 (the creep, docs/model.md §12) the adaptive barrier once more.
        attempts = [options]
        if "ipopt.mu_strategy" not in dict(options):
            attempts.append(tuple(sorted({**dict(options),
                                          "ipopt.mu_strategy": "adaptive"}.items())))
        nlp = PhaseNLP(step, robot.friction, cost, rule.points, free, signs,
                       refinement.refine_constraint_points, constraints, periodic)
        for attempt in attempts:
            solution, stats, elapsed = _exchange(nlp, attempt, genes, bounds, switch_times,
                                                 (0.0, step.duration), parameters, ipopt_options)
            solve_time += elapsed
            iterations += int(stats["iter_count"])
            status = stats["return_status"]
            if status in ACCEPTED:
                break
        rounds += 1
        if status not in ACCEPTED:
            break
        genes = _accepted_genes(solution, bounds)
        nlp_objective = float(solution["f"]) / scale
    return _Rounds(genes, status, nlp_objective, iterations, rounds, solve_time,
                   status in ACCEPTED and detected == signs)


def _checked(start: Result, settings: GASettings, cost: str | None,
             ipopt_options: Mapping[str, Any] | None) -> tuple[str, dict[str, Any]]:
    """The cost and the Ipopt options of the refinement of ``start`` with ``settings``, the
    four checked (see :func:`refine_genes`)."""
    if not isinstance(start, Result):
        raise ValueError(f"start = {start!r} is not allowed: pass a ga.Result (ga.optimize)")
    if start.terms:
        raise ValueError(f"start = a result with the problem's own cost or path constraints "
                         f"({start.cost!r}, {start.terms.constraint_names}) is not allowed: the "
                         f"gene refinement minimizes the model's J_CE or J_TC only")
    cost = start.cost if cost is None else cost
    check_problem(start.step, start.robot, cost, start.height)
    ipopt_options = ipopt.check_options(ipopt_options)
    if not isinstance(settings, GASettings):
        raise ValueError(f"settings = {settings!r} is not allowed: pass a ga.GASettings (those "
                         f"the GA ran with)")
    if cost_weights(cost)[1]:
        where = "ga.refine_genes of a cost with J_TC"
        settings.require_integral_torque_change(where)
        start.require_integral_torque_change("start", where)
    return cost, ipopt_options


def _objective(fitness: Fitness, genes: np.ndarray, phased: bool) -> float:
    """``J`` of the fitness's cost at ``genes``: the exact-friction problem's ``J_CE`` (the
    phase's sign also where the walk creeps) where ``phased``, else the GA's fitness."""
    if phased:
        return phase_energy(genes, fitness.step, fitness.robot,
                            fitness.periodic_vertical_velocity)[0]
    return _fitness_objective(fitness, genes)


def _fitness_objective(fitness: Fitness, genes: np.ndarray) -> float:
    """``J`` of the fitness's cost at ``genes`` by the GA's fitness (penalty excluded)."""
    values = fitness(genes[None, :])
    return float(objective_of(fitness.cost, values.energy, values.torque_change)[0])


def refine_genes(start: Result, settings: GASettings, *, cost: str | None = None,
                 ipopt_options: Mapping[str, Any] | None = None) -> GeneRefinement:
    """Refine a GA result with Ipopt over the same evolved genes, model and quadrature.

    Parameters
    ----------
    start : Result
        A :func:`ga.optimize` result: its best genes are the start point; its step, robot, gene
        bounds (fixed genes stay fixed), cost and polynomial class (the quartic ``y`` if
        ``start.periodic_vertical_velocity``) define the NLP; ``J`` is reported with the
        start's sign (``sgn`` in ``J_CE`` if ``start.exact_sign``, see the module's docstring).
    settings : GASettings
        The settings the GA ran with: the quadrature rule, the penalty, the dense check and
        the refinement's settings (``settings.refinement``).
    cost : {"energy", "torque_change"}, optional
        Cost to minimize; default ``start.cost``.
    ipopt_options : mapping, optional
        Ipopt options (``{"tol": 1e-10}``); default quiet, ``refine_max_iter`` iterations,
        the tolerance ``refine_ipopt_tol`` and :data:`MAX_CPU_TIME` seconds per solve.

    Returns
    -------
    GeneRefinement
        Refined genes, ``J`` before and after (the GA's quadrature and sign), Ipopt status.

    Raises
    ------
    ValueError
        ``start`` is not a :class:`ga.Result` or has the problem's own terms
        (:mod:`ocp.terms`), ``cost`` is unknown, ``settings`` is not a :class:`ga.GASettings`,
        a cost with ``J_TC`` meets a finite-difference ``J_TC`` (in ``settings`` or in the
        start), or Ipopt rejects an option.
    """
    cost, ipopt_options = _checked(start, settings, cost, ipopt_options)
    step, robot, refinement = start.step, start.robot, settings.refinement
    periodic, exact_sign = bool(start.periodic_vertical_velocity), bool(start.exact_sign)
    fitness = Fitness(step, robot, cost, settings.quadrature, settings.penalty, exact_sign,
                      periodic)
    phased = exact_sign and cost == "energy" and robot.friction != "none" \
        and robot.friction_force > 0
    start_objective = _objective(fitness, start.genes, phased)
    # The NLP's scale: the smooth J at the start (the phase NLP's too, for one scale per start).
    smooth_start = (_fitness_objective(dataclasses.replace(fitness, exact_sign=False),
                                       start.genes) if exact_sign else start_objective)
    scale = 1.0 / max(smooth_start, 1e-12)
    solve = _phase_rounds if phased else _smooth_rounds   # no ε with the exact phases
    done = solve(start.genes.copy(), start, cost, settings.quadrature, refinement,
                 _solver_options(refinement, ipopt_options), ipopt_options, scale)
    genes = done.genes
    values = fitness(genes[None, :])
    objective = _objective(fitness, genes, phased)
    constraint_max = dense_constraints(genes, step, robot, settings.dense_check, periodic,
                                       exact_sign=phased)[0]
    return GeneRefinement(
        genes=genes, cost=cost, objective=objective, start_objective=start_objective,
        energy=objective if phased else float(values.energy[0]),
        torque_change=float(values.torque_change[0]),
        nlp_objective=done.nlp_objective, status=done.status,
        success=bool(done.status == ipopt.SUCCESS and done.verified
                     and np.all(constraint_max <= refinement.refine_tolerance)),
        iterations=done.iterations, rounds=done.rounds, constraint_max=constraint_max,
        solve_time=done.solve_time, exact_sign=exact_sign, periodic_vertical_velocity=periodic,
        fitness_objective=float(objective_of(cost, values.energy, values.torque_change)[0]))


__all__ = ["GeneRefinement", "refine_genes"]
