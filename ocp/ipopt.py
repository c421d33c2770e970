"""One way to call Ipopt through CasADi: options checked first, interrupts raised, statuses named.

Used by the collocation (:func:`ocp.solve`) and by the GA's gene refinement (``ga.refine_genes``).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from typing import Any

import casadi as ca

from .checks import as_real, is_real, shown
from .interrupts import stop_on_interrupt

SUCCESS = "Solve_Succeeded"
"""Ipopt's status of a converged solve; every other status is not a success."""


def check_options(options: Any, name: str = "ipopt_options") -> dict[str, Any]:
    """Validate Ipopt options before a solver is built.

    Parameters
    ----------
    options : mapping or None
        Option names to values (``{"tol": 1e-10}``).
    name : str
        The caller's parameter name, for the error.

    Returns
    -------
    dict
        A copy (empty for ``None``).

    Raises
    ------
    ValueError
        Not a mapping, a name that is not a string, or a numeric value that is NaN or infinite
        (Ipopt would run to its iteration limit on ``tol = nan``).
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ValueError(f"{name} = {options!r}: pass a mapping of Ipopt options")
    for key, value in options.items():
        if not isinstance(key, str):
            raise ValueError(f"{name} key {key!r} is not allowed: option names are strings")
        if not isinstance(value, (str, numbers.Real)):
            raise ValueError(f"{name}[{key!r}] = {value!r} is not allowed: Ipopt's options are "
                             f"strings or numbers")
        number = as_real(value)
        if is_real(value) and (number is None or not math.isfinite(number)):
            raise ValueError(f"{name}[{key!r}] = {shown(value)} is out of range: Ipopt's numeric "
                             f"options must be finite")
    return dict(options)


DERIVATIVES = {"grad_f": "nlp_grad_f", "jac_g": "nlp_jac_g", "hess_lag": "nlp_hess_l"}
"""``nlpsol`` options that take a derivative function, and the name of the function an Ipopt
solver built it as (``solver.get_function(name)``)."""


def build(name: str, nlp: Mapping[str, Any], options: Mapping[str, Any],
          shown: Mapping[str, Any] | None = None, parameter: str = "ipopt_options",
          like: ca.Function | None = None) -> ca.Function:
    """``casadi.nlpsol(name, "ipopt", nlp, options)``; an option Ipopt refuses is a ``ValueError``.

    Parameters
    ----------
    name : str
        Name of the solver function.
    nlp : mapping
        ``x``, ``p``, ``f``, ``g`` as ``nlpsol`` takes them.
    options : mapping
        ``nlpsol`` options (``"ipopt.tol"`` ...).
    shown : mapping, optional
        The caller's own options, quoted in the error (default ``options``).
    parameter : str
        The caller's parameter name for them.
    like : casadi.Function, optional
        An Ipopt solver built from this same ``nlp`` (with other options): its gradient,
        constraint Jacobian and Lagrangian Hessian functions (:data:`DERIVATIVES`) are taken as
        they are instead of being generated again, most of a build's time. The functions are
        the same, so are the solves' numbers.
    """
    options = dict(options)
    if like is not None:
        for option, function in DERIVATIVES.items():
            try:
                options.setdefault(option, like.get_function(function))
            except RuntimeError:   # not built by that solver (a quasi-Newton Hessian, say)
                pass
    try:
        return ca.nlpsol(name, "ipopt", dict(nlp), options)
    except RuntimeError as error:
        reason = str(error).strip().splitlines()[-1][:300]
        raise ValueError(f"{parameter} = {dict(options if shown is None else shown)!r}: "
                         f"rejected ({reason})") from None


class SharedNLP:
    """One NLP and its Ipopt solvers, one per set of options, built on first use; the
    derivative functions are generated for the first solver only and shared by the others
    (:func:`build`'s ``like``).

    Parameters
    ----------
    name : str
        Name of the solver functions.
    nlp : mapping
        ``x``, ``p``, ``f``, ``g`` as ``nlpsol`` takes them.
    """

    def __init__(self, name: str, nlp: Mapping[str, Any]) -> None:
        self.name = name
        self.nlp = dict(nlp)
        self._solvers: dict[tuple[tuple[str, Any], ...], ca.Function] = {}

    def solver(self, options: Mapping[str, Any], shown: Mapping[str, Any] | None = None,
               parameter: str = "ipopt_options", name: str | None = None) -> ca.Function:
        """The solver of ``options`` (``nlpsol`` options, ``"ipopt.tol"`` ...), built once.

        ``shown`` and ``parameter`` as in :func:`build`; ``name`` replaces the solver
        function's name (default :attr:`name`).
        """
        key = tuple(sorted(options.items()))
        if key not in self._solvers:
            like = next(iter(self._solvers.values()), None)
            self._solvers[key] = build(name or self.name, self.nlp, options, shown, parameter,
                                       like=like)
        return self._solvers[key]

    @property
    def built(self) -> int:
        """How many solvers (option sets) have been built."""
        return len(self._solvers)


def run(solver: ca.Function, options: Mapping[str, Any] | None = None, name: str = "ipopt_options",
        **arguments: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """One Ipopt solve: ``solver(**arguments)`` and its stats.

    Parameters
    ----------
    solver : casadi.Function
        An ``nlpsol`` with the ``"ipopt"`` plugin.
    options : mapping, optional
        The caller's Ipopt options, quoted when Ipopt refuses one of their values.
    name : str
        The caller's parameter name for those options.
    **arguments
        ``x0``, ``p``, ``lbx`` ... as ``nlpsol`` takes them.

    Returns
    -------
    result, stats : dict
        The solver's outputs and ``solver.stats()``.

    Raises
    ------
    KeyboardInterrupt
        SIGINT arrived during the solve (CasADi itself would only warn and return).
    ValueError
        Ipopt refused an option value (``Invalid_Option``): a bad input, not a solve.
    """
    with stop_on_interrupt():
        result = solver(**arguments)
    stats = solver.stats()
    for observer in list(_OBSERVERS):
        observer(solver.name(), stats)
    if stats["return_status"] == "Invalid_Option":
        raise ValueError(f"{name} = {dict(options or {})!r}: Ipopt rejected an option value "
                         f"(Invalid_Option); see Ipopt's option list")
    return result, stats


_OBSERVERS: list[Callable[[str, dict[str, Any]], None]] = []
"""The callbacks of :func:`observing`, called after every :func:`run`."""


@contextmanager
def observing(callback: Callable[[str, dict[str, Any]], None]) -> Iterator[None]:
    """Inside the block, ``callback(solver_name, stats)`` after every Ipopt solve of this
    process (a command's progress: ``ocp.solve`` runs an unknown number of NLPs).

    Parameters
    ----------
    callback : callable
        Takes the ``nlpsol``'s name and its ``stats()`` (``return_status``, ``iter_count``,
        ``t_wall_total`` ...).
    """
    _OBSERVERS.append(callback)
    try:
        yield
    finally:
        _OBSERVERS.remove(callback)
