"""Polygons and rectangles behind the Shape interface: geometry against closed forms,
finite differences (on edges, round corners and across edge/arc junctions) and
independent computations (point-to-polygon distance, polar quadrature, shoelace)."""

import numpy as np
import pytest

from drake_push.errors import ConfigError
from drake_push.model.grasp import grasp_block_derivatives, grasp_blocks
from drake_push.model.limit_surface import (
    GRAVITY,
    footprint_friction,
    footprint_mean_radius,
    footprint_radius,
)
from drake_push.model.polygon import Polygon, ShapeError, max_corner_radius, rectangle
from drake_push.model.shape_factory import make_shape
from drake_push.model.shapes import Ellipse
from drake_push.planning.clearance import adjacent_distances_and_jacobian, pairwise_clearances
from drake_push.scenario import ObjectConfig

R = 0.05  # robot radius [m]
HEXAGON = [[0.25 * np.cos(a), 0.25 * np.sin(a)] for a in np.arange(6) * np.pi / 3]
TRIANGLE = [[0.0, 0.0], [0.4, 0.05], [0.1, 0.3]]
PENTAGON = [[0.1, -0.2], [0.35, 0.0], [0.2, 0.25], [-0.15, 0.2], [-0.2, -0.1]]

SHAPES = {
    "box": rectangle(0.6, 0.4),
    "rounded_box": rectangle(0.6, 0.4, 0.06),
    "hexagon": Polygon(HEXAGON),
    "triangle": Polygon(TRIANGLE),
    "rounded_pentagon": Polygon(PENTAGON, 0.03),
}


def _distance_to_polygon(points, shape: Polygon):
    """Distance from points outside to the footprint: distance to the core minus rc
    (brute force over the core's edges)."""
    q = shape.core
    a, b = q, np.roll(q, -1, axis=0)
    d = b - a
    f = np.clip(np.einsum("mkj,kj->mk", points[:, None, :] - a, d) / np.sum(d * d, axis=1), 0, 1)
    closest = a + f[..., None] * d
    return (
        np.min(np.linalg.norm(points[:, None, :] - closest, axis=2), axis=1) - shape.corner_radius
    )


@pytest.mark.parametrize("name", SHAPES)
def test_robot_centre_is_at_its_polar_angle_and_touches_the_object(name):
    shape = SHAPES[name]
    theta = np.linspace(-np.pi, 3 * np.pi, 401)
    geo = shape.contact(theta, R)
    # the parameter is the polar angle of the robot centre (unique, continuous)
    np.testing.assert_allclose(
        np.mod(np.arctan2(geo.p_BR[:, 1], geo.p_BR[:, 0]) - theta + np.pi, 2 * np.pi) - np.pi,
        0.0,
        atol=1e-12,
    )
    # the centre is r from the footprint, the contact point on it, r away along n
    np.testing.assert_allclose(_distance_to_polygon(geo.p_BR, shape), R, atol=1e-12)
    np.testing.assert_allclose(_distance_to_polygon(geo.p_BC, shape), 0.0, atol=1e-12)
    np.testing.assert_allclose(geo.p_BR - geo.p_BC, R * geo.n, atol=1e-12)
    # frames: unit, orthogonal, proper; the tangent along the robot centre's motion
    np.testing.assert_allclose(np.linalg.det(geo.R_BC), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.sum(geo.t * geo.dp_BR, axis=1), np.linalg.norm(geo.dp_BR, axis=1))


@pytest.mark.parametrize("name", SHAPES)
def test_normal_is_the_nearest_point_direction(name):
    """n is the direction from the nearest footprint point (independent brute force over
    a dense outline) to the robot centre."""
    shape = SHAPES[name]
    geo = shape.contact(np.linspace(0, 2 * np.pi, 97, endpoint=False), R)
    outline = shape.outline(20000)
    nearest = outline[np.argmin(np.linalg.norm(geo.p_BR[:, None] - outline[None], axis=2), axis=1)]
    np.testing.assert_allclose(geo.p_BC, nearest, atol=3e-4)


def _junctions(shape: Polygon, rho: float) -> np.ndarray:
    rel, first = shape._pieces(rho)
    return rel + first


