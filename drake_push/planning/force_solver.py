"""The inner problem of eq. 6-9: the best cone coefficients for *fixed* contacts.

For a fixed ``Theta`` the program of eq. 6-9 reduces to an optimal-control problem in
``Lambda`` alone (with ``optimizer.slide_weight`` > 0 its cost includes the slide term
``1/2 sum_k |r_k(Lambda(k))|^2``, whose residuals are block-diagonal in time: the
Gauss-Newton model takes their Jacobian blocks ``B_k`` at each iterate):

    min_{Lambda >= 0}  J(Theta, Lambda)   (eq. 6 with the poses of eq. 7 substituted).

Its residuals are ``sqrt(Q) (x_o(k) - x_d(k))`` and ``sqrt(R) Lambda(k)``; only the first
depend non-linearly on ``Lambda`` (through the heading in ``Rbar(theta_o)``), so a
projected Gauss-Newton method converges in a few iterations. Each step solves the
bound-constrained quadratic model (:func:`~drake_push.planning.bound_qp.bound_qp`: active
sets, an interior point when they cycle, every system O(N) through the state-space form
of the rollout's sensitivity) and is safeguarded by an Armijo line search on the true
cost; ``linear_algebra="dense"`` keeps the dense 3N x 3N Cholesky systems (O(N^3)) as the
reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_push.planning.bound_qp import bound_qp
from drake_push.planning.problem import PushingProblem
from drake_push.planning.sensitivity import Sensitivity, sensitivity

__all__ = ["ForceSolution", "Sensitivity", "sensitivity", "solve_forces"]


@dataclass
class ForceSolution:
    lam: np.ndarray  # N x 2n optimal cone coefficients
    cost: float  # J(Theta, Lambda*)
    iterations: int  # Gauss-Newton iterations
    kkt_residual: float  # max projected-gradient entry at the answer
    converged: bool
    active: np.ndarray  # boolean mask of Lambda entries at their bound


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
    B = None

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
        if problem.slide_weight > 0:  # the slide term's residuals and blocks at this iterate
            res, B = problem.slide_residuals(theta, lam)
            g = g + np.einsum("kpm,kp->km", B, res).ravel()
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
        y, active = bound_qp(A, r, c, active, B=B, linear_algebra=linear_algebra)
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
