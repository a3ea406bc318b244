"""Linearised friction cones (paper eq. 4-5, SPEC section 3).

With ``alpha = atan(mu)`` the two edges of the friction cone of contact i, written in
its contact frame C_i (x tangent, z inward normal), are

    fhat_{i,1} = [+sin alpha, cos alpha],    fhat_{i,2} = [-sin alpha, cos alpha].

``Fhat = blockdiag(Fhat_1 .. Fhat_n)`` (2n x 2n) with ``Fhat_i = [fhat_{i,1} fhat_{i,2}]``
gives ``F_c = Fhat Lambda``; ``Lambda >= 0`` is exactly the (planar) Coulomb cone
condition ``|f_t| <= mu f_n``.
"""

from __future__ import annotations

import numpy as np


def cone_edges(mu: float) -> np.ndarray:
    """The 2 x 2 edge matrix ``Fhat_i`` (columns are the unit cone edges in C_i)."""
    if not (np.isfinite(mu) and mu >= 0):
        raise ValueError(f"friction coefficient mu must be >= 0, got {mu}")
    alpha = np.arctan(mu)
    s, c = np.sin(alpha), np.cos(alpha)
    return np.array([[s, -s], [c, c]])


def friction_cone_matrix(mu: float, num_contacts: int) -> np.ndarray:
    """``Fhat`` = blockdiag of ``num_contacts`` copies of :func:`cone_edges` (2n x 2n)."""
    return np.kron(np.eye(num_contacts), cone_edges(mu))


def in_friction_cone(f_C: np.ndarray, mu: float, tol: float = 1e-9) -> np.ndarray:
    """Whether contact forces ``[f_t, f_n]`` (last axis) lie in the Coulomb cone."""
    f_C = np.asarray(f_C, dtype=float)
    return (f_C[..., 1] >= -tol) & (np.abs(f_C[..., 0]) <= mu * f_C[..., 1] + tol)
