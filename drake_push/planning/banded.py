"""Symmetric positive-definite block-tridiagonal systems in O(N) (LAPACK banded Cholesky).

A matrix ``P`` of N x N blocks of size b x b whose only non-zero blocks are the diagonal
``P_ii`` and the neighbours ``P_{i+1,i} = P_{i,i+1}'`` is a band matrix of half-bandwidth
``2b - 1``. Its Cholesky factor has the same band, so ``P x = y`` costs O(N b^3) work and
O(N b^2) memory (LAPACK ``pbsv``) instead of the O((N b)^3) of a dense factorisation.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solveh_banded


def band_of_block_tridiagonal(diagonal: np.ndarray, lower: np.ndarray) -> np.ndarray:
    """The upper band storage ``ab[u + r - c, c] = P[r, c]`` (r <= c, ``u = 2b - 1``) of
    the symmetric block-tridiagonal P with ``diagonal`` blocks (N, b, b) and
    sub-diagonal blocks ``lower[i] = P_{i+1,i}`` (N - 1, b, b)."""
    N, b, _ = diagonal.shape
    u = 2 * b - 1
    ab = np.zeros((u + 1, N * b))
    for r in range(b):
        for c in range(b):
            if r <= c:  # the diagonal blocks' upper triangles
                ab[u + r - c, c::b] = diagonal[:, r, c]
            # block (i, i+1) = lower[i]': row i b + r, column (i+1) b + c
            ab[u + r - c - b, b + c :: b] = lower[:, c, r]
    return ab


def solve_block_tridiagonal(diagonal: np.ndarray, lower: np.ndarray, rhs: np.ndarray):
    """``x = P^{-1} rhs`` for the symmetric positive-definite block-tridiagonal ``P``
    (:func:`band_of_block_tridiagonal`); ``rhs`` (N b,) or (N b, k).

    Raises:
        numpy.linalg.LinAlgError: P is not positive definite (to working precision).
    """
    ab = band_of_block_tridiagonal(diagonal, lower)
    return solveh_banded(ab, rhs, check_finite=False)
