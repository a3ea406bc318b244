"""The O(N) linear algebra of the inner solver against dense references."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from drake_push.planning.banded import band_of_block_tridiagonal, solve_block_tridiagonal
from drake_push.planning.bound_qp import QuadraticModel, active_set, bound_qp, interior_point
from drake_push.planning.problem import PushingProblem
from drake_push.planning.sensitivity import Sensitivity
from drake_push.scenario import load_scenario, replace

THETA = np.array([5.1, 4.6, 3.6])
SCHEDULE = np.array([[5.1, 4.6, 3.6], [5.3, 4.4, 3.4], [5.5, 4.2, 3.2]])


def _block_tridiagonal(rng, N, b):
    """A random symmetric positive-definite block-tridiagonal matrix: its blocks and the
    dense matrix."""
    lower = rng.normal(size=(N - 1, b, b))
    diagonal = rng.normal(size=(N, b, b))
    diagonal = diagonal @ diagonal.transpose(0, 2, 1) + 2 * b * np.eye(b)
    dense = np.zeros((N * b, N * b))
    for i in range(N):
        dense[i * b : (i + 1) * b, i * b : (i + 1) * b] = diagonal[i]
    for i in range(N - 1):
        dense[(i + 1) * b : (i + 2) * b, i * b : (i + 1) * b] = lower[i]
        dense[i * b : (i + 1) * b, (i + 1) * b : (i + 2) * b] = lower[i].T
    return diagonal, lower, dense


@pytest.mark.parametrize(("N", "b"), [(2, 3), (7, 3), (5, 2), (4, 1)])
def test_block_tridiagonal_band_and_solve_against_dense(rng, N, b):
    diagonal, lower, dense = _block_tridiagonal(rng, N, b)
    ab = band_of_block_tridiagonal(diagonal, lower)
    u = 2 * b - 1
    for r in range(N * b):  # LAPACK's upper band storage, entry by entry
        for c in range(r, min(N * b, r + u + 1)):
            assert ab[u + r - c, c] == dense[r, c]
    rhs = rng.normal(size=N * b)
    np.testing.assert_allclose(
        solve_block_tridiagonal(diagonal, lower, rhs), np.linalg.solve(dense, rhs), rtol=1e-10
    )


def test_a_matrix_that_is_not_positive_definite_is_refused(rng):
    diagonal, lower, _ = _block_tridiagonal(rng, 4, 3)
    diagonal[2] = -np.eye(3)
    with pytest.raises(np.linalg.LinAlgError):
        solve_block_tridiagonal(diagonal, lower, np.ones(12))


def _problem(knots=12, segments=1):
    s = replace(load_scenario("paper_bspline_3"), optimizer={"knots": knots, "segments": segments})
    return PushingProblem.from_scenario(s)


@pytest.fixture(params=["fixed", "schedule"])
def operator(request, rng):
    """The weighted sensitivity A at random Lambda, with its dense matrix."""
    p, theta = (_problem(), THETA) if request.param == "fixed" else (_problem(12, 3), SCHEDULE)
    lam = p.initial_lambda(theta) + 0.2 * rng.random((12, 6))
    op = Sensitivity(p, p.knot_mobility(theta), lam)
    A = np.column_stack([op.matvec(e) for e in np.eye(72)])
    return p, theta, op, A


def test_state_space_form_is_the_sensitivity(operator, rng):
    """``S = L^{-1} B``: the rollout of z(k+1) = A_k z(k) + B_k x(k) from z(0) = 0."""
    p, _, op, A = operator
    x = rng.normal(size=(12, 6))
    z, Z = np.zeros(3), []
    for k in range(12):
        transition = np.eye(3)
        transition[:2, 2] = op.heading_coupling[k]
        z = transition @ z + op.B[k] @ x[k]
        Z.append(z)
    np.testing.assert_allclose(np.sqrt(p.q) * np.array(Z), (A @ x.ravel()).reshape(12, 3))


@pytest.mark.parametrize("kind", ["diagonal", "diagonal with zeros", "blocks"])
def test_woodbury_product_against_the_dense_inverse(operator, rng, kind):
    """``A' (I + A D A')^{-1} A b`` by the banded solve equals the dense formula."""
    _, _, op, A = operator
    if kind == "blocks":
        G = rng.normal(size=(12, 6, 6))
        d = G @ G.transpose(0, 2, 1)
        D = np.zeros((72, 72))
        for k in range(12):
            D[6 * k : 6 * k + 6, 6 * k : 6 * k + 6] = d[k]
    else:
        d = rng.random(72) + 0.1
        if kind == "diagonal with zeros":
            d[rng.random(72) < 0.4] = 0.0
        D = np.diag(d)
    b = rng.normal(size=72)
    dense = A.T @ np.linalg.solve(np.eye(36) + A @ D @ A.T, A @ b)
    np.testing.assert_allclose(op.woodbury(d, b), dense, rtol=1e-9, atol=1e-9 * np.abs(dense).max())
    np.testing.assert_allclose(op.gram(d), A @ D @ A.T, rtol=1e-10, atol=1e-9)


@pytest.mark.parametrize("slide", [False, True])
@pytest.mark.parametrize("linear_algebra", ["banded", "dense"])
def test_face_solve_and_interior_point_against_dense_references(
    operator, rng, slide, linear_algebra
):
    """The face solve is ``H_FF^{-1}``; the interior point, its active-set polish and the
    whole bound QP reach the minimiser scipy's ``lsq_linear`` finds."""
    p, _, op, A = operator
    r = np.tile(p.r, 12)
    B = rng.normal(size=(12, 3, 6)) if slide else None
    model = QuadraticModel(op, r, B, linear_algebra)
    B_dense = np.zeros((36, 72))
    if slide:
        for k in range(12):
            B_dense[3 * k : 3 * k + 3, 6 * k : 6 * k + 6] = B[k]
    H = A.T @ A + np.diag(r) + B_dense.T @ B_dense
    free = rng.random(72) < 0.7
    v = rng.normal(size=72)
    z = model.face_solve(free, v)
    np.testing.assert_allclose(z[free], np.linalg.solve(H[np.ix_(free, free)], v[free]))
    assert np.all(z[~free] == 0)
    c = 5.0 * rng.normal(size=72)
    stacked = np.vstack([A, np.diag(np.sqrt(r)), B_dense])
    rhs = np.concatenate([np.zeros(36), -c / np.sqrt(r), np.zeros(36)])
    ref = lsq_linear(stacked, rhs, bounds=(0, np.inf), tol=1e-14, lsmr_tol="auto").x
    x, mult, converged = interior_point(model, c, np.zeros(72))
    assert converged and np.all(x > 0) and np.all(mult > 0)
    np.testing.assert_allclose(x, ref, atol=1e-5)  # to its tolerance; the polish is exact
    polished, _, done = active_set(model, c, x < mult, 5)
    assert done
    np.testing.assert_allclose(polished, ref, atol=1e-7)
    g = H @ polished + c  # KKT: stationary on the free entries, multipliers >= 0 (to the
    # round-off of |H| ~ 1e5)
    assert np.max(np.abs(np.where(polished > 0, g, np.minimum(g, 0.0)))) < 1e-12 * np.abs(H).max()
    # the bound QP without active-set iterations goes through the same interior point
    y, _ = bound_qp(op, r, c, np.zeros(72, dtype=bool), max_iterations=0, B=B)
    np.testing.assert_allclose(y, ref, atol=1e-7)


def test_an_unknown_linear_algebra_is_refused(operator):
    p, _, op, _ = operator
    with pytest.raises(ValueError, match="linear_algebra"):
        QuadraticModel(op, np.tile(p.r, 12), None, "sparse")
