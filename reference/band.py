"""A fixed sparsity pattern held in LAPACK band storage under a bandwidth-reducing ordering,
factorised by band LU with partial pivoting (LAPACK dgbtrf, Anderson et al., LAPACK Users'
Guide, 3rd ed., SIAM 1999, §5.3.2; the substitutions are compiled in :mod:`reference.kernels`).

The ANCF chain couples only neighbouring nodes, so once the unknowns are ordered node by node
its Newton matrix is banded: the factorisation costs O(n k²) for half-bandwidth k instead of a
general sparse LU's analysis and fill-in work, and the entries are added straight into the
band array at their precomputed positions, with no sparse-matrix object built.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

__all__ = ["BandPattern", "BandLU"]


class BandLU:
    """The band LU factors of a permuted matrix (LAPACK storage), solved by
    :func:`reference.kernels.turned_band_solve` in the original order."""

    def __init__(self, factors: np.ndarray, pivots: np.ndarray, pattern: BandPattern) -> None:
        #: L and U in band storage (rows × n, Fortran order) as dgbtrf leaves them
        self.factors = factors
        #: the row interchanges, 0-based
        self.pivots = pivots
        #: the pattern that was factorised (bandwidths and the permutation)
        self.pattern = pattern


class BandPattern:
    """Sum of COO pieces with fixed (row, column) lists in LAPACK band storage of the matrix
    permuted by ``order``: where each entry goes (``positions``), filled by the caller.

    Parameters
    ----------
    pieces : (rows, cols) index arrays, one pair per piece, in the order of ``positions``.
    n : matrix size (square).
    order : the permutation: position k of the banded matrix holds unknown ``order[k]``.
    """

    def __init__(
        self, pieces: list[tuple[np.ndarray, np.ndarray]], n: int, order: np.ndarray
    ) -> None:
        rows = np.concatenate([np.asarray(r, dtype=np.int64).ravel() for r, _ in pieces])
        cols = np.concatenate([np.asarray(c, dtype=np.int64).ravel() for _, c in pieces])
        #: the permutation (position → unknown)
        self.order = np.asarray(order, dtype=np.int64)
        position = np.empty(n, dtype=np.int64)
        position[self.order] = np.arange(n)
        i, j = position[rows], position[cols]
        #: sub- and super-diagonals of the permuted matrix
        self.kl, self.ku = int(np.max(i - j)), int(np.max(j - i))
        #: leading dimension of the band storage (kl extra rows for the LU's fill-in)
        self.rows = 2 * self.kl + self.ku + 1
        self.n = n
        # entry (i, j) sits at band row kl + ku + i − j of column j (column-major storage)
        flat = j * self.rows + self.kl + self.ku + i - j
        #: per piece, the flat positions in the band storage of its entries
        self.positions = np.split(flat, np.cumsum([np.size(r) for r, _ in pieces])[:-1])

    def storage(self) -> np.ndarray:
        """A zero band storage (rows × n, Fortran order); ``storage().reshape(-1, order="F")``
        is its flat view, which the positions index."""
        return np.zeros((self.rows, self.n), order="F")

    def factor(self, band: np.ndarray) -> BandLU:
        """Band LU with partial pivoting of an assembled matrix.

        Raises
        ------
        np.linalg.LinAlgError if the matrix is singular (names the zero pivot).
        """
        lu, pivots, info = lapack.dgbtrf(band, self.kl, self.ku, overwrite_ab=True)
        if info > 0:
            raise np.linalg.LinAlgError(f"band LU: zero pivot U[{info - 1}, {info - 1}]")
        if info < 0:
            raise ValueError(f"dgbtrf: illegal argument {-info}")
        return BandLU(lu, pivots, self)