@pytest.mark.parametrize("name", SHAPES)
@pytest.mark.parametrize("field", ["p_BC", "t", "z", "p_BR"])
def test_derivatives_against_central_differences_inside_pieces(name, field):
    shape = SHAPES[name]
    breaks = _junctions(shape, R + shape.corner_radius)
    # the midpoints of every piece: edges and (round or sharp) corners' arcs
    mids = 0.5 * (breaks + np.append(breaks[1:], breaks[0] + 2 * np.pi))
    h = 1e-6
    geo = shape.contact(mids, R)
    fd = (
        getattr(shape.contact(mids + h, R), field) - getattr(shape.contact(mids - h, R), field)
    ) / (2 * h)
    analytic = {"p_BC": geo.dp_BC, "t": geo.dt, "z": geo.dz, "p_BR": geo.dp_BR}[field]
    np.testing.assert_allclose(analytic, fd, atol=1e-7)


@pytest.mark.parametrize("name", SHAPES)
@pytest.mark.parametrize("field", ["p_BC", "t", "z", "p_BR"])
def test_one_sided_differences_across_edge_arc_junctions(name, field):
    """At each junction the values are continuous, and each side's derivative matches
    the one-sided difference from that side."""
    shape = SHAPES[name]
    theta = _junctions(shape, R + shape.corner_radius)
    h, eps = 1e-5, 1e-10
    d_name = {"p_BC": "dp_BC", "t": "dt", "z": "dz", "p_BR": "dp_BR"}[field]
    at = getattr(shape.contact(theta, R), field)
    left = getattr(shape.contact(theta - eps, R), field)
    right = getattr(shape.contact(theta + eps, R), field)
    np.testing.assert_allclose(left, at, atol=1e-8)
    np.testing.assert_allclose(right, at, atol=1e-8)

    def value(dtheta):
        return getattr(shape.contact(theta + dtheta, R), field)

    # second-order one-sided differences, each from its own side
    fd_left = (3 * at - 4 * value(-h) + value(-2 * h)) / (2 * h)
    fd_right = (-3 * at + 4 * value(h) - value(2 * h)) / (2 * h)
    np.testing.assert_allclose(getattr(shape.contact(theta - eps, R), d_name), fd_left, atol=2e-7)
    np.testing.assert_allclose(getattr(shape.contact(theta + eps, R), d_name), fd_right, atol=2e-7)


def test_sharp_corner_keeps_the_contact_at_the_vertex_while_the_frame_turns():
    box = SHAPES["box"]
    corner = np.array([0.3, 0.2])
    theta = np.arctan2(corner[1] + 0.5 * R, corner[0] + 0.5 * R)  # inside corner 1's arc
    geo = box.contact(np.array([theta]), R)
    np.testing.assert_allclose(geo.p_BC[0], corner, atol=1e-15)
    np.testing.assert_allclose(geo.dp_BC[0], 0.0, atol=1e-15)
    assert np.linalg.norm(geo.dz[0]) > 1.0
    assert np.isinf(geo.curvature[0])
    np.testing.assert_allclose(geo.centre_curvature, 1.0 / R)


def test_curvature_closed_forms():
    rounded = SHAPES["rounded_box"]
    rc = rounded.corner_radius
    breaks = _junctions(rounded, R + rc)
    mids = 0.5 * (breaks + np.append(breaks[1:], breaks[0] + 2 * np.pi))
    geo = rounded.contact(mids, R)
    arcs = np.arange(len(mids)) % 2 == 0
    np.testing.assert_allclose(geo.curvature[arcs], 1.0 / rc)
    np.testing.assert_allclose(geo.centre_curvature[arcs], 1.0 / (rc + R))
    np.testing.assert_allclose(geo.curvature[~arcs], 0.0, atol=1e-12)
    # ellipse: kappa = a b / (a^2 sin^2 t + b^2 cos^2 t)^(3/2) at the point (a cos t, b sin t)
    a, b = 0.25, 0.1
    geo = Ellipse(a, b).contact(np.linspace(0.1, 6.2, 23), R)
    t = np.arctan2(geo.p_BC[:, 1] / b, geo.p_BC[:, 0] / a)
    kappa = a * b / (a**2 * np.sin(t) ** 2 + b**2 * np.cos(t) ** 2) ** 1.5
    np.testing.assert_allclose(geo.curvature, kappa, rtol=1e-10)
    np.testing.assert_allclose(geo.centre_curvature, kappa / (1 + R * kappa), rtol=1e-10)


