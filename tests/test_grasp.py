import numpy as np

from drake_push.model.grasp import grasp_block_derivatives, grasp_blocks, grasp_matrix


def test_grasp_matrix_against_hand_derived_wrench(ellipse):
    # Contact at the bottom (theta = 3 pi / 2): point (0, -b), tangent +x, inward normal +y.
    # A push f_n = 2 N with f_t = 0.5 N gives w = [0.5, 2, (0)(2) - (-0.1)(0.5)].
    G = grasp_matrix(ellipse.contact(np.array([1.5 * np.pi])))
    np.testing.assert_allclose(G @ [0.5, 2.0], [0.5, 2.0, 0.05], atol=1e-14)
    # Contact at the right end (theta = 0): point (a, 0), tangent +y, normal -x.
    G = grasp_matrix(ellipse.contact(np.array([0.0])))
    np.testing.assert_allclose(G @ [1.0, 3.0], [-3.0, 1.0, 0.25 * 1.0], atol=1e-14)


def test_grasp_is_sum_of_point_forces_and_moments(ellipse, rng):
    theta = rng.uniform(0, 2 * np.pi, 4)
    geo = ellipse.contact(theta)
    F = rng.normal(size=8)
    w = grasp_matrix(geo) @ F
    f_B = np.einsum("nij,nj->ni", geo.R_BC, F.reshape(4, 2))
    torque = np.sum(geo.p_BC[:, 0] * f_B[:, 1] - geo.p_BC[:, 1] * f_B[:, 0])
    np.testing.assert_allclose(w, [*f_B.sum(0), torque], atol=1e-14)


def test_grasp_block_derivative_against_finite_differences(ellipse):
    theta = np.linspace(0.2, 6.0, 9)
    h = 1e-6
    fd = (grasp_blocks(ellipse.contact(theta + h)) - grasp_blocks(ellipse.contact(theta - h))) / (
        2 * h
    )
    np.testing.assert_allclose(grasp_block_derivatives(ellipse.contact(theta)), fd, atol=1e-7)
