import numpy as np

from drake_push.model.dynamics import body_to_world, rollout, step, world_to_body, wrap_angle


def test_rollout_equals_repeated_steps(rng):
    V = rng.normal(size=(50, 3)) * [0.05, 0.05, 0.2]
    x0 = np.array([0.1, -0.2, 0.7])
    X = rollout(x0, V, 0.1)
    x = x0.copy()
    for k in range(50):
        x = step(x, V[k], 0.1)
        np.testing.assert_allclose(X[k + 1], x, atol=1e-13)


def test_body_world_round_trip(rng):
    theta = rng.uniform(-3, 3, 5)
    V = rng.normal(size=(5, 3))
    np.testing.assert_allclose(world_to_body(theta, body_to_world(theta, V)), V, atol=1e-14)
    # a body x-velocity at heading pi/2 moves along world +y
    np.testing.assert_allclose(body_to_world(np.pi / 2, [1.0, 0, 0.3]), [0, 1, 0.3], atol=1e-15)


def test_wrap_angle():
    np.testing.assert_allclose(
        wrap_angle([np.pi, -np.pi, 3 * np.pi / 2, 0.1]), [np.pi, np.pi, -np.pi / 2, 0.1]
    )
