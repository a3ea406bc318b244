"""The sensitivity of eq. 7's rollout to the cone coefficients, as a structured operator.

The sensitivity ``S = d x_o(1..N) / d Lambda`` is lower block-triangular in time. With
``C(k) = sum_{i<k} dt R'(theta_o(i)) u_xy(i)`` (``u = M Lambda``, ``M = H G Fhat``):

    d theta_o(k) / d Lambda(j) = dt M_z                                    (j < k)
    d p(k) / d Lambda(j)       = dt R(theta_o(j)) M_xy + (C(k) - C(j+1)) dt M_z

It is the input-to-state map of the linearised rollout, a linear time-varying system
with three states (the pose perturbation ``z``) and 2n inputs:

    z(k+1) = A_k z(k) + B_k dLambda(k),   z(0) = 0,
    A_k = [[I, w_k], [0, 1]],  w_k = dt R'(theta_o(k)) u_xy(k) = C(k+1) - C(k),
    B_k = [dt R(theta_o(k)) M_xy; dt M_z],

so ``S = L^{-1} B`` with ``L`` block lower-bidiagonal (identity blocks on the diagonal,
``-A_k`` below it) and ``B = blockdiag(B_k)``. This is what makes the inner solver's
Newton systems O(N) (:meth:`Sensitivity.woodbury`).
"""

from __future__ import annotations

import numpy as np

from drake_push.model.dynamics import rollout, rotation
from drake_push.planning.banded import solve_block_tridiagonal
from drake_push.planning.problem import PushingProblem