@pytest.mark.parametrize("name", SHAPES)
def test_grasp_derivatives_against_finite_differences(name):
    shape = SHAPES[name]
    theta = np.array([5.1, 3.9, 2.2, 0.7])
    h = 1e-6
    dG = grasp_block_derivatives(shape.contact(theta, R))
    fd = (grasp_blocks(shape.contact(theta + h, R)) - grasp_blocks(shape.contact(theta - h, R))) / (
        2 * h
    )
    np.testing.assert_allclose(dG, fd, atol=1e-7)


def _quadrature(shape, power, nodes=24):
    cuts = np.unique(
        np.concatenate(
            [np.linspace(0, 2 * np.pi, 65), np.mod(shape.radial_breakpoints(), 2 * np.pi)]
        )
    )
    x, w = np.polynomial.legendre.leggauss(nodes)
    lo, hi = cuts[:-1, None], cuts[1:, None]
    phi = 0.5 * (hi - lo) * x + 0.5 * (hi + lo)
    wt = 0.5 * (hi - lo) * w
    rho = shape.radial(phi)
    u = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    if power == 1:
        return np.sum((wt * rho**3 / 3)[..., None] * u, axis=(0, 1))
    return float(np.sum(wt * rho ** (power + 2) / (power + 2)))


@pytest.mark.parametrize("name", SHAPES)
def test_lamina_moments_against_polar_quadrature(name):
    """Area, centroid (the origin) and polar moment, exact decomposition vs quadrature."""
    shape = SHAPES[name]
    np.testing.assert_allclose(_quadrature(shape, 0), shape.area, rtol=1e-12)
    np.testing.assert_allclose(_quadrature(shape, 1), 0.0, atol=1e-14)
    np.testing.assert_allclose(_quadrature(shape, 2), shape.polar_moment, rtol=1e-12)


def test_lamina_closed_forms():
    box = SHAPES["box"]
    assert box.area == pytest.approx(0.24, rel=1e-14)
    assert box.lamina_inertia(0.4) == pytest.approx(0.4 * (0.6**2 + 0.4**2) / 12, rel=1e-14)
    rc = 0.06
    assert SHAPES["rounded_box"].area == pytest.approx(0.24 - (4 - np.pi) * rc**2, rel=1e-14)
    tri = Polygon(TRIANGLE)
    np.testing.assert_allclose(tri.shift, np.mean(TRIANGLE, axis=0), atol=1e-15)
    np.testing.assert_allclose(tri.vertices.mean(axis=0), 0.0, atol=1e-15)
    # a triangle's polar moment about its centroid: A (a^2 + b^2 + c^2) / 36
    sides = np.linalg.norm(np.roll(tri.vertices, -1, axis=0) - tri.vertices, axis=1)
    assert tri.polar_moment == pytest.approx(tri.area * np.sum(sides**2) / 36, rel=1e-13)
    # a regular hexagon of circumradius R0: area 3 sqrt(3)/2 R0^2, J/m = 5 R0^2 / 12
    hexagon = SHAPES["hexagon"]
    assert hexagon.area == pytest.approx(1.5 * np.sqrt(3) * 0.25**2, rel=1e-14)
    assert hexagon.lamina_inertia(1.0) == pytest.approx(5 * 0.25**2 / 12, rel=1e-13)
    assert hexagon.max_radius == pytest.approx(0.25)
    assert hexagon.min_radius == pytest.approx(0.25 * np.sqrt(3) / 2)


