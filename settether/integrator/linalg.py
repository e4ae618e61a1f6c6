"""Sparse linear algebra of the ALi3-P integrator: penalty matrix, factorisation, projections."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

__all__ = ["augmented_projection", "factorise", "max_abs", "penalty_matrix"]


def max_abs(x: np.ndarray) -> float:
    """max|x|, 0 for an empty x."""
    return float(np.abs(x).max()) if x.size else 0.0


def penalty_matrix(Phi_q: sp.spmatrix, abar: float | np.ndarray) -> sp.spmatrix:
    """Φ_qᵀ ᾱ Φ_q for a scalar or per-constraint ᾱ."""
    if np.ndim(abar) == 0:
        return abar * (Phi_q.T @ Phi_q)
    return Phi_q.T @ (sp.diags(abar) @ Phi_q)


def factorise(A: sp.spmatrix) -> Callable[[np.ndarray], np.ndarray]:
    """Sparse LU of A; a singular A raises :class:`ArithmeticError`."""
    try:
        return splu(sp.csc_matrix(A)).solve
    except RuntimeError as error:  # SuperLU: "Factor is exactly singular"
        raise ArithmeticError(f"tangent factorisation failed: {error}") from error


def augmented_projection(
    solve: Callable[[np.ndarray], np.ndarray],
    W: sp.spmatrix,
    Phi_q: sp.spmatrix,
    f: np.ndarray,
    v: np.ndarray,
    b: np.ndarray,
    abar: float | np.ndarray,
    tol: float,
    max_iterations: int,
    sigma: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, int, float, bool]:
    """Solve W v + Φ_qᵀ σ = f, Φ_q v + b = 0 by the augmented-Lagrangian iteration.

    ``solve`` approximates (W + ᾱ Φ_qᵀΦ_q)⁻¹; ``sigma`` is the starting multiplier (zero if
    None). With f = W v* this is the W-orthogonal projection of v* onto Φ_q v + b = 0 (σ its
    multiplier); with W = M, f = Q, b = Φ̇_q q̇ + Φ̇_t it gives the accelerations and the
    Lagrange multipliers σ = λ of eq. 23.

    Returns
    -------
    v, sigma, iterations, max|Φ_q v + b|, converged
    """
    Phi_qT = Phi_q.T
    if sigma is None:
        sigma = np.zeros(Phi_q.shape[0])
    c = Phi_q @ v + b
    residual = max_abs(c)
    for iteration in range(1, max_iterations + 1):
        dv = solve(W @ v + Phi_qT @ (sigma + abar * c) - f)
        v = v - dv
        c = Phi_q @ v + b
        sigma = sigma + abar * c
        residual = max_abs(c)
        if residual <= tol and max_abs(dv) <= tol:
            return v, sigma, iteration, residual, True
    return v, sigma, max_iterations, residual, False
