import numpy as np

from drake_push.tasks import bspline_task, piecewise_linear_task, polynomial_task


def test_velocity_is_the_derivative_of_the_pose():
    task = bspline_task([[0, 0], [0, 0.3], [0.2, 0.6], [0.6, 0.7]], 4, 20.0)
    t = np.linspace(1, 19, 7)
    h = 1e-5
    Xp, _ = task.sample(t + h)
    Xm, _ = task.sample(t - h)
    _, V = task.sample(t)
    np.testing.assert_allclose(V, (Xp - Xm) / (2 * h), atol=1e-7)


def test_polynomial_matches_its_coefficients():
    task = polynomial_task([0.0, 0.0, 0.0, 0.8], [0.0, 1.2, 0.0, -0.3], 35.0, orientation=0.1)
    t = np.linspace(0, 35, 8)
    s = t / 35
    X, V = task.sample(t)
    np.testing.assert_allclose(X[:, 0], 0.8 * s**3, atol=1e-12)
    np.testing.assert_allclose(X[:, 1], 1.2 * s - 0.3 * s**3, atol=1e-12)
    np.testing.assert_allclose(X[:, 2], 0.1)
    np.testing.assert_allclose(V[:, 1], (1.2 - 0.9 * s**2) / 35, atol=1e-12)


def test_piecewise_linear_has_constant_speed():
    task = piecewise_linear_task([[0, 0], [0, 0.3], [0.3, 0.6]], 10.0)
    length = 0.3 + 0.3 * np.sqrt(2)
    _, V = task.sample(np.linspace(0.1, 9.9, 20))
    np.testing.assert_allclose(np.linalg.norm(V[:, :2], axis=1), length / 10.0, rtol=1e-12)
    np.testing.assert_allclose(task.path_length(), length, rtol=1e-4)  # sampling cuts the corner