def sensitivity(problem: PushingProblem, M: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """``S = d x_o(1..N) / d Lambda``, shape ``(N, 3, N, 2n)`` (row k is x_o(k+1)): the
    dense reference of :class:`Sensitivity` (O(N^2) memory)."""
    dt = problem.dt
    N, m = lam.shape
    U = lam @ M.T
    X = rollout(problem.X_d[0], U, dt)
    R = rotation(X[:-1, 2])  # (N, 2, 2), R(theta_o(j))
    V_W = np.einsum("nij,nj->ni", R, U[:, :2])
    W = dt * np.stack([-V_W[:, 1], V_W[:, 0]], axis=1)  # dt R'(theta_o(i)) u_xy(i)
    C = np.vstack([np.zeros(2), np.cumsum(W, axis=0)])  # C(0..N)
    mask = np.tril(np.ones((N, N)))  # [k-1, j] = 1 where j < k, k = 1..N
    S = np.zeros((N, 3, N, m))
    RM = dt * np.einsum("jab,bm->jam", R, M[:2])  # dt R_j M_xy, (N, 2, m)
    dC = C[1:, None, :] - C[None, 1:, :]  # [k-1, j] = C(k) - C(j+1), (N, N, 2)
    S[:, :2] = (RM.transpose(1, 0, 2)[None] + dt * dC.transpose(0, 2, 1)[..., None] * M[2]) * mask[
        :, None, :, None
    ]
    S[:, 2] = dt * mask[:, :, None] * M[2]
    return S


class Sensitivity:
    """The weighted sensitivity ``A = sqrt(Q) S`` as a structured operator.

    With ``gamma = dt M_z``, ``alpha_j = [dt R_j M_xy - C(j+1) gamma' ; gamma']`` (3 x m) and
    ``beta_k = [C(k); 0]``, every block of ``S`` is ``S_kj = alpha_j + beta_k gamma'``
    (j < k). Products with ``A`` and ``A'`` are then cumulative sums (O(N)).
    :meth:`woodbury` solves with ``I + A D A'`` in O(N) through the state-space form of
    the module docstring; :meth:`gram` assembles that matrix densely (O(N^2) memory,
    O(N^3) to factor), the reference it is tested against. :func:`sensitivity` is the
    dense reference of the operator itself.
    """

    def __init__(self, problem: PushingProblem, M: np.ndarray, lam: np.ndarray):
        """``M``: the mobility ``H G Fhat`` (3 x m), or one per knot (N x 3 x m) for a
        contact schedule (then ``gamma`` too is per knot, (N, m))."""
        dt = problem.dt
        N, m = lam.shape
        per_knot = M.ndim == 3
        U = np.einsum("kij,kj->ki", M, lam) if per_knot else lam @ M.T
        X = rollout(problem.X_d[0], U, dt)
        R = rotation(X[:-1, 2])
        V_W = np.einsum("nij,nj->ni", R, U[:, :2])
        W = dt * np.stack([-V_W[:, 1], V_W[:, 0]], axis=1)
        C = np.vstack([np.zeros(2), np.cumsum(W, axis=0)])  # C(0..N)
        alpha = np.empty((N, 3, m))
        if per_knot:
            gamma = dt * M[:, 2]  # (N, m)
            alpha[:, :2] = (
                dt * np.einsum("jab,jbm->jam", R, M[:, :2]) - C[1:, :, None] * gamma[:, None, :]
            )
        else:
            gamma = dt * M[2]
            alpha[:, :2] = dt * np.einsum("jab,bm->jam", R, M[:2]) - C[1:, :, None] * gamma
        alpha[:, 2] = gamma
        self.per_knot = per_knot
        self.N, self.m = N, m
        self.q = np.asarray(problem.q, dtype=float)
        self.w = np.sqrt(self.q)  # (3,)
        self.alpha = alpha
        self.gamma = gamma
        self.beta = np.zeros((N, 3))  # beta_k for k = 1..N (row k-1)
        self.beta[:, :2] = C[1:]
        # the state-space form: B_k = alpha_k + beta_{k+1} gamma_k' (N, 3, m), w_k (N, 2)
        g = gamma if per_knot else np.broadcast_to(gamma, (N, m))
        self.B = alpha + self.beta[:, :, None] * g[:, None, :]
        self.heading_coupling = W

    def matvec(self, x: np.ndarray) -> np.ndarray:
        """``A x`` for x of length N m; result (3N,)."""
        x = x.reshape(self.N, self.m)
        ax = np.cumsum(np.einsum("jam,jm->ja", self.alpha, x), axis=0)  # sum_{j<k}, k=1..N
        gx = np.cumsum(np.sum(x * self.gamma, axis=1) if self.per_knot else x @ self.gamma)
        return (self.w * (ax + self.beta * gx[:, None])).ravel()

    def rmatvec(self, y: np.ndarray) -> np.ndarray:
        """``A' y`` for y of length 3N; result (N m,)."""
        wy = self.w * y.reshape(self.N, 3)  # row k-1 is W y_k
        tail = np.cumsum(wy[::-1], axis=0)[::-1]  # sum_{k > j} W y_k, j = 0..N-1
        tail_beta = np.cumsum(np.sum(self.beta * wy, axis=1)[::-1])[::-1]
        return (np.einsum("jam,ja->jm", self.alpha, tail) + tail_beta[:, None] * self.gamma).ravel()

    def woodbury(self, d: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``A' (I + A D A')^{-1} A b`` (N m,) in O(N), for ``D`` as in :meth:`gram`
        (diagonal d (N m,), or symmetric per-knot blocks (N, m, m)).

        With ``A = sqrt(Q) L^{-1} B`` (module docstring), ``I + A D A' = sqrt(Q) L^{-1} P
        L^{-T} sqrt(Q)`` where ``P = L Q^{-1} L' + B D B'`` is block-tridiagonal with 3 x 3
        blocks, and the product collapses to ``B' P^{-1} B b``: one banded Cholesky solve.
        ``P`` is positive definite for ``Q > 0`` (the scenario checks it).
        """
        N = self.N
        if d.ndim == 3:
            BD = np.einsum("kam,kmp->kap", self.B, d)
        else:
            BD = self.B * d.reshape(N, self.m)[:, None, :]
        diagonal = np.einsum("kap,kbp->kab", BD, self.B)  # B_k D_k B_k'
        qi = 1.0 / self.q
        diagonal[:, np.arange(3), np.arange(3)] += qi  # the identity blocks of L
        # -A_k below the diagonal (k = 1..N-1): its L Q^{-1} L' terms
        w = self.heading_coupling[1:]  # (N-1, 2)
        diagonal[1:, :2, :2] += qi[2] * w[:, :, None] * w[:, None, :]
        diagonal[1:, 0, 0] += qi[0]
        diagonal[1:, 1, 1] += qi[1]
        diagonal[1:, :2, 2] += qi[2] * w
        diagonal[1:, 2, :2] += qi[2] * w
        diagonal[1:, 2, 2] += qi[2]
        lower = np.zeros((N - 1, 3, 3))  # P_{k+1,k} = -A_k Q^{-1}
        lower[:, 0, 0] = -qi[0]
        lower[:, 1, 1] = -qi[1]
        lower[:, :2, 2] = -qi[2] * w
        lower[:, 2, 2] = -qi[2]
        Bb = np.einsum("kam,km->ka", self.B, b.reshape(N, self.m)).ravel()
        y = solve_block_tridiagonal(diagonal, lower, Bb).reshape(N, 3)
        return np.einsum("kam,ka->km", self.B, y).ravel()

    def gram(self, d: np.ndarray) -> np.ndarray:
        """``A D A'`` (3N x 3N), dense: ``D = diag(d)`` for d of length N m, or, for d of
        shape (N, m, m), the block-diagonal ``D`` with one symmetric m x m block per knot.
        Three prefix sums over j: O(N^2) work instead of the O(N^3 m) of a dense product."""
        if d.ndim == 3:
            ad = np.einsum("jam,jmp->jap", self.alpha, d)  # alpha_j D_j
            P1 = np.cumsum(np.einsum("jap,jbp->jab", ad, self.alpha), axis=0)
            g = self.gamma if self.per_knot else np.broadcast_to(self.gamma, (self.N, self.m))
            p2 = np.cumsum(np.einsum("jap,jp->ja", ad, g), axis=0)  # alpha_j D_j gamma_j
            s3 = np.cumsum(np.einsum("jm,jmp,jp->j", g, d, g))  # gamma_j' D_j gamma_j
            return self._assemble(P1, p2, s3)
        d = d.reshape(self.N, self.m)
        ad = self.alpha * d[:, None, :]
        P1 = np.cumsum(np.einsum("jam,jbm->jab", ad, self.alpha), axis=0)  # (N, 3, 3)
        if self.per_knot:
            p2 = np.cumsum(np.einsum("jam,jm->ja", ad, self.gamma), axis=0)  # (N, 3)
            s3 = np.cumsum(np.sum(d * self.gamma**2, axis=1))  # (N,)
        else:
            p2 = np.cumsum(ad @ self.gamma, axis=0)
            s3 = np.cumsum(d @ self.gamma**2)
        return self._assemble(P1, p2, s3)

    def _assemble(self, P1: np.ndarray, p2: np.ndarray, s3: np.ndarray) -> np.ndarray:
        """The Gram matrix from the prefix sums over j of ``alpha_j D_j alpha_j'``,
        ``alpha_j D_j gamma_j`` and ``gamma_j' D_j gamma_j``."""
        k = np.arange(self.N)
        mn = np.minimum.outer(k, k)  # block [k, l] sums j <= min(k, l)
        b = self.beta
        T = p2[mn]  # (N, N, 3)
        G = P1[mn]
        G += b[:, None, :, None] * T[:, :, None, :]
        G += (T + s3[mn][:, :, None] * b[:, None, :])[:, :, :, None] * b[None, :, None, :]
        G *= self.w[:, None] * self.w[None, :]
        return G.transpose(0, 2, 1, 3).reshape(3 * self.N, 3 * self.N)
