"""Sparse linear algebra of the ALi3-P integrator: penalty matrix, factorisation, projections."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
from scipy.linalg import lapack
from scipy.sparse.linalg import splu

__all__ = [
    "BandedLU",
    "augmented_projection",
    "csr_keys",
    "factorise",
    "max_abs",
    "penalty_matrix",
]

#: a pattern is factorised as a band matrix (LAPACK gbtrf) when its band storage
#: (2 k_l + k_u + 1) · n is at most this many times its number of nonzeros, or when n is at
#: most ``BAND_DENSE_SIZE`` (then even a full band is a small dense LU); SuperLU otherwise
BAND_STORAGE_RATIO = 8
BAND_DENSE_SIZE = 64


def max_abs(x: np.ndarray) -> float:
    """max|x|, 0 for an empty x."""
    return float(np.abs(x).max()) if x.size else 0.0


def csr_keys(indptr: np.ndarray, indices: np.ndarray, n_cols: int) -> np.ndarray:
    """Row-major linear indices i·n_cols + j of a CSR pattern's stored entries, in storage
    order."""
    rows = np.repeat(np.arange(np.asarray(indptr).size - 1), np.diff(indptr))
    return rows * n_cols + np.asarray(indices)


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


class BandedLU:
    """Band storage of a fixed sparsity pattern and its LU factorisation (LAPACK gbtrf).

    Parameters
    ----------
    rows, cols
        the pattern's entries (unique), (nnz,) each, of an (n, n) matrix.
    n
        the order of the matrix.
    """

    __slots__ = ("kl", "ku", "n", "_flat")

    def __init__(self, rows: np.ndarray, cols: np.ndarray, n: int) -> None:
        offset = np.asarray(rows) - np.asarray(cols)
        #: lower and upper bandwidths
        self.kl = int(max(offset.max(initial=0), 0))
        self.ku = int(max(-offset.min(initial=0), 0))
        self.n = n
        # entry (i, j) lives at ab[k_l + k_u + i − j, j] (LAPACK gbtrf layout)
        self._flat = (self.kl + self.ku + offset) * n + np.asarray(cols)

    @classmethod
    def suits(cls, rows: np.ndarray, cols: np.ndarray, n: int) -> bool:
        """Whether band storage pays for this pattern (``BAND_STORAGE_RATIO``)."""
        offset = np.asarray(rows) - np.asarray(cols)
        storage = (2 * max(offset.max(initial=0), 0) - min(offset.min(initial=0), 0) + 1) * n
        return bool(n <= BAND_DENSE_SIZE or storage <= BAND_STORAGE_RATIO * offset.size)

    def factorise(self, data: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        """x ↦ A⁻¹ x for the matrix A with values ``data`` on the pattern (partial pivoting);
        a singular A raises :class:`ArithmeticError`."""
        ab = np.zeros((2 * self.kl + self.ku + 1) * self.n)
        ab[self._flat] = data
        lu, pivots, info = lapack.dgbtrf(
            ab.reshape(-1, self.n), self.kl, self.ku, overwrite_ab=True
        )
        if info != 0:
            raise ArithmeticError(f"tangent factorisation failed: gbtrf info = {info}")
        kl, ku = self.kl, self.ku

        def solve(b: np.ndarray) -> np.ndarray:
            x, status = lapack.dgbtrs(lu, kl, ku, b, pivots)
            if status != 0:
                raise ArithmeticError(f"band solve failed: gbtrs info = {status}")
            return x

        return solve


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
    Phi_qT: sp.spmatrix | None = None,
) -> tuple[np.ndarray, np.ndarray, int, float, bool]:
    """Solve W v + Φ_qᵀ σ = f, Φ_q v + b = 0 by the augmented-Lagrangian iteration.

    ``solve`` approximates (W + ᾱ Φ_qᵀΦ_q)⁻¹; ``sigma`` is the starting multiplier (zero if
    None). With f = W v* this is the W-orthogonal projection of v* onto Φ_q v + b = 0 (σ its
    multiplier); with W = M, f = Q, b = Φ̇_q q̇ + Φ̇_t it gives the accelerations and the
    Lagrange multipliers σ = λ of eq. 23. ``Phi_qT``: Φ_qᵀ when the caller has it already.

    Returns
    -------
    v, sigma, iterations, max|Φ_q v + b|, converged
    """
    if Phi_qT is None:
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
