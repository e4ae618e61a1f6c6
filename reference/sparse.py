"""A fixed sparsity pattern assembled many times: the COO → CSC bookkeeping done once."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["Pattern"]


class Pattern:
    """Sum of COO pieces with fixed (row, column) lists, assembled into CSC by one bincount.

    Parameters
    ----------
    pieces : (rows, cols) index arrays, one pair per piece, in the order ``assemble`` takes
        their data.
    shape : matrix shape.
    """

    def __init__(self, pieces: list[tuple[np.ndarray, np.ndarray]], shape: tuple[int, int]):
        rows = np.concatenate([np.asarray(r, dtype=np.int64).ravel() for r, _ in pieces])
        cols = np.concatenate([np.asarray(c, dtype=np.int64).ravel() for _, c in pieces])
        self.sizes = [np.asarray(r).size for r, _ in pieces]
        self.shape = shape
        keys, self._inv = np.unique(cols * shape[0] + rows, return_inverse=True)
        self._indices = (keys % shape[0]).astype(np.int32)
        counts = np.bincount(keys // shape[0], minlength=shape[1])
        self._indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)

    def assemble(self, data: list[np.ndarray]) -> sp.csc_matrix:
        """The CSC matrix Σ_pieces COO(data_k) (duplicates summed)."""
        values = np.concatenate([np.asarray(d, dtype=float).ravel() for d in data])
        summed = np.bincount(self._inv, weights=values, minlength=len(self._indices))
        return sp.csc_matrix((summed, self._indices, self._indptr), shape=self.shape)
