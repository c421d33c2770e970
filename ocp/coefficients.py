"""The collocation coefficients of one interval: roots, derivative and continuity matrices and
quadrature weights of the Lagrange basis (docs/model.md §5)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from .checks import check_choice, check_int

SCHEMES = ("legendre", "radau")
"""Collocation point families."""


@dataclass(frozen=True)
class Collocation:
    """Lagrange basis on ``[0, 1]`` through ``τ_0 = 0`` and ``d`` collocation roots.

    Attributes
    ----------
    scheme : str
        ``"legendre"`` or ``"radau"``.
    degree : int
        Number of collocation points ``d`` (polynomial degree of the state).
    tau : ndarray, shape (d + 1,)
        ``0`` followed by the collocation roots (dimensionless, in ``[0, 1]``).
    derivative : ndarray, shape (d + 1, d)
        ``derivative[r, j] = ℓ_r'(τ_{j+1})``: the slope at the roots is ``X derivative / h``.
    end : ndarray, shape (d + 1,)
        ``ℓ_r(1)``: the interval's end state is ``Σ_r end[r] X_r``.
    weights : ndarray, shape (d,)
        Quadrature weights ``∫_0^1 L_j`` of the Lagrange basis ``L_j`` through the roots
        ``τ_1..τ_d`` alone, exact for degree ``2d − 1`` (Legendre) or ``2d − 2`` (Radau).
    """

    scheme: str
    degree: int
    tau: np.ndarray = field(repr=False)
    derivative: np.ndarray = field(repr=False)
    end: np.ndarray = field(repr=False)
    weights: np.ndarray = field(repr=False)

    def lagrange(self, s: Any) -> list[Any]:
        """``[ℓ_0(s), ..., ℓ_d(s)]`` in the product form ``Π_{q≠r} (s − τ_q) / (τ_r − τ_q)``.

        Parameters
        ----------
        s : ndarray or casadi.SX or casadi.MX
            Normalized time in the interval (dimensionless, ``[0, 1]`` inside it).

        Returns
        -------
        list
            ``d + 1`` values of the type of ``s``: the same arithmetic for NumPy and CasADi, so
            that the simulator's reference is the polynomial :meth:`Solution.states_at` evaluates.
        """
        values = []
        for r, node in enumerate(self.tau):
            value = 1.0
            for q, other in enumerate(self.tau):
                if q != r:
                    value = value * ((s - other) / (node - other))
            values.append(value)
        return values

    def basis(self, s: np.ndarray) -> np.ndarray:
        """Lagrange basis values ``ℓ_r(s)``, shape ``(len(s), d + 1)``, for ``s`` in [0, 1]."""
        return np.stack(self.lagrange(np.atleast_1d(np.asarray(s, dtype=float))), axis=1)

    def basis_derivative(self, s: np.ndarray) -> np.ndarray:
        """Derivatives ``ℓ_r'(s)`` of the basis (per unit of ``s``), shape ``(len(s), d + 1)``."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        values = np.zeros((s.size, self.degree + 1))
        for r in range(self.degree + 1):
            others = [q for q in range(self.degree + 1) if q != r]
            for skip in others:
                term = np.ones(s.size)
                for q in others:
                    term *= (1.0 if q == skip else (s - self.tau[q])) / (self.tau[r] - self.tau[q])
                values[:, r] += term
        return values


@cache
def collocation_coefficients(scheme: str = "legendre", degree: int = 3) -> Collocation:
    """Collocation coefficients for ``scheme`` and ``degree`` (cached).

    Parameters
    ----------
    scheme : str
        ``"legendre"`` or ``"radau"``.
    degree : int
        Number of collocation points, 1 to 9.

    Returns
    -------
    Collocation
        Roots from ``casadi.collocation_points``; ``derivative`` and ``end`` agree with
        ``casadi.collocation_coeff``'s ``C`` and ``D`` to round-off, and so do the weights with
        its ``B`` except for Radau with ``d = 1`` (tests/test_solve.py). They are computed here
        because the round-off differs: with CasADi's matrices Ipopt stops elsewhere inside its
        tolerance (``J_CE`` of the 100 mm constant-height step moves by 4e-7 at ``tol = 1e-8``).
    """
    check_choice("scheme", scheme, SCHEMES)
    degree = check_int("degree", degree, 1, 9)
    tau = np.array([0.0] + list(ca.collocation_points(degree, scheme)))
    derivative = np.zeros((degree + 1, degree))
    end = np.zeros(degree + 1)
    weights = np.zeros(degree)
    for r in range(degree + 1):
        polynomial = lagrange_polynomial(tau, r)
        end[r] = polynomial(1.0)
        derivative[r, :] = np.polyder(polynomial)(tau[1:])
    # Quadrature on the collocation roots alone: the Lagrange basis through τ_1..τ_d (the
    # basis with τ_0, as in casadi.collocation_coeff, would put weight on τ_0 for Radau, d = 1).
    for j in range(degree):
        weights[j] = np.polyint(lagrange_polynomial(tau[1:], j))(1.0)
    return Collocation(scheme, degree, tau, derivative, end, weights)


def lagrange_polynomial(nodes: np.ndarray, r: int) -> np.poly1d:
    """The Lagrange polynomial that is 1 at ``nodes[r]`` and 0 at the other nodes."""
    coefficients = np.array([1.0])
    for q, node in enumerate(nodes):
        if q != r:
            coefficients = np.convolve(coefficients, [1.0, -node]) / (nodes[r] - node)
    return np.poly1d(coefficients)


__all__ = ["SCHEMES", "Collocation", "collocation_coefficients", "lagrange_polynomial"]
