import numpy as np
import pytest

from drake_push.model.friction_cone import cone_edges, friction_cone_matrix, in_friction_cone


@pytest.mark.parametrize("mu", [0.0, 0.2, 1.0, 3.0])
def test_edges_are_unit_vectors_on_the_cone_boundary(mu):
    E = cone_edges(mu)
    np.testing.assert_allclose(np.linalg.norm(E, axis=0), 1.0)
    np.testing.assert_allclose(np.abs(E[0]), mu * E[1], atol=1e-14)  # |f_t| = mu f_n
    assert E[0, 0] >= 0 >= E[0, 1] and np.all(E[1] > 0)


def test_nonnegative_combinations_are_exactly_the_cone(rng):
    mu = 0.2
    Fhat = friction_cone_matrix(mu, 3)
    assert Fhat.shape == (6, 6)
    F = Fhat @ rng.uniform(0, 1, (6, 200))
    assert np.all(in_friction_cone(F.T.reshape(-1, 3, 2), mu))
    # and every cone force has a non-negative decomposition
    f = np.array([0.19, 1.0])
    lam = np.linalg.solve(cone_edges(mu), f)
    assert np.all(lam >= 0)
    f_out = np.array([0.21, 1.0])
    assert np.any(np.linalg.solve(cone_edges(mu), f_out) < 0)


def test_negative_mu_is_rejected():
    with pytest.raises(ValueError, match="mu"):
        cone_edges(-0.1)
