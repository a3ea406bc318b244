import numpy as np
import pytest
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

from drake_push.planning.force_solver import Sensitivity, sensitivity, solve_forces
from drake_push.planning.problem import PushingProblem
from drake_push.scenario import load_scenario, replace


@pytest.fixture
def tiny():
    # the paper's orientation weight 1 (the default q_position a^2 makes these far-off
    # test configurations' inner problems slow to converge)
    s = replace(load_scenario("paper_bspline_3"), optimizer={"knots": 10, "q_orientation": 1.0})
    return PushingProblem.from_scenario(s)


def test_sensitivity_against_finite_differences(tiny, rng):
    theta = np.array([5.1, 4.6, 3.6])
    lam = rng.random((10, 6))
    S = sensitivity(tiny, tiny.mobility_map(theta), lam)
    h = 1e-6
    for j, c in [(0, 0), (3, 4), (9, 5), (5, 1)]:
        E = np.zeros_like(lam)
        E[j, c] = h
        fd = (tiny.predict(theta, lam + E)[1:] - tiny.predict(theta, lam - E)[1:]) / (2 * h)
        np.testing.assert_allclose(S[:, :, j, c], fd, atol=1e-8)


def test_structured_operator_equals_dense(tiny, rng):
    theta = np.array([5.1, 4.6, 3.6])
    lam = rng.random((10, 6))
    M = tiny.mobility_map(theta)
    A = np.sqrt(np.tile(tiny.q, 10))[:, None] * sensitivity(tiny, M, lam).reshape(30, 60)
    op = Sensitivity(tiny, M, lam)
    x, y, d = rng.normal(size=60), rng.normal(size=30), rng.random(60)
    np.testing.assert_allclose(op.matvec(x), A @ x, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(op.rmatvec(y), A.T @ y, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(op.gram(d), (A * d) @ A.T, rtol=1e-12, atol=1e-8)


@pytest.mark.parametrize("theta", [[5.5, 4.7, 3.9], [5.1, 4.6, 3.6], [0.5, -1.0, -2.5]])
def test_inner_solution_matches_lbfgsb(tiny, theta):
    """Independent method: SciPy's L-BFGS-B on the same bound-constrained problem."""
    theta = np.array(theta)
    sol = solve_forces(tiny, theta)
    assert sol.converged

    def fun(x):
        lam = x.reshape(10, 6)
        J, _, dlam = tiny.tracking_and_gradient(theta, lam)
        return J + tiny.effort(lam), (dlam + tiny.r * lam).ravel()

    ref = minimize(
        fun,
        np.full(60, tiny.lambda_min),
        jac=True,
        method="L-BFGS-B",
        bounds=[(tiny.lambda_min, None)] * 60,  # eq. 9 with the loop's preload
        options={"maxiter": 20000, "ftol": 1e-15, "gtol": 1e-12},
    )
    assert sol.cost <= ref.fun + 1e-7 * abs(ref.fun)
    np.testing.assert_allclose(sol.cost, ref.fun, rtol=1e-6)
    assert tiny.lambda_min > 0 and np.all(sol.lam >= tiny.lambda_min)


def test_value_function_gradient_is_the_partial_gradient(tiny):
    """Envelope theorem: d/dTheta min_Lambda J = dJ/dTheta at Lambda* (finite differences)."""
    theta = np.array([5.2, 4.4, 3.3])
    sol = solve_forces(tiny, theta, tolerance=1e-10)
    _, dtheta, _ = tiny.tracking_and_gradient(theta, sol.lam)
    h = 1e-5
    fd = []
    for e in np.eye(3):
        plus = solve_forces(tiny, theta + h * e, sol.lam, tolerance=1e-10).cost
        minus = solve_forces(tiny, theta - h * e, sol.lam, tolerance=1e-10).cost
        fd.append((plus - minus) / (2 * h))
    np.testing.assert_allclose(dtheta, fd, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("theta", [[5.24, 4.17, 3.14], [5.3, 3.8, 3.1], [5.6, 3.6, 3.1]])
def test_banded_inner_solve_and_gradient_equal_the_dense_path_and_finite_differences(theta):
    """The O(N) active-set systems change no digit that matters: on paper_bspline_3's own
    weights (N = 60), Lambda*, J* and the reduced gradient dJ*/dTheta (envelope theorem)
    agree with the dense 3N x 3N Cholesky path, and the gradient with central finite
    differences of J*(Theta) (each a converged inner solve)."""
    p = PushingProblem.from_scenario(
        replace(load_scenario("paper_bspline_3"), optimizer={"knots": 60})
    )
    theta = np.array(theta)
    with threadpool_limits(1, user_api="blas"):  # as the optimiser runs (dense BLAS contends)
        banded = solve_forces(p, theta, tolerance=1e-9)
        dense = solve_forces(p, theta, tolerance=1e-9, linear_algebra="dense")
    assert banded.converged and dense.converged
    assert banded.active.any()  # some bounds are active: the active sets are exercised
    assert banded.cost == pytest.approx(dense.cost, rel=1e-11)
    np.testing.assert_allclose(banded.lam, dense.lam, atol=1e-6 * np.abs(dense.lam).max())
    _, gradient, _ = p.tracking_and_gradient(theta, banded.lam)
    _, dense_gradient, _ = p.tracking_and_gradient(theta, dense.lam)
    # both Lambda* are converged to round-off (projected gradients ~5e-7), which moves the
    # partial gradient by ~1e-6 of its size
    scale = np.abs(dense_gradient).max()
    np.testing.assert_allclose(gradient, dense_gradient, rtol=0, atol=1e-5 * scale)
    h = 1e-5
    fd = []
    for e in np.eye(3):
        plus = solve_forces(p, theta + h * e, banded.lam, tolerance=1e-9).cost
        minus = solve_forces(p, theta - h * e, banded.lam, tolerance=1e-9).cost
        fd.append((plus - minus) / (2 * h))
    np.testing.assert_allclose(gradient, fd, rtol=0, atol=1e-5 * scale)
