"""The inner problem of eq. 6-9: the best cone coefficients for *fixed* contacts.

For a fixed ``Theta`` the program of eq. 6-9 reduces to an optimal-control problem in
``Lambda`` alone (with ``optimizer.slide_weight`` > 0 its cost includes the slide term
``1/2 sum_k |B_k Lambda(k)|^2``, whose residuals are linear and block-diagonal in time):

    min_{Lambda >= 0}  J(Theta, Lambda)   (eq. 6 with the poses of eq. 7 substituted).

Its residuals are ``sqrt(Q) (x_o(k) - x_d(k))`` and ``sqrt(R) Lambda(k)``; only the first
depend non-linearly on ``Lambda`` (through the heading in ``Rbar(theta_o)``), so a
projected Gauss-Newton method converges in a few iterations. Each step solves the
bound-constrained quadratic model with a primal-dual active-set method (dense
Cholesky; ``scipy.optimize.nnls`` as the fall-back) and is safeguarded by an Armijo line
search on the true cost.

The sensitivity ``S = d x_o(1..N) / d Lambda`` is lower block-triangular in time. With
``C(k) = sum_{i<k} dt R'(theta_o(i)) u_xy(i)`` (``u = M Lambda``, ``M = H G Fhat``):

    d theta_o(k) / d Lambda(j) = dt M_z                                    (j < k)
    d p(k) / d Lambda(j)       = dt R(theta_o(j)) M_xy + (C(k) - C(j+1)) dt M_z
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve
from scipy.optimize import nnls

from drake_push.model.dynamics import rollout, rotation
from drake_push.planning.problem import PushingProblem


@dataclass
class ForceSolution:
    lam: np.ndarray  # N x 2n optimal cone coefficients
    cost: float  # J(Theta, Lambda*)
    iterations: int  # Gauss-Newton iterations
    kkt_residual: float  # max projected-gradient entry at the answer
    converged: bool
    active: np.ndarray  # boolean mask of Lambda entries at their bound


def sensitivity(problem: PushingProblem, M: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """``S = d x_o(1..N) / d Lambda``, shape ``(N, 3, N, 2n)`` (row k is x_o(k+1))."""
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
    (j < k). Products with ``A`` and ``A'`` are then cumulative sums, and the Gram matrix
    ``A D A'`` (D diagonal) follows from three prefix sums over j: O(N^2) work instead of
    the O(N^3 m) of a dense product. :func:`sensitivity` is the dense reference.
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
        self.w = np.sqrt(problem.q)  # (3,)
        self.alpha = alpha
        self.gamma = gamma
        self.beta = np.zeros((N, 3))  # beta_k for k = 1..N (row k-1)
        self.beta[:, :2] = C[1:]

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

    def gram(self, d: np.ndarray) -> np.ndarray:
        """``A D A'`` (3N x 3N): ``D = diag(d)`` for d of length N m, or, for d of shape
        (N, m, m), the block-diagonal ``D`` with one symmetric m x m block per knot."""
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


def _bound_qp(
    A: Sensitivity,
    r: np.ndarray,
    c: np.ndarray,
    active: np.ndarray,
    max_iterations=25,
    B: np.ndarray | None = None,
):
    """``min 1/2 x'(D + A'A)x + c'x`` s.t. ``x >= 0`` by primal-dual active sets, with
    ``D = diag(r)``, or with ``B`` (N, p, m) the block-diagonal ``D = diag(r) + B'B``
    (one m x m block ``diag(r_k) + B_k' B_k`` per knot: the slide term).

    ``A`` has fewer rows (3N) than columns (2nN), so each reduced system is solved by
    the Woodbury identity with a 3N x 3N Cholesky factor (and, with ``B``, the inverses
    of the per-knot free sub-blocks of ``D``).
    """
    if B is not None:
        return _block_bound_qp(A, r, c, active, B, max_iterations)
    active = active.copy()
    for _ in range(max_iterations):
        free = ~active
        x = np.zeros_like(c)
        if free.any():
            d = np.where(free, 1.0 / r, 0.0)
            K = A.gram(d)
            K[np.diag_indices_from(K)] += 1.0
            b = np.where(free, -c / r, 0.0)
            x = b - d * A.rmatvec(cho_solve(cho_factor(K), A.matvec(b)))
        mu = r * x + A.rmatvec(A.matvec(x)) + c
        new_active = (active & (mu > 0)) | (free & (x < 0))
        if np.array_equal(new_active, active):
            return np.maximum(x, 0.0), active
        active = new_active
    # PDAS can cycle on non-M-matrices; Lawson-Hanson on the stacked factor cannot.
    dense = np.column_stack([A.matvec(e) for e in np.eye(len(c))])
    stacked = np.vstack([dense, np.diag(np.sqrt(r))])
    rhs = np.concatenate([np.zeros(dense.shape[0]), -c / np.sqrt(r)])
    x, _ = nnls(stacked, rhs, maxiter=50 * len(c))
    return x, x <= 0


def _block_bound_qp(A, r, c, active, B, max_iterations):
    """:func:`_bound_qp` with the block-diagonal ``D = diag(r) + B'B``."""
    N, m = B.shape[0], B.shape[2]
    D = np.einsum("kpi,kpj->kij", B, B)
    D[:, np.arange(m), np.arange(m)] += r.reshape(N, m)
    eye = np.eye(m)

    def apply_D(x):
        return np.einsum("kij,kj->ki", D, x.reshape(N, m)).ravel()

    active = active.copy()
    for _ in range(max_iterations):
        free = ~active
        x = np.zeros_like(c)
        if free.any():
            f = free.reshape(N, m)
            both = f[:, :, None] & f[:, None, :]
            # the inverse of each knot's free sub-block, zero on the active rows/columns
            W = np.linalg.inv(np.where(both, D, eye)) * both
            K = A.gram(W)
            K[np.diag_indices_from(K)] += 1.0

            def apply_W(v, W=W):
                return np.einsum("kij,kj->ki", W, v.reshape(N, m)).ravel()

            b = -apply_W(c)
            x = b - apply_W(A.rmatvec(cho_solve(cho_factor(K), A.matvec(b))))
        mu = apply_D(x) + A.rmatvec(A.matvec(x)) + c
        new_active = (active & (mu > 0)) | (free & (x < 0))
        if np.array_equal(new_active, active):
            return np.maximum(x, 0.0), active
        active = new_active
    # the Lawson-Hanson fall-back on the stacked factor [A; sqrt(R); B]
    dense = np.column_stack([A.matvec(e) for e in np.eye(len(c))])
    p = B.shape[1]
    B_dense = np.zeros((N * p, N * m))
    for k in range(N):
        B_dense[k * p : (k + 1) * p, k * m : (k + 1) * m] = B[k]
    stacked = np.vstack([dense, np.diag(np.sqrt(r)), B_dense])
    rhs = np.concatenate([np.zeros(dense.shape[0]), -c / np.sqrt(r), np.zeros(N * p)])
    x, _ = nnls(stacked, rhs, maxiter=50 * len(c))
    return x, x <= 0


def solve_forces(
    problem: PushingProblem,
    theta: np.ndarray,
    lam0: np.ndarray | None = None,
    active0: np.ndarray | None = None,
    *,
    tolerance: float = 1e-7,
    max_iterations: int = 20,
) -> ForceSolution:
    """``Lambda*(Theta)`` by projected Gauss-Newton, warm-started from ``lam0``.

    Converged when every projected-gradient entry is below ``tolerance`` times the
    larger of 1 and the effort gradient's scale. A solve that is not converged after
    ``max_iterations`` still returns a feasible ``Lambda`` whose cost is an upper
    bound of the optimum (the outer solver's line search rejects such trial points).
    """
    M = problem.knot_mobility(theta)
    lb = problem.lambda_min
    lam = problem.initial_lambda(theta) if lam0 is None else np.maximum(lam0, lb)
    N, m = lam.shape
    sqrt_q = np.sqrt(np.tile(problem.q, N))
    r = np.tile(problem.r, N)
    active = (lam.ravel() <= lb) if active0 is None else active0
    # the slide term's per-knot blocks B_k (its Hessian B'B is constant in Lambda)
    B = problem.slide_blocks(theta) if problem.slide_weight > 0 else None

    def slide_hessian(v):
        Bv = np.einsum("kpm,km->kp", B, v.reshape(N, m))
        return np.einsum("kpm,kp->km", B, Bv).ravel()

    cost = problem.cost(theta, lam)
    kkt = np.inf
    for iteration in range(1, max_iterations + 1):
        X = problem.predict(theta, lam)
        e = (X[1:] - problem.X_d[1:]).ravel()
        A = Sensitivity(problem, M, lam)
        x = lam.ravel()
        g = A.rmatvec(sqrt_q * e) + r * x
        if B is not None:
            g = g + slide_hessian(x)
        kkt = float(np.max(np.abs(np.where((x > lb) | (g < 0), g, 0.0))))
        if kkt <= tolerance * max(1.0, float(np.max(np.abs(r * x)))):
            return ForceSolution(lam, cost, iteration - 1, kkt, True, x <= lb)
        # the bound QP in y = x - lb >= 0: the linear term gains (D + A'A) lb
        c = g - r * x - A.rmatvec(A.matvec(x))
        if B is not None:
            c = c - slide_hessian(x)
        if lb > 0:
            c = c + lb * (r + A.rmatvec(A.matvec(np.ones_like(x))))
            if B is not None:
                c = c + lb * slide_hessian(np.ones_like(x))
        y, active = _bound_qp(A, r, c, active, B=B)
        x_new = y + lb
        d = x_new - x
        slope = float(g @ d)
        alpha = 1.0
        while True:
            trial = (x + alpha * d).reshape(N, m)
            trial_cost = problem.cost(theta, trial)
            if trial_cost <= cost + 1e-4 * alpha * slope or alpha < 1e-10:
                break
            alpha *= 0.5
        if alpha < 1e-10 or cost - trial_cost <= 1e-14 * abs(cost):
            # No further decrease: converged to round-off if the KKT residual is small.
            # 1e-4 N (R = 1) of projected gradient is far below any physical force; it
            # was met at paper_diagonal_2's optimum (1.5e-5), where J ~ 60 and Gauss-Newton
            # steps no longer change J in its 14th digit.
            if trial_cost < cost:
                lam, cost = trial, trial_cost
            return ForceSolution(lam, cost, iteration, kkt, kkt < 1e-4, lam.ravel() <= lb)
        lam, cost = trial, trial_cost
    return ForceSolution(lam, cost, max_iterations, kkt, False, lam.ravel() <= lb)
