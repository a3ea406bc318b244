import numpy as np
import pytest

from drake_push.model.polygon import Polygon
from drake_push.model.shapes import Ellipse, nearest_places


def test_perimeter_points_lie_on_the_ellipse_at_their_polar_angle(ellipse):
    theta = np.linspace(0, 2 * np.pi, 37)
    p, _, _ = ellipse.perimeter(theta)
    np.testing.assert_allclose(p[:, 0] ** 2 / 0.25**2 + p[:, 1] ** 2 / 0.1**2, 1.0, atol=1e-12)
    np.testing.assert_allclose(
        np.unwrap(np.arctan2(p[:, 1], p[:, 0])), np.unwrap(theta), atol=1e-12
    )


def test_axis_points(ellipse):
    geo = ellipse.contact(np.array([0.0, np.pi / 2, np.pi, 1.5 * np.pi]), robot_radius=0.05)
    np.testing.assert_allclose(geo.p_BC, [[0.25, 0], [0, 0.1], [-0.25, 0], [0, -0.1]], atol=1e-15)
    # inward normals point to the centre, tangents counter-clockwise
    np.testing.assert_allclose(geo.z, [[-1, 0], [0, -1], [1, 0], [0, 1]], atol=1e-15)
    np.testing.assert_allclose(geo.t, [[0, 1], [-1, 0], [0, -1], [1, 0]], atol=1e-15)
    np.testing.assert_allclose(geo.p_BR, [[0.3, 0], [0, 0.15], [-0.3, 0], [0, -0.15]], atol=1e-15)


def test_normal_is_minus_normalised_gradient(ellipse):
    theta = np.linspace(0.1, 6.2, 25)
    geo = ellipse.contact(theta)
    grad = geo.p_BC / np.array([0.25**2, 0.1**2])
    np.testing.assert_allclose(
        geo.z, -grad / np.linalg.norm(grad, axis=1, keepdims=True), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(geo.R_BC), 1.0, atol=1e-12)


@pytest.mark.parametrize("field", ["p_BC", "t", "z", "p_BR"])
def test_derivatives_against_central_differences(ellipse, field):
    theta = np.linspace(0.05, 6.2, 19)
    h = 1e-6
    geo = ellipse.contact(theta, 0.05)
    fd = (
        getattr(ellipse.contact(theta + h, 0.05), field)
        - getattr(ellipse.contact(theta - h, 0.05), field)
    ) / (2 * h)
    analytic = {"p_BC": geo.dp_BC, "t": geo.dt, "z": geo.dz, "p_BR": geo.dp_BR}[field]
    np.testing.assert_allclose(analytic, fd, atol=1e-7)


def test_second_derivative_of_perimeter(ellipse):
    theta = np.linspace(0.05, 6.2, 19)
    h = 1e-5
    _, dp_plus, _ = ellipse.perimeter(theta + h)
    _, dp_minus, _ = ellipse.perimeter(theta - h)
    _, _, ddp = ellipse.perimeter(theta)
    np.testing.assert_allclose(ddp, (dp_plus - dp_minus) / (2 * h), atol=1e-7)


def test_circle_reduces_to_polar_frame():
    circle = Ellipse(0.2, 0.2)
    theta = np.array([0.3, 2.0])
    geo = circle.contact(theta)
    np.testing.assert_allclose(geo.z, -np.stack([np.cos(theta), np.sin(theta)], 1), atol=1e-14)


@pytest.mark.parametrize("a,b", [(0.0, 0.1), (-1.0, 0.1), (0.2, float("nan"))])
def test_bad_axes_are_rejected(a, b):
    with pytest.raises(ValueError, match="semi-axis"):
        Ellipse(a, b)


@pytest.mark.parametrize(
    "shape",
    [
        Ellipse(0.5, 0.2),
        Polygon([[0.2, 0.15], [-0.2, 0.15], [-0.2, -0.15], [0.2, -0.15]], corner_radius=0.01),
    ],
    ids=["ellipse", "box"],
)
def test_nearest_places_are_the_nearest_points_of_the_centres_curve(shape):
    """nearest_places against a brute-force search of the robot centres' curve: points
    a few centimetres along and off the curve from each start angle (the box's include
    its rounded corners), and the arc-length limit."""
    r = 0.05
    rng = np.random.default_rng(3)
    theta = rng.uniform(0.0, 2 * np.pi, 40)
    g = shape.contact(theta, r)
    speed = np.linalg.norm(g.dp_BR, axis=1)
    along = shape.contact(theta + rng.uniform(-0.04, 0.04, 40) / speed, r)
    q = along.p_BR + rng.uniform(-0.005, 0.01, 40)[:, None] * along.n  # off the curve
    got = nearest_places(shape, theta, q, r, 0.06)
    fine = np.linspace(0.0, 2 * np.pi, 200001)
    curve = shape.contact(fine, r).p_BR
    for k in range(40):
        window = np.abs(np.angle(np.exp(1j * (fine - theta[k])))) < 0.12 / speed[k]
        best = curve[window][np.argmin(np.linalg.norm(curve[window] - q[k], axis=1))]
        found = shape.contact(got[k : k + 1], r).p_BR[0]
        assert np.linalg.norm(found - q[k]) <= np.linalg.norm(best - q[k]) + 1e-6
    limited = nearest_places(shape, theta, q, r, 0.01)
    np.testing.assert_array_less(np.abs(limited - theta) * speed, 0.01 + 1e-12)
