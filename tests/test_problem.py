import numpy as np

from drake_push.model.dynamics import step
from drake_push.planning.problem import PushingProblem


def test_tracking_gradient_against_finite_differences(small_scenario, rng):
    p = PushingProblem.from_scenario(small_scenario)
    theta = np.array([5.1, 4.6, 3.6])
    lam = p.initial_lambda(theta) + 0.1 * rng.random((p.num_knots, 6))
    _, dtheta, dlam = p.tracking_and_gradient(theta, lam)
    h = 1e-6
    fd = [
        (p.tracking(theta + h * e, lam) - p.tracking(theta - h * e, lam)) / (2 * h)
        for e in np.eye(3)
    ]
    np.testing.assert_allclose(dtheta, fd, rtol=1e-6)
    for k, j in [(0, 0), (5, 2), (19, 5), (10, 3)]:
        E = np.zeros_like(lam)
        E[k, j] = h
        fd = (p.tracking(theta, lam + E) - p.tracking(theta, lam - E)) / (2 * h)
        np.testing.assert_allclose(dlam[k, j], fd, rtol=1e-6, atol=1e-6)


def test_prediction_is_the_model_step_and_cost_the_weighted_sum(small_scenario, rng):
    p = PushingProblem.from_scenario(small_scenario)
    theta = np.array([5.5, 4.7, 3.9])
    lam = rng.random((p.num_knots, 6))
    X = p.predict(theta, lam)
    M = p.mobility_map(theta)
    x = p.X_d[0]
    J = 0.0
    for k in range(p.num_knots):
        x = step(x, M @ lam[k], p.dt)
        J += 0.5 * np.sum(p.q * (x - p.X_d[k + 1]) ** 2) + 0.5 * np.sum(p.r * lam[k] ** 2)
    np.testing.assert_allclose(X[-1], x, atol=1e-12)
    np.testing.assert_allclose(p.cost(theta, lam), J, rtol=1e-12)


def test_warm_start_tracks_the_task(small_scenario):
    p = PushingProblem.from_scenario(small_scenario)
    theta = np.array([5.5, 4.7, 3.9])
    lam = p.initial_lambda(theta)
    assert np.all(lam >= 0)
    err = np.linalg.norm(p.predict(theta, lam)[:, :2] - p.X_d[:, :2], axis=1)
    assert err.max() < 0.05  # measured 0.02 m on this coarse grid