def test_rounded_corners_lie_inside_the_outline():
    """The rounded pentagon's outline lies inside the given one and touches every side."""
    rounded = SHAPES["rounded_pentagon"]
    v = np.asarray(PENTAGON, dtype=float)
    pts = rounded.outline(4000) + rounded.shift  # in the frame the vertices were given in
    d = np.roll(v, -1, axis=0) - v
    n = np.column_stack([d[:, 1], -d[:, 0]]) / np.linalg.norm(d, axis=1, keepdims=True)
    margin = np.sum(n * v, axis=1) - pts @ n.T  # (points, sides), >= 0 inside
    assert margin.min() > -1e-12
    np.testing.assert_allclose(margin.min(axis=0), 0.0, atol=1e-12)
    # the shift moved the footprint's own centroid to B's origin
    assert np.linalg.norm(rounded.shift - Polygon(PENTAGON).shift) > 1e-6


def test_footprint_limit_surface_against_closed_forms():
    # ellipse: the project's footprint_radius
    for a, b in [(0.5, 0.2), (0.25, 0.1), (0.2, 0.2)]:
        assert footprint_mean_radius(Ellipse(a, b)) == pytest.approx(
            footprint_radius(a, b), rel=1e-12
        )
    assert footprint_mean_radius(Ellipse(0.2, 0.2)) == pytest.approx(2 * 0.2 / 3, rel=1e-12)
    # rectangle 2a x 2b: int |x| dA = (2/3) [2 a b d + a^3 ln((b+d)/a) + b^3 ln((a+d)/b)]
    a, b = 0.3, 0.2
    d = np.hypot(a, b)
    closed = (2 / 3) * (2 * a * b * d + a**3 * np.log((b + d) / a) + b**3 * np.log((a + d) / b))
    friction = footprint_friction(SHAPES["box"], mass=0.4, mu_floor=0.6)
    assert friction.max_force == pytest.approx(0.6 * 0.4 * GRAVITY)
    assert friction.mean_radius == pytest.approx(closed / (4 * a * b), rel=1e-12)
    assert friction.max_moment == pytest.approx(0.6 * 0.4 * GRAVITY * closed / (4 * a * b))


def test_footprint_mean_radius_of_a_polygon_against_a_grid():
    shape = SHAPES["rounded_pentagon"]
    h = 0.0005
    x, y = np.meshgrid(np.arange(-0.4, 0.4, h) + h / 2, np.arange(-0.4, 0.4, h) + h / 2)
    p = np.column_stack([x.ravel(), y.ravel()])
    phi = np.arctan2(p[:, 1], p[:, 0])
    inside = np.linalg.norm(p, axis=1) <= shape.radial(phi)
    grid = np.mean(np.linalg.norm(p[inside], axis=1))
    assert footprint_mean_radius(shape) == pytest.approx(grid, rel=1e-4)
    assert inside.sum() * h**2 == pytest.approx(shape.area, rel=1e-3)


def test_clearance_on_one_side_and_its_jacobian():
    box = SHAPES["box"]
    # two robots on the box's long top side: their centres are on y = 0.25
    x = np.array([0.1, -0.05])
    theta = np.arctan2(0.2 + R, x)
    np.testing.assert_allclose(pairwise_clearances(box, theta, R), [0.15 - 2 * R], atol=1e-14)
    for shape in SHAPES.values():
        theta = np.array([5.3, 3.1, 1.4])
        _, J = adjacent_distances_and_jacobian(shape, theta, R)
        h = 1e-6
        fd = np.column_stack(
            [
                (
                    adjacent_distances_and_jacobian(shape, theta + h * e, R)[0]
                    - adjacent_distances_and_jacobian(shape, theta - h * e, R)[0]
                )
                / (2 * h)
                for e in np.eye(3)
            ]
        )
        np.testing.assert_allclose(J, fd, atol=1e-7)


