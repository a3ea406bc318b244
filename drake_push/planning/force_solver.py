"""The inner problem of eq. 6-9: the best cone coefficients for *fixed* contacts.

For a fixed ``Theta`` the program of eq. 6-9 reduces to an optimal-control problem in
``Lambda`` alone (with ``optimizer.slide_weight`` > 0 its cost includes the slide term
``1/2 sum_k |B_k Lambda(k)|^2``, whose residuals are linear and block-diagonal in time):

    min_{Lambda >= 0}  J(Theta, Lambda)   (eq. 6 with the poses of eq. 7 substituted).

Its residuals are ``sqrt(Q) (x_o(k) - x_d(k))`` and ``sqrt(R) Lambda(k)``; only the first
depend non-linearly on ``Lambda`` (through the heading in ``Rbar(theta_o)``), so a
projected Gauss-Newton method converges in a few iterations. Each step solves the
bound-constrained quadratic model with a primal-dual active-set method and is
safeguarded by an Armijo line search on the true cost. Every active-set system is
solved in O(N) through the state-space form of the rollout's sensitivity
(:meth:`~drake_push.planning.sensitivity.Sensitivity.woodbury`, one banded Cholesky
solve); ``linear_algebra="dense"`` keeps the dense 3N x 3N Cholesky of the Gram matrix
(O(N^3)) as the reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from drake_push.planning.problem import PushingProblem
from drake_push.planning.sensitivity import Sensitivity, sensitivity

__all__ = ["ForceSolution", "Sensitivity", "sensitivity", "solve_forces"]

LINEAR_ALGEBRA = ("banded", "dense")  # how the active-set systems are solved (module doc)


@dataclass
class ForceSolution:
    lam: np.ndarray  # N x 2n optimal cone coefficients
    cost: float  # J(Theta, Lambda*)
    iterations: int  # Gauss-Newton iterations
    kkt_residual: float  # max projected-gradient entry at the answer
    converged: bool
    active: np.ndarray  # boolean mask of Lambda entries at their bound


class _QuadraticModel:
    """The Gauss-Newton model's Hessian ``H = D + A'A`` of the bound QP, with ``D = diag(r)``
    or, with the slide term's ``B`` (N, p, m), the block-diagonal ``D = diag(r) + B'B``
    (one m x m block ``diag(r_k) + B_k' B_k`` per knot).

    ``A`` has fewer rows (3N) than columns (2nN), so the systems on a set F of free
    entries are solved by the Woodbury identity, ``H_FF^{-1} v = d v - d A' (I + A d A')^{-1}
    A d v`` with ``d`` the inverse of ``D_FF`` (zero outside F): O(N) by
    :meth:`Sensitivity.woodbury` (``linear_algebra="banded"``) or with the dense 3N x 3N
    Cholesky factor of ``I + A d A'`` (``"dense"``, the reference).
    """

    def __init__(self, A: Sensitivity, r: np.ndarray, B: np.ndarray | None, linear_algebra: str):
        if linear_algebra not in LINEAR_ALGEBRA:
            raise ValueError(
                f"linear_algebra must be one of {LINEAR_ALGEBRA}, got {linear_algebra!r}"
            )
        self.A, self.r, self.B, self.linear_algebra = A, r, B, linear_algebra
        self.N, self.m = A.N, A.m
        if B is None:
            self.D = None
            self.diagonal = r
        else:
            m = self.m
            self.D = np.einsum("kpi,kpj->kij", B, B)
            self.D[:, np.arange(m), np.arange(m)] += r.reshape(self.N, m)
            self.diagonal = self.D[:, np.arange(m), np.arange(m)].ravel()

    def apply_D(self, x: np.ndarray) -> np.ndarray:
        if self.D is None:
            return self.r * x
        return np.einsum("kij,kj->ki", self.D, x.reshape(self.N, self.m)).ravel()

    def hess(self, x: np.ndarray) -> np.ndarray:
        """``H x``."""
        return self.apply_D(x) + self.A.rmatvec(self.A.matvec(x))

    def face_solve(self, free: np.ndarray, v: np.ndarray, shift=None) -> np.ndarray:
        """``z`` with ``z_F = (H + diag(shift))_FF^{-1} v_F`` and zeros outside the free
        set F (``shift`` >= 0, default none)."""
        if not free.any():
            return np.zeros_like(v)
        if self.D is None:
            d = np.where(free, 1.0 / (self.r if shift is None else self.r + shift), 0.0)

            def apply_d(u):
                return d * u

        else:
            f = free.reshape(self.N, self.m)
            both = f[:, :, None] & f[:, None, :]
            D = self.D
            if shift is not None:
                D = D.copy()
                D[:, np.arange(self.m), np.arange(self.m)] += shift.reshape(self.N, self.m)
            # the inverse of each knot's free sub-block, zero on the active rows/columns
            d = np.linalg.inv(np.where(both, D, np.eye(self.m))) * both

            def apply_d(u):
                return np.einsum("kij,kj->ki", d, u.reshape(self.N, self.m)).ravel()

        b = apply_d(v)
        if self.linear_algebra == "banded":
            return b - apply_d(self.A.woodbury(d, b))
        K = self.A.gram(d)
        K[np.diag_indices_from(K)] += 1.0
        return b - apply_d(self.A.rmatvec(cho_solve(cho_factor(K), self.A.matvec(b))))


def _active_set(model: _QuadraticModel, c, active, max_iterations):
    """Primal-dual active sets (Hintermueller, Ito & Kunisch 2002) for ``min 1/2 x'Hx +
    c'x``, ``x >= 0``, from the guess ``active``: ``(x, active, converged)``. Each
    iteration is one face solve; converged when the active set repeats, which makes ``x``
    the exact minimiser (to round-off). It can cycle when ``H`` is not an M-matrix: it
    stops when an earlier active set comes back."""
    active = active.copy()
    seen = {active.tobytes()}
    x = np.zeros_like(c)
    for _ in range(max_iterations):
        free = ~active
        x = -model.face_solve(free, c)
        mu = model.hess(x) + c
        new_active = (active & (mu > 0)) | (free & (x < 0))
        if np.array_equal(new_active, active):
            return np.maximum(x, 0.0), active, True
        if new_active.tobytes() in seen:
            break
        seen.add(new_active.tobytes())
        active = new_active
    return x, active, False


def _interior_point(model: _QuadraticModel, c, x, max_iterations=80, rtol=1e-10):
    """Mehrotra's predictor-corrector interior-point method for ``min 1/2 x'Hx + c'x``,
    ``x >= 0`` (multipliers ``z >= 0``, ``Hx + c = z``, ``x z = 0``): ``(x, z, converged)``.

    Each iteration solves twice with ``H + diag(z / x)``, a positive diagonal added to D
    (:meth:`_QuadraticModel.face_solve` with every entry free): O(N). Its iteration count
    hardly depends on how many bounds are active, unlike active sets. Converged when
    the dual residual and the mean complementarity are below ``rtol`` times the larger
    of 1 and ``|c|_inf`` (times the scale of x for the latter).
    """
    n = len(c)
    scale_c = max(1.0, float(np.max(np.abs(c))))
    x = np.maximum(x, 0.0)
    scale_x = max(1.0, float(np.max(x)))
    x = x + 0.1 * scale_x
    z = np.maximum(model.hess(x) + c, 0.0) + 0.1 * scale_c
    everything = np.ones(n, dtype=bool)
    for _ in range(max_iterations):
        rd = model.hess(x) + c - z
        mu = float(x @ z) / n
        if np.max(np.abs(rd)) <= rtol * scale_c and mu <= rtol * scale_c * scale_x:
            return x, z, True
        shift = z / x
        # Newton on (Hx + c - z = 0, x z = rc): (H + diag(z/x)) dx = -rd - rc/x, then dz
        rc = x * z  # the affine-scaling (predictor) step
        dx = model.face_solve(everything, -rd - rc / x, shift)
        dz = (-rc - z * dx) / x
        alpha = min(_step_to_boundary(x, dx), _step_to_boundary(z, dz))
        mu_affine = float((x + alpha * dx) @ (z + alpha * dz)) / n
        sigma = (mu_affine / mu) ** 3
        rc = x * z + dx * dz - sigma * mu  # the corrector
        dx = model.face_solve(everything, -rd - rc / x, shift)
        dz = (-rc - z * dx) / x
        alpha = min(1.0, 0.99 * min(_step_to_boundary(x, dx), _step_to_boundary(z, dz)))
        x, z = x + alpha * dx, z + alpha * dz
    return x, z, False


def _step_to_boundary(v, dv) -> float:
    """The largest ``alpha`` (at most 1) with ``v + alpha dv >= 0``, for ``v > 0``."""
    falling = dv < 0
    return min(1.0, float(np.min(-v[falling] / dv[falling]))) if falling.any() else 1.0


def _bound_qp(
    A: Sensitivity,
    r: np.ndarray,
    c: np.ndarray,
    active: np.ndarray,
    max_iterations=25,
    B: np.ndarray | None = None,
    linear_algebra: str = "banded",
):
    """``min 1/2 x'Hx + c'x`` s.t. ``x >= 0`` with ``H = D + A'A``
    (:class:`_QuadraticModel`): ``(x, active)``.

    Primal-dual active sets from the guess ``active`` (one or two face solves once the
    Gauss-Newton iterations settle); if they cycle, the interior-point method, whose
    answer's active set is then polished by active sets (exact to round-off; if the
    polish fails too, the interior point itself, feasible and within its tolerance).
    Every iteration of each is O(N).
    """
    model = _QuadraticModel(A, r, B, linear_algebra)
    x, active, done = _active_set(model, c, active, max_iterations)
    if done:
        return x, active
    x, z, _ = _interior_point(model, c, x)
    polished, polished_active, done = _active_set(model, c, x < z, 5)
    if done:
        return polished, polished_active
    return x, x < z


def solve_forces(
    problem: PushingProblem,
    theta: np.ndarray,
    lam0: np.ndarray | None = None,
    active0: np.ndarray | None = None,
    *,
    tolerance: float = 1e-7,
    max_iterations: int = 20,
    linear_algebra: str = "banded",
) -> ForceSolution:
    """``Lambda*(Theta)`` by projected Gauss-Newton, warm-started from ``lam0``.

    Converged when every projected-gradient entry is below ``tolerance`` times the
    larger of 1 and the effort gradient's scale. A solve that is not converged after
    ``max_iterations`` still returns a feasible ``Lambda`` whose cost is an upper
    bound of the optimum (the outer solver's line search rejects such trial points).
    ``linear_algebra``: ``"banded"`` (O(N) per active-set system) or ``"dense"`` (the
    reference: the same iterations with dense O(N^3) systems).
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
        y, active = _bound_qp(A, r, c, active, B=B, linear_algebra=linear_algebra)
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
