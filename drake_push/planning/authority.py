"""The wrench authority of a plan: how far the loop can move each knot's wrench.

The plan of eq. 6-9 asks the contacts for the body wrench ``w_k = G Fhat Lambda_k`` at
knot k. The closed loop then asks for ``w_k`` plus a correction (eq. 10), and the
allocator (eq. 13) can only give what the contacts' friction cones span. A plan whose
wrench sits on the edge of that set has no authority in some direction: the
effort-optimal forces lie on a cone's edge or at the preload, and the loop cannot push
back against an error that way (``docs/authority.md``).

For each knot and each of six body-frame directions ``d`` (force +x, -x, +y, -y [N];
torque +-rho [N m], rho the object's largest radius) the authority is the largest share
``t`` of the knot's force ``|f_k|`` that the wrench can move along ``d``:

    t(d) = max t   s.t.  G Fhat lam = w_k + t |f_k| d,
                         lam >= lambda_min,  sum(lam) <= budget * sum(Lambda_k),

a small linear program (:func:`knots_authority`, checked against
``scipy.optimize.linprog`` in :func:`knot_authority`). ``sum(lam)`` is the sum of the
cone-edge forces (unit edges: the total normal force over cos atan mu), and the budget
(twice the plan's) keeps a squeeze from counting as authority without bound. A knot's
authority is its smallest ``t``; a plan's is the median over its knots.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
from scipy.optimize import linprog

from drake_push.planning.problem import PushingProblem

EFFORT_BUDGET = 2.0  # the loop may ask for up to this times the plan's total normal force [-]
MIN_FORCE = 1e-9  # knots whose planned force is below this are left out [N]


def wrench_generators(problem: PushingProblem, theta) -> np.ndarray:
    """``G Fhat`` at each knot, (N, 3, 2n): the body wrench per unit cone coefficient
    (a schedule's segment at each knot, as :meth:`PushingProblem.knot_mobility`)."""
    generators = problem.grasp_map(theta) @ problem.Fhat
    if generators.ndim == 2:
        return np.broadcast_to(generators, (problem.num_knots, *generators.shape))
    return generators[problem.segments]


def directions(rho: float) -> np.ndarray:
    """The six body-frame directions of the measure, (6, 3): +-x, +-y [N], +-rho [N m]."""
    return np.array(
        [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, rho], [0, 0, -rho]], dtype=float
    )


def knot_authority(
    generators: np.ndarray, lam: np.ndarray, lambda_min: float, rho: float
) -> np.ndarray:
    """``t(d)`` of the module docstring for one knot, (6,), by ``scipy.optimize.linprog``
    (the reference of :func:`knots_authority`): ``generators`` (3, m) its ``G Fhat``,
    ``lam`` (m,) its planned cone coefficients. NaN when the knot's force is below
    :data:`MIN_FORCE`; 0 where the wrench cannot move along ``d`` at all."""
    w = generators @ lam
    force = float(np.linalg.norm(w[:2]))
    if force < MIN_FORCE:
        return np.full(6, np.nan)
    m = generators.shape[1]
    c = np.zeros(m + 1)
    c[-1] = -1.0  # maximise t
    A_ub = np.concatenate([np.ones(m), [0.0]])[None]
    b_ub = [EFFORT_BUDGET * float(np.sum(lam))]
    bounds = [(lambda_min, None)] * m + [(0.0, None)]
    out = np.zeros(6)
    for j, d in enumerate(directions(rho)):
        A_eq = np.hstack([generators, -(force * d)[:, None]])
        result = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=w, bounds=bounds, method="highs")
        out[j] = result.x[-1] if result.status == 0 else 0.0
    return out


def knots_authority(
    generators: np.ndarray, lam: np.ndarray, lambda_min: float, rho: float
) -> np.ndarray:
    """``t(d)`` at many knots at once, (N, 6): ``generators`` (N, 3, m), ``lam`` (N, m).

    The linear program in standard form (``y = lam - lambda_min >= 0``, a slack ``s``
    for the budget, ``t >= 0``) has four equality rows, so an optimum with ``t > 0`` is a
    basic solution whose basis is ``t`` and three of the ``m + 1`` other columns. Every
    such basis is solved (a batch of 4 x 4 systems) and the largest ``t`` of the
    feasible ones kept; none feasible means the optimum is ``t = 0``. Exact where the
    generators span the wrench space (rank 3), and 30-80 times faster than one
    ``linprog`` per direction (``benchmarks/bench_authority.py``). With fewer independent
    generators (one robot, or two without friction) every basis is singular and every
    direction reads 0, where :func:`knot_authority` finds those within their span; the
    knot's smallest ``t`` is 0 either way (a span of two misses a direction).
    """
    N, _, m = generators.shape
    w = np.einsum("kij,kj->ki", generators, lam)
    force = np.linalg.norm(w[:, :2], axis=1)
    # the columns of y and s: wrench rows over a budget row of ones (zero for wrench of s)
    columns = np.zeros((N, 4, m + 1))
    columns[:, :3, :m] = generators
    columns[:, 3, :] = 1.0
    rhs = np.concatenate(
        [
            w - lambda_min * generators.sum(axis=2),
            (EFFORT_BUDGET * lam.sum(axis=1) - m * lambda_min)[:, None],
        ],
        axis=1,
    )  # (N, 4)
    triples = np.array(list(combinations(range(m + 1), 3)))  # (T, 3)
    basis = np.zeros((N, len(triples), 4, 4))
    basis[..., :3] = np.moveaxis(columns[:, :, triples], 1, -2)  # (N, T, 4, 3)
    out = np.zeros((N, 6))
    scale = np.maximum(np.abs(rhs).max(axis=1), MIN_FORCE)  # (N,)
    for j, d in enumerate(directions(rho)):
        basis[..., :3, 3] = -(force[:, None] * d)[:, None, :]
        det = np.linalg.det(basis)  # linear in the force (only t's column carries it)
        regular = np.abs(det) > 1e-12 * np.maximum(force, MIN_FORCE)[:, None]
        safe = np.where(regular[..., None, None], basis, np.eye(4))
        y = np.linalg.solve(safe, np.broadcast_to(rhs[:, None, :, None], (*safe.shape[:2], 4, 1)))
        y = y[..., 0]
        tolerance = 1e-9 * scale[:, None, None]
        exact = np.abs(np.einsum("ktij,ktj->kti", basis, y) - rhs[:, None]) <= tolerance
        feasible = regular & np.all(y >= -tolerance, axis=2) & np.all(exact, axis=2)
        out[:, j] = np.max(np.where(feasible, np.maximum(y[..., 3], 0.0), 0.0), axis=1)
    out[force < MIN_FORCE] = np.nan
    return out


def authority_per_knot(problem: PushingProblem, theta, lam: np.ndarray) -> np.ndarray:
    """``t(d)`` at every knot, (N, 6): the plan ``theta`` with cone coefficients ``lam``."""
    generators = wrench_generators(problem, theta)
    return knots_authority(generators, lam, problem.lambda_min, float(problem.shape.max_radius))


def authority(problem: PushingProblem, theta, lam: np.ndarray) -> float:
    """The plan's authority: the median over its knots of the smallest ``t(d)`` [-];
    NaN when no knot has a force."""
    per_knot = np.min(authority_per_knot(problem, theta, lam), axis=1)
    finite = per_knot[np.isfinite(per_knot)]
    return float(np.median(finite)) if finite.size else float("nan")