@pytest.mark.parametrize(
    "vertices,match",
    [
        ([[0, 0], [0.1, 0.3], [0.4, 0.05]], "counter-clockwise"),
        ([[0, 0], [0.4, 0], [0.1, 0.1], [0.4, 0.4], [0, 0.4]], "reflex"),
        ([[0, 0], [0.2, 0], [0.4, 0], [0.2, 0.3]], "collinear"),
        ([[0, 0], [0.4, 0], [0.4, 0], [0.2, 0.3]], "coincide"),
        ([[0, 0], [0.4, 0]], "at least 3"),
        ([[0, 0], [0.4, 0], [0.8, 0]], "collinear|area"),
        ([[np.cos(a), np.sin(a)] for a in np.arange(5) * 4 * np.pi / 5], "intersects"),
        ([[0, 0], [0.4, float("nan")], [0.2, 0.3]], "finite"),
    ],
)
def test_bad_outlines_are_refused(vertices, match):
    with pytest.raises(ShapeError, match=match) as info:
        Polygon(vertices)
    assert info.value.field == "vertices"


def test_corner_radius_must_fit():
    assert max_corner_radius([[0.3, -0.2], [0.3, 0.2], [-0.3, 0.2], [-0.3, -0.2]]) == pytest.approx(
        0.2
    )
    with pytest.raises(ShapeError, match=r"corner_radius: must be in \[0, 0.2\)"):
        rectangle(0.6, 0.4, 0.2)
    with pytest.raises(ShapeError, match="corner_radius"):
        Polygon(TRIANGLE, 1.0)
    with pytest.raises(ShapeError, match="corner_radius"):
        Polygon(TRIANGLE, -0.01)
    with pytest.raises(ShapeError, match="size"):
        rectangle(0.0, 0.4)
    with pytest.raises(ValueError, match="robot_radius"):
        SHAPES["box"].contact(np.array([0.0]), 0.0)


def test_make_shape_names_the_field():
    assert make_shape(ObjectConfig()) == Ellipse(0.25, 0.10)
    box = make_shape(ObjectConfig(shape="rectangle", size=[0.6, 0.4], corner_radius=0.01))
    assert box.area == pytest.approx(0.24 - (4 - np.pi) * 0.01**2)
    with pytest.raises(ConfigError, match=r"object\.corner_radius"):
        make_shape(ObjectConfig(shape="rectangle", size=[0.6, 0.4], corner_radius=0.3))
    with pytest.raises(ConfigError, match=r"object\.vertices: must be counter-clockwise"):
        make_shape(ObjectConfig(shape="polygon", vertices=TRIANGLE[::-1]))
    with pytest.raises(ConfigError, match=r"object\.size"):
        make_shape(ObjectConfig(shape="rectangle", size=[0.6]))
    with pytest.raises(ConfigError, match=r"object\.shape: must be one of ellipse, rectangle"):
        make_shape(ObjectConfig(shape="disc"))


def test_corner_distance_closed_form_and_derivative():
    box = SHAPES["box"]
    # robot centres on the bottom side (y = -0.25): distance to the nearer end x = +-0.3
    x = np.array([0.2, -0.27, 0.05])
    d, _ = box.corner_distance(np.arctan2(-0.25, x), R)
    np.testing.assert_allclose(d, 0.3 - np.abs(x), atol=1e-12)
    # on a corner's arc: minus the arc length to the nearer end, r times the angle
    psi = 0.3  # from the bottom side's normal (0, -1) towards the right side's (1, 0)
    p = np.array([0.3, -0.2]) + R * np.array([np.sin(psi), -np.cos(psi)])
    d, _ = box.corner_distance(np.array([np.arctan2(p[1], p[0])]), R)
    assert d[0] == pytest.approx(-R * psi, abs=1e-12)
    for shape in SHAPES.values():
        breaks = _junctions(shape, R + shape.corner_radius)
        ends = np.append(breaks[1:], breaks[0] + 2 * np.pi)
        # quarter points of each piece (the distance has kinks at the middles and ends)
        theta = np.concatenate([breaks + 0.27 * (ends - breaks), breaks + 0.71 * (ends - breaks)])
        value, rate = shape.corner_distance(theta, R)
        h = 1e-6
        fd = (shape.corner_distance(theta + h, R)[0] - shape.corner_distance(theta - h, R)[0]) / (
            2 * h
        )
        np.testing.assert_allclose(rate, fd, atol=1e-7)
        assert np.all(value[1::2] > 0) and np.all(value[0::2] < 0)  # sides +, corners -
        np.testing.assert_allclose(shape.corner_distance(breaks, R)[0], 0.0, atol=1e-12)
