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


def test_friction_turns_it_against_the_ellipses_closed_form(ellipse, rng):
    # On the ellipse p = (a cos u, b sin u) the normal's lever over the friction's is
    # (a^2 - b^2) |sin u cos u| / (a b): a grasp's torque comes from friction where that
    # ratio is below mu at every contact
    from drake_push.model.grasp import friction_turns_it

    a, b = ellipse.a, ellipse.b
    for _ in range(200):
        theta = rng.uniform(0, 2 * np.pi, rng.integers(1, 5))
        mu = rng.uniform(0.05, 1.5)
        geo = ellipse.contact(theta)
        u = np.arctan2(geo.p_BC[:, 1] / b, geo.p_BC[:, 0] / a)
        ratio = (a**2 - b**2) * np.abs(np.sin(u) * np.cos(u)) / (a * b)
        if np.min(np.abs(ratio - mu)) < 1e-9:
            continue
        assert friction_turns_it(geo, mu) == bool(np.all(ratio < mu))
    # the paper's 2-robot plans: under the middle and at the tip, both normals through
    # the centre; one robot at the shoulder (u = pi/4, ratio 1.05 here) has the lever
    assert friction_turns_it(ellipse.contact(np.array([1.5 * np.pi, np.pi])), 0.2)
    shoulder = np.arctan2(b * np.sin(np.pi / 4), a * np.cos(np.pi / 4))
    assert not friction_turns_it(ellipse.contact(np.array([1.5 * np.pi, shoulder])), 0.2)


def test_friction_turns_it_against_the_boxs_closed_form(rng):
    # On a sharp 0.6 x 0.4 m box a contact at x on a long side has lever ratio |x| / 0.2,
    # one at y on a short side |y| / 0.3 (the normal's lever over the friction's)
    from drake_push.model.grasp import friction_turns_it
    from drake_push.model.polygon import rectangle

    box, hl, hw = rectangle(0.6, 0.4), 0.3, 0.2
    checked = 0
    for _ in range(400):
        theta = rng.uniform(0, 2 * np.pi, rng.integers(1, 5))
        mu = rng.uniform(0.05, 1.5)
        geo = box.contact(theta, 0.05)
        if np.any(np.max(np.abs(geo.z), axis=1) < 1 - 1e-9):
            continue  # a robot at a corner: its normal points from the vertex to it
        long_side = np.abs(geo.z[:, 1]) > 0.5
        ratio = np.where(long_side, np.abs(geo.p_BC[:, 0]) / hw, np.abs(geo.p_BC[:, 1]) / hl)
        if np.min(np.abs(ratio - mu)) < 1e-9:
            continue
        assert friction_turns_it(geo, mu) == bool(np.all(ratio < mu))
        checked += 1
    assert checked > 100
