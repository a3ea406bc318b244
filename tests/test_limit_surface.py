import numpy as np
import pytest

from drake_push.model.limit_surface import GRAVITY, LimitSurface


@pytest.fixture
def ls():
    return LimitSurface(mass=0.3, inertia=0.0072, mu_floor=0.6, v_eps=1e-3)


def test_formula(ls, rng):
    V = rng.normal(size=(10, 3)) * [0.05, 0.05, 0.3]
    g2 = 0.0072 / 0.3
    expected = (
        0.6
        * 0.3
        * GRAVITY
        * V
        * [1, 1, g2]
        / np.sqrt(V[:, :1] ** 2 + V[:, 1:2] ** 2 + g2 * V[:, 2:] ** 2 + 1e-6)
    )
    np.testing.assert_allclose(ls.wrench(V), expected, rtol=1e-14)


def test_limits(ls):
    # pure translation well above v_eps: the force is mu_f m g along the motion
    f = ls.wrench([0.0, 0.5, 0.0])
    np.testing.assert_allclose(f, [0, 0.6 * 0.3 * GRAVITY, 0], rtol=1e-5)
    # pure spin: torque mu_f m g gamma
    tau = ls.wrench([0, 0, 10.0])[2]
    np.testing.assert_allclose(tau, 0.6 * 0.3 * GRAVITY * ls.gamma, rtol=1e-5)
    # zero twist: zero wrench, not NaN
    np.testing.assert_array_equal(ls.wrench([0, 0, 0]), [0, 0, 0])


def test_mobility_inverts_the_limit_surface_at_reference_speed(ls):
    v_ref = 0.04
    H = ls.mobility(v_ref)
    # a pure push of mu_f m g moves at v_ref; a torque of mu_f m g gamma spins at v_ref / gamma
    np.testing.assert_allclose(H @ [ls.max_friction_force, 0, 0], [v_ref, 0, 0])
    np.testing.assert_allclose(
        H @ [0, 0, ls.max_friction_force * ls.gamma], [0, 0, v_ref / ls.gamma]
    )
    # consistent with f_mu at that speed (v_eps -> 0)
    exact = LimitSurface(0.3, 0.0072, 0.6, v_eps=0.0)
    np.testing.assert_allclose(H @ exact.wrench([0, v_ref, 0]), [0, v_ref, 0])


@pytest.mark.parametrize("kwargs", [{"mass": 0}, {"inertia": -1}, {"mu_floor": -0.1}])
def test_bad_parameters(kwargs):
    args = {"mass": 0.3, "inertia": 0.0072, "mu_floor": 0.6} | kwargs
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        LimitSurface(**args)
