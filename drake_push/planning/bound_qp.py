"""The bound-constrained QP of each Gauss-Newton step of the inner solver.

    min 1/2 x'Hx + c'x   s.t.  x >= 0,        H = D + A'A,

with ``A = sqrt(Q) S`` the weighted sensitivity of the rollout (3N x 2nN,
:class:`~drake_push.planning.sensitivity.Sensitivity`) and ``D = diag(R)`` (or, with the
slide term, one m x m block per knot). :func:`bound_qp` tries primal-dual active sets from
the previous step's active set (:func:`active_set`), and if they cycle, Mehrotra's
interior-point method (:func:`interior_point`), whose answer the active sets polish.
Every iteration of either is one or two solves with ``H`` restricted to a set of free
entries (and shifted by a positive diagonal): O(N) by the banded solve of
:meth:`~drake_push.planning.sensitivity.Sensitivity.woodbury`, or O(N^3) by the dense
reference (``linear_algebra="dense"``).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from drake_push.planning.sensitivity import Sensitivity

LINEAR_ALGEBRA = ("banded", "dense")  # how the systems with H are solved


class QuadraticModel:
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


def active_set(model: QuadraticModel, c, active, max_iterations):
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


def interior_point(model: QuadraticModel, c, x, max_iterations=80, rtol=1e-10):
    """Mehrotra's predictor-corrector interior-point method for ``min 1/2 x'Hx + c'x``,
    ``x >= 0`` (multipliers ``z >= 0``, ``Hx + c = z``, ``x z = 0``): ``(x, z, converged)``.

    Each iteration solves twice with ``H + diag(z / x)``, a positive diagonal added to D
    (:meth:`QuadraticModel.face_solve` with every entry free): O(N). Its iteration count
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


def bound_qp(
    A: Sensitivity,
    r: np.ndarray,
    c: np.ndarray,
    active: np.ndarray,
    max_iterations=25,
    B: np.ndarray | None = None,
    linear_algebra: str = "banded",
):
    """``min 1/2 x'Hx + c'x`` s.t. ``x >= 0`` with ``H = D + A'A``
    (:class:`QuadraticModel`): ``(x, active)``.

    Primal-dual active sets from the guess ``active`` (one or two face solves once the
    Gauss-Newton iterations settle); if they cycle, the interior-point method, whose
    answer's active set is then polished by active sets (exact to round-off; if the
    polish fails too, the interior point itself, feasible).
    Every iteration of each is O(N).
    """
    model = QuadraticModel(A, r, B, linear_algebra)
    x, active, done = active_set(model, c, active, max_iterations)
    if done:
        return x, active
    x, z, _ = interior_point(model, c, x)
    polished, polished_active, done = active_set(model, c, x < z, 5)
    if done:
        return polished, polished_active
    return x, x < z
